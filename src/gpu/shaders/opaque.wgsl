// opaque.wgsl: the opaque pass (src/cpu/opaque.rs), shared by every
// strategy. Drawn in primitive order with a `Less` depth test, so the first
// (lowest-id) primitive wins depth ties as on the CPU; masked materials are
// alpha tested. It writes the shaded base colour and the winner's
// (depth, primitive id) key, which later passes read to hide what is behind.

struct OpaqueOut {
    @location(0) color: vec4<f32>,
    @location(1) key: vec2<u32>,
}

@fragment
fn fs_opaque(in: VsOut, @builtin(front_facing) front: bool) -> OpaqueOut {
    if culled(in, front) {
        discard;
    }
    let m = materials[triangles[in.prim].material];
    if m.alpha_mode == 1u && !alpha_test(m, alpha_at(in)) {
        discard;
    }
    let f = shade(in);
    return OpaqueOut(vec4<f32>(f.color, 1.0), fragment_key(in));
}

// Counts the opaque fragments that are depth tested (`RenderStats::opaque_fragments`).
// Drawn into a target with an empty write mask (see the lavapipe pitfall).
@fragment
fn fs_opaque_count(in: VsOut, @builtin(front_facing) front: bool) -> @location(0) vec4<f32> {
    if !culled(in, front) {
        atomicAdd(&counters[COUNTER_OPAQUE], 1u);
    }
    return vec4<f32>(0.0);
}
