//! Every buffer struct the GPU back end shares with WGSL, defined once here
//! as `#[repr(C)]` bytemuck `Pod` structs. The WGSL copies live in
//! `shaders/layout.wgsl`; the test at the bottom parses that file with naga,
//! runs naga's layouter over it and checks each struct's size and each
//! member's offset against these definitions, so the two cannot drift.
//!
//! [`Fragment`](crate::Fragment) itself is shared as is (32 bytes: colour,
//! depth, opacity, primitive id), as the shaders' value type; no buffer
//! holds it: the A-buffer stores 8-byte keys ([`BYTES_PER_FRAGMENT`]).

use bytemuck::{Pod, Zeroable};

/// Per-frame constants (a uniform).
#[repr(C)]
#[derive(Clone, Copy, Debug, Default, PartialEq, Pod, Zeroable)]
pub struct Globals {
    /// World to clip space, column-major.
    pub view_proj: [[f32; 4]; 4],
    /// Eye position (w unused).
    pub eye: [f32; 4],
    /// Viewport width.
    pub width: u32,
    /// Viewport height.
    pub height: u32,
    /// Number of lights in the light buffer.
    pub light_count: u32,
    /// 0 exact, 1 linear.
    pub opacity_model: u32,
    /// 1 when the grazing path-length factor is on.
    pub grazing: u32,
    /// 0: each material's mode; else 1 + mode (flat, Gouraud, Phong).
    pub shading_override: u32,
    /// Padding.
    pub pad0: u32,
    /// Padding.
    pub pad1: u32,
}

/// A screen rectangle (a uniform): the tile a pass works on.
#[repr(C)]
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Pod, Zeroable)]
pub struct TileRect {
    /// Left column.
    pub x0: u32,
    /// Top row.
    pub y0: u32,
    /// Width in pixels.
    pub width: u32,
    /// Height in pixels.
    pub height: u32,
}

/// One vertex, world space; every attribute padded to a `vec4`.
#[repr(C)]
#[derive(Clone, Copy, Debug, Default, PartialEq, Pod, Zeroable)]
pub struct GpuVertex {
    /// Position (w = 1).
    pub position: [f32; 4],
    /// Unit normal (w = 0).
    pub normal: [f32; 4],
    /// Tangent and bitangent sign, when the mesh has (or needs) them.
    pub tangent: [f32; 4],
    /// Linear RGBA vertex colour (1 when the mesh has none).
    pub color: [f32; 4],
    /// Texture coordinate in xy.
    pub uv: [f32; 4],
}

/// One triangle (indexed by primitive id): global vertex indices and material.
#[repr(C)]
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Pod, Zeroable)]
pub struct GpuTriangle {
    /// First vertex.
    pub v0: u32,
    /// Second vertex.
    pub v1: u32,
    /// Third vertex.
    pub v2: u32,
    /// Material index.
    pub material: u32,
    /// [`FLAG_TANGENTS`] | [`FLAG_COLORS`] | [`FLAG_UVS`].
    pub flags: u32,
    /// Padding.
    pub pad0: u32,
    /// Padding.
    pub pad1: u32,
    /// Padding.
    pub pad2: u32,
}

/// The mesh has tangents the shader should use.
pub const FLAG_TANGENTS: u32 = 1;
/// The mesh has vertex colours.
pub const FLAG_COLORS: u32 = 2;
/// The mesh has texture coordinates.
pub const FLAG_UVS: u32 = 4;

