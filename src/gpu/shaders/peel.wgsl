// peel.wgsl: depth peeling (src/cpu/peel.rs, src/composite/peel.rs). Per
// layer, four passes separated by pass boundaries (storage writes of one
// are visible to the next):
// 1. `cs_peel_reset`: nearest key := none.
// 2. `fs_peel_depth`: every candidate (key at or above the pixel's bound,
//    in front of the opaque surface) is counted and atomicMin's its depth bits.
// 3. `fs_peel_prim`: candidates at that depth atomicMin their primitive id,
//    completing the 64-bit (depth, primitive id) minimum with 32-bit atomics.
// 4. `fs_peel_composite`: the one fragment whose key is the minimum moves
//    the bound past itself and is shaded and composited with `under`.
// The host reads the counters after each layer and stops as the CPU does.

const NONE: u32 = 0xffffffffu;

@compute @workgroup_size(64)
fn cs_peel_init(@builtin(global_invocation_id) gid: vec3<u32>, @builtin(num_workgroups) nwg: vec3<u32>) {
    let i = flat_index(gid, nwg);
    if i >= globals.width * globals.height {
        return;
    }
    peel_bound[i] = vec2<u32>(0u, 0u);
    accums[2u * i] = vec4<f32>(0.0);
    accums[2u * i + 1u] = vec4<f32>(1.0, 1.0, 1.0, 0.0);
}

@compute @workgroup_size(64)
fn cs_peel_reset(@builtin(global_invocation_id) gid: vec3<u32>, @builtin(num_workgroups) nwg: vec3<u32>) {
    let i = flat_index(gid, nwg);
    if i >= globals.width * globals.height {
        return;
    }
    atomicStore(&peel_nearest[2u * i], NONE);
    atomicStore(&peel_nearest[2u * i + 1u], NONE);
}

fn peel_candidate(in: VsOut, key: vec2<u32>) -> bool {
    let bound = peel_bound[pixel_index(in)];
    return !key_less(key, bound) && key_less(key, opaque_key_at(in));
}

@fragment
fn fs_peel_depth(in: VsOut, @builtin(front_facing) front: bool) -> @location(0) vec4<f32> {
    if culled(in, front) {
        return vec4<f32>(0.0);
    }
    let key = fragment_key(in);
    if peel_candidate(in, key) {
        atomicAdd(&counters[COUNTER_CANDIDATES], 1u);
        atomicMin(&peel_nearest[2u * pixel_index(in)], key.x);
    }
    return vec4<f32>(0.0);
}

@fragment
fn fs_peel_prim(in: VsOut, @builtin(front_facing) front: bool) -> @location(0) vec4<f32> {
    if culled(in, front) {
        return vec4<f32>(0.0);
    }
    let key = fragment_key(in);
    let p = pixel_index(in);
    if peel_candidate(in, key) && key.x == atomicLoad(&peel_nearest[2u * p]) {
        atomicMin(&peel_nearest[2u * p + 1u], key.y);
    }
    return vec4<f32>(0.0);
}

@fragment
fn fs_peel_composite(in: VsOut, @builtin(front_facing) front: bool) -> @location(0) vec4<f32> {
    if culled(in, front) {
        return vec4<f32>(0.0);
    }
    let key = fragment_key(in);
    let p = pixel_index(in);
    let nearest = vec2<u32>(atomicLoad(&peel_nearest[2u * p]), atomicLoad(&peel_nearest[2u * p + 1u]));
    if all(key == nearest) {
        atomicAdd(&counters[COUNTER_PEELED], 1u);
        peel_bound[p] = next_bound(key);
        var acc = Accum(accums[2u * p].xyz, accums[2u * p + 1u].xyz);
        if !accum_is_opaque(acc) {
            acc = under(acc, shade(raster_fragment(in)));
            accums[2u * p] = vec4<f32>(acc.color, 0.0);
            accums[2u * p + 1u] = vec4<f32>(acc.transmittance, 0.0);
        }
    }
    return vec4<f32>(0.0);
}

@compute @workgroup_size(64)
fn cs_peel_finish(@builtin(global_invocation_id) gid: vec3<u32>, @builtin(num_workgroups) nwg: vec3<u32>) {
    let i = flat_index(gid, nwg);
    if i >= globals.width * globals.height {
        return;
    }
    let acc = Accum(accums[2u * i].xyz, accums[2u * i + 1u].xyz);
    let base = textureLoad(opaque_color, vec2<i32>(i32(i % globals.width), i32(i / globals.width)), 0);
    out_pixels[i] = finish(acc, base);
}
