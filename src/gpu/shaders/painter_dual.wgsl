// painter_dual.wgsl: the painters' colour pass with per-channel opacity, by
// dual-source blending (colour One, OneMinusSrc1). Compiled only where the
// device has DUAL_SOURCE_BLENDING (the module then starts with
// `enable dual_source_blending;`).

struct DualOut {
    @location(0) @blend_src(0) color: vec4<f32>,
    @location(0) @blend_src(1) opacity: vec4<f32>,
}

@fragment
fn fs_painter_dual(in: VsOut, @builtin(front_facing) front: bool) -> DualOut {
    if culled(in, front) || !in_front_of_opaque(in, fragment_key(in)) {
        discard;
    }
    let f = shade(raster_fragment(in));
    return DualOut(vec4<f32>(f.color, 0.0), vec4<f32>(f.opacity, 0.0));
}