/// A material.
///
/// `params` by model: Phong and Blinn-Phong `(ka, kd, ks, shininess)`,
/// Cook-Torrance `(roughness, kd, 0, 0)` with `spec_color = f0`,
/// Ashikhmin-Shirley `(nu, nv, rd, 0)` with `spec_color = rs`.
#[repr(C)]
#[derive(Clone, Copy, Debug, Default, PartialEq, Pod, Zeroable)]
pub struct GpuMaterial {
    /// Linear RGBA base colour factor.
    pub base_color: [f32; 4],
    /// Emission (w unused).
    pub emissive: [f32; 4],
    /// Absorption per channel in xyz, thickness in w.
    pub absorption: [f32; 4],
    /// f0 (Cook-Torrance) or rs (Ashikhmin-Shirley).
    pub spec_color: [f32; 4],
    /// Model parameters (see the struct's doc).
    pub params: [f32; 4],
    /// 0 Phong, 1 Blinn-Phong, 2 Cook-Torrance, 3 Ashikhmin-Shirley.
    pub model: u32,
    /// 0 flat, 1 Gouraud, 2 Phong.
    pub shading: u32,
    /// 0 opaque, 1 mask, 2 blend.
    pub alpha_mode: u32,
    /// Mask cutoff.
    pub cutoff: f32,
    /// Base colour texture index, -1 for none.
    pub texture: i32,
    /// 1 when back faces are drawn.
    pub double_sided: u32,
    /// 1 when unlit.
    pub unlit: u32,
    /// Padding.
    pub pad0: u32,
}

/// A light: 0 directional (`vector` = direction, `value` = irradiance),
/// 1 point (position, intensity), 2 ambient (`value` = radiance).
#[repr(C)]
#[derive(Clone, Copy, Debug, Default, PartialEq, Pod, Zeroable)]
pub struct GpuLight {
    /// Kind.
    pub kind: u32,
    /// Padding.
    pub pad0: u32,
    /// Padding.
    pub pad1: u32,
    /// Padding.
    pub pad2: u32,
    /// Direction or position.
    pub vector: [f32; 4],
    /// Irradiance, intensity or radiance.
    pub value: [f32; 4],
}

/// Most mip levels of a texture, the base included (the length of
/// [`GpuTexture::level_offsets`]).
pub const MAX_MIP_LEVELS: usize = crate::scene::mipmap::MAX_MIP_LEVELS;

/// A texture's levels in the texel buffer and its wrap modes
/// (0 repeat, 1 mirrored repeat, 2 clamp to edge). Level `k` is
/// `max(1, width >> k)` by `max(1, height >> k)` texels from
/// `level_offsets[k]`, row-major.
#[repr(C)]
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Pod, Zeroable)]
pub struct GpuTexture {
    /// Width of the base level.
    pub width: u32,
    /// Height of the base level.
    pub height: u32,
    /// Wrap along u.
    pub wrap_u: u32,
    /// Wrap along v.
    pub wrap_v: u32,
    /// Number of levels, the base included (1: no mip chain).
    pub levels: u32,
    /// Padding.
    pub pad0: u32,
    /// Padding.
    pub pad1: u32,
    /// Padding.
    pub pad2: u32,
    /// First texel of each level (unused entries 0).
    pub level_offsets: [u32; MAX_MIP_LEVELS],
}

/// One case of the WGSL conformance test (see [`conformance`](super::conformance)):
/// an operation and its arguments.
#[repr(C)]
#[derive(Clone, Copy, Debug, Default, PartialEq, Pod, Zeroable)]
pub struct ConformanceCase {
    /// Which function (`conformance::op`).
    pub op: u32,
    /// Illumination model for BRDF cases.
    pub model: u32,
    /// Padding.
    pub pad0: u32,
    /// Padding.
    pub pad1: u32,
    /// First argument.
    pub a: [f32; 4],
    /// Second argument.
    pub b: [f32; 4],
    /// Third argument.
    pub c: [f32; 4],
    /// Fourth argument.
    pub d: [f32; 4],
}

/// Indices into the counter buffer (`COUNTER_*` in WGSL).
pub mod counter {
    /// Translucent fragments (painters).
    pub const FRAGMENTS: usize = 0;
    /// Peel candidates this layer.
    pub const CANDIDATES: usize = 1;
    /// Pixels peeled this layer.
    pub const PEELED: usize = 2;
    /// Opaque fragments depth tested.
    pub const OPAQUE: usize = 3;
    /// Number of counters.
    pub const COUNT: usize = 4;
}

