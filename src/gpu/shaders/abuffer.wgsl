// abuffer.wgsl: the A-buffer (src/cpu/abuffer.rs, src/composite/abuffer.rs).
// 1. `fs_abuffer_count` counts, per pixel, the translucent fragments in
//    front of the opaque surface (atomics; empty write mask).
// 2. The host turns the counts into per-pixel offsets (a prefix sum) and
//    splits the screen into tiles whose fragments fit one buffer.
// 3. `fs_abuffer_store` shades each fragment and appends it to its pixel's
//    slice (a per-pixel atomic cursor), inside the tile's scissor.
// 4. `cs_abuffer_resolve` sorts each pixel's slice by (depth, primitive id)
//    (insertion sort up to 16 fragments, heap sort beyond)
//    and composites front to back, stopping at zero transmittance.

@fragment
fn fs_abuffer_count(in: VsOut, @builtin(front_facing) front: bool) -> @location(0) vec4<f32> {
    if !culled(in, front) && in_front_of_opaque(in) {
        atomicAdd(&counts[pixel_index(in)], 1u);
    }
    return vec4<f32>(0.0);
}

@fragment
fn fs_abuffer_store(in: VsOut, @builtin(front_facing) front: bool) -> @location(0) vec4<f32> {
    if !culled(in, front) && in_front_of_opaque(in) {
        let p = pixel_of(in);
        let li = (p.y - tile.y0) * tile.width + (p.x - tile.x0);
        let slot = offsets[li] + atomicAdd(&counts[li], 1u);
        // The count pass saw exactly these fragments; the guard only keeps a
        // broken driver from writing out of the slice.
        if slot < offsets[li + 1u] {
            fragments[slot] = shade(in);
        }
    }
    return vec4<f32>(0.0);
}

fn frag_key(k: u32) -> vec2<u32> {
    let f = fragments[k];
    return sort_key(f.depth, f.prim);
}

// Short lists: insertion sort by key, in place.
fn insertion_sort(start: u32, end: u32) {
    for (var k = start + 1u; k < end; k++) {
        let f = fragments[k];
        let fk = sort_key(f.depth, f.prim);
        var j = k;
        loop {
            if j <= start {
                break;
            }
            let g = fragments[j - 1u];
            if !key_less(fk, sort_key(g.depth, g.prim)) {
                break;
            }
            fragments[j] = g;
            j -= 1u;
        }
        fragments[j] = f;
    }
}

// Sift the element at heap index `root` down a max-heap of `n` elements at `start`.
fn sift_down(start: u32, root_in: u32, n: u32) {
    var root = root_in;
    loop {
        var child = 2u * root + 1u;
        if child >= n {
            break;
        }
        if child + 1u < n && key_less(frag_key(start + child), frag_key(start + child + 1u)) {
            child += 1u;
        }
        if !key_less(frag_key(start + root), frag_key(start + child)) {
            break;
        }
        let t = fragments[start + root];
        fragments[start + root] = fragments[start + child];
        fragments[start + child] = t;
        root = child;
    }
}

// Deep pixels (thousands of layers): heap sort, O(n log n) in place.
// Keys are unique per pixel, so the unstable sort's order is the CPU's.
fn heap_sort(start: u32, end: u32) {
    let n = end - start;
    for (var i = n / 2u; i > 0u; i--) {
        sift_down(start, i - 1u, n);
    }
    for (var m = n - 1u; m > 0u; m--) {
        let t = fragments[start];
        fragments[start] = fragments[start + m];
        fragments[start + m] = t;
        sift_down(start, 0u, m);
    }
}

@compute @workgroup_size(64)
fn cs_abuffer_resolve(@builtin(global_invocation_id) gid: vec3<u32>, @builtin(num_workgroups) nwg: vec3<u32>) {
    let i = flat_index(gid, nwg);
    if i >= tile.width * tile.height {
        return;
    }
    let x = tile.x0 + i % tile.width;
    let y = tile.y0 + i / tile.width;
    let start = offsets[i];
    let end = offsets[i + 1u];
    if end - start <= 16u {
        insertion_sort(start, end);
    } else {
        heap_sort(start, end);
    }
    var acc = accum_clear();
    for (var k = start; k < end; k++) {
        acc = under(acc, fragments[k]);
        if accum_is_opaque(acc) {
            break;
        }
    }
    let base = textureLoad(opaque_color, vec2<i32>(i32(x), i32(y)), 0);
    out_pixels[y * globals.width + x] = finish(acc, base);
}
