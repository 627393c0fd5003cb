// layout.wgsl: the buffer structs shared with Rust (src/gpu/layout.rs
// defines each once as a #[repr(C)] Pod struct; a test parses this file with
// naga and checks every size and member offset against the Rust side), and
// the bindings every module of the back end sees.

struct Globals {
    view_proj: mat4x4<f32>,
    eye: vec4<f32>,
    width: u32,
    height: u32,
    light_count: u32,
    opacity_model: u32,
    grazing: u32,
    shading_override: u32,
    pad0: u32,
    pad1: u32,
}

struct TileRect {
    x0: u32,
    y0: u32,
    width: u32,
    height: u32,
}

struct GpuVertex {
    position: vec4<f32>,
    normal: vec4<f32>,
    tangent: vec4<f32>,
    color: vec4<f32>,
    uv: vec4<f32>,
}

struct GpuTriangle {
    v0: u32,
    v1: u32,
    v2: u32,
    material: u32,
    flags: u32,
    pad0: u32,
    pad1: u32,
    pad2: u32,
}

struct GpuMaterial {
    base_color: vec4<f32>,
    emissive: vec4<f32>,
    absorption: vec4<f32>,
    spec_color: vec4<f32>,
    params: vec4<f32>,
    model: u32,
    shading: u32,
    alpha_mode: u32,
    cutoff: f32,
    texture: i32,
    double_sided: u32,
    unlit: u32,
    pad0: u32,
}

struct GpuLight {
    kind: u32,
    pad0: u32,
    pad1: u32,
    pad2: u32,
    vector: vec4<f32>,
    value: vec4<f32>,
}

// Level k: max(1, width >> k) x max(1, height >> k) texels from level_offsets[k].
struct GpuTexture {
    width: u32,
    height: u32,
    wrap_u: u32,
    wrap_v: u32,
    levels: u32,
    pad0: u32,
    pad1: u32,
    pad2: u32,
    level_offsets: array<u32, 16>,
}

// A shaded fragment, as a value between functions; no buffer holds one
// (the A-buffer stores `frag_keys` and shades after sorting).
struct Fragment {
    color: vec3<f32>,
    depth: f32,
    opacity: vec3<f32>,
    prim: u32,
}

// Triangle flags (GpuTriangle.flags).
const FLAG_TANGENTS: u32 = 1u;
const FLAG_COLORS: u32 = 2u;
const FLAG_UVS: u32 = 4u;

// Counters (index into `counters`).
const COUNTER_FRAGMENTS: u32 = 0u;
const COUNTER_CANDIDATES: u32 = 1u;
const COUNTER_PEELED: u32 = 2u;
const COUNTER_OPAQUE: u32 = 3u;

// Group 0: the scene, constant over a frame.
@group(0) @binding(0) var<uniform> globals: Globals;
@group(0) @binding(1) var<storage, read> vertices: array<GpuVertex>;
@group(0) @binding(2) var<storage, read> triangles: array<GpuTriangle>;
@group(0) @binding(3) var<storage, read> materials: array<GpuMaterial>;
@group(0) @binding(4) var<storage, read> lights: array<GpuLight>;
@group(0) @binding(5) var<storage, read> textures: array<GpuTexture>;
@group(0) @binding(6) var<storage, read> texels: array<vec4<f32>>;
@group(0) @binding(7) var<storage, read> draw_order: array<u32>;

// Group 1: per-frame (or per-tile) compositing state.
@group(1) @binding(0) var opaque_color: texture_2d<f32>;
@group(1) @binding(1) var opaque_key: texture_2d<u32>;
@group(1) @binding(2) var<uniform> tile: TileRect;
@group(1) @binding(3) var<storage, read_write> counts: array<atomic<u32>>;
@group(1) @binding(4) var<storage, read> offsets: array<u32>;
// The A-buffer's keys, (depth bits, primitive id) as `sort_key` makes them.
@group(1) @binding(5) var<storage, read_write> frag_keys: array<vec2<u32>>;
@group(1) @binding(6) var<storage, read_write> out_pixels: array<vec4<f32>>;
@group(1) @binding(7) var<storage, read_write> counters: array<atomic<u32>>;
@group(1) @binding(8) var<storage, read_write> peel_bound: array<vec2<u32>>;
@group(1) @binding(9) var<storage, read_write> peel_nearest: array<atomic<u32>>;
// Per-pixel accumulators (colour, transmittance): peeling's, and the
// A-buffer resolve's between chunks.
@group(1) @binding(10) var<storage, read_write> accums: array<vec4<f32>>;

// One case of the WGSL shading conformance test (src/gpu/conformance.rs).
struct ConformanceCase {
    op: u32,
    model: u32,
    pad0: u32,
    pad1: u32,
    a: vec4<f32>,
    b: vec4<f32>,
    c: vec4<f32>,
    d: vec4<f32>,
}