/// Bytes of storage per A-buffer fragment on the GPU: one (depth bits,
/// primitive id) key, `frag_keys: array<vec2<u32>>` in WGSL; the fragment
/// is shaded from it after sorting, as on the CPU.
pub const BYTES_PER_FRAGMENT: u64 = std::mem::size_of::<[u32; 2]>() as u64;

/// The shared WGSL declarations.
pub const LAYOUT_WGSL: &str = include_str!("shaders/layout.wgsl");

/// A struct's name, size and (member, offset) list.
pub type StructLayout = (&'static str, usize, Vec<(&'static str, usize)>);

/// The [`StructLayout`] of every shared struct, Rust side.
pub fn rust_layouts() -> Vec<StructLayout> {
    macro_rules! layout {
        ($t:ty, $name:literal, [$($f:ident),*]) => {
            ($name, std::mem::size_of::<$t>(), vec![$((stringify!($f), std::mem::offset_of!($t, $f))),*])
        };
    }
    vec![
        layout!(
            Globals,
            "Globals",
            [
                view_proj,
                eye,
                width,
                height,
                light_count,
                opacity_model,
                grazing,
                shading_override,
                pad0,
                pad1
            ]
        ),
        layout!(TileRect, "TileRect", [x0, y0, width, height]),
        layout!(
            GpuVertex,
            "GpuVertex",
            [position, normal, tangent, color, uv]
        ),
        layout!(
            GpuTriangle,
            "GpuTriangle",
            [v0, v1, v2, material, flags, pad0, pad1, pad2]
        ),
        layout!(
            GpuMaterial,
            "GpuMaterial",
            [
                base_color,
                emissive,
                absorption,
                spec_color,
                params,
                model,
                shading,
                alpha_mode,
                cutoff,
                texture,
                double_sided,
                unlit,
                pad0
            ]
        ),
        layout!(
            GpuLight,
            "GpuLight",
            [kind, pad0, pad1, pad2, vector, value]
        ),
        layout!(
            GpuTexture,
            "GpuTexture",
            [
                width,
                height,
                wrap_u,
                wrap_v,
                levels,
                pad0,
                pad1,
                pad2,
                level_offsets
            ]
        ),
        layout!(crate::Fragment, "Fragment", [color, depth, opacity, prim]),
        layout!(
            ConformanceCase,
            "ConformanceCase",
            [op, model, pad0, pad1, a, b, c, d]
        ),
    ]
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn wgsl_structs_match_rust_layouts() {
        let module = naga::front::wgsl::parse_str(LAYOUT_WGSL).expect("layout.wgsl parses");
        let mut layouter = naga::proc::Layouter::default();
        layouter.update(module.to_ctx()).expect("layouter runs");
        let mut checked = 0;
        for (name, size, members) in rust_layouts() {
            let (handle, ty) = module
                .types
                .iter()
                .find(|(_, t)| t.name.as_deref() == Some(name))
                .unwrap_or_else(|| panic!("struct {name} is missing from layout.wgsl"));
            let naga::TypeInner::Struct {
                members: wgsl_members,
                span,
            } = &ty.inner
            else {
                panic!("{name} is not a struct in WGSL");
            };
            assert_eq!(
                *span as usize, size,
                "{name}: WGSL size {span}, Rust size {size}"
            );
            assert_eq!(
                layouter[handle].size as usize, size,
                "{name}: layouter size"
            );
            let wgsl: Vec<(String, usize)> = wgsl_members
                .iter()
                .map(|m| (m.name.clone().unwrap_or_default(), m.offset as usize))
                .collect();
            let rust: Vec<(String, usize)> =
                members.iter().map(|(n, o)| (n.to_string(), *o)).collect();
            assert_eq!(
                wgsl, rust,
                "{name}: members and offsets differ (WGSL left, Rust right)"
            );
            checked += 1;
        }
        assert_eq!(checked, 9);
    }

    #[test]
    fn abuffer_keys_take_what_the_cpu_takes() {
        assert_eq!(
            BYTES_PER_FRAGMENT,
            crate::composite::abuffer::BYTES_PER_FRAGMENT
        );
    }
}
