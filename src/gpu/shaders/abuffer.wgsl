// abuffer.wgsl: the A-buffer (src/cpu/abuffer.rs, src/composite/abuffer.rs).
// 1. `fs_abuffer_count` counts, per pixel, the translucent fragments in
//    front of the opaque surface (atomics; empty write mask).
// 2. The host turns the counts into per-pixel offsets (a prefix sum) and
//    splits the screen into tiles whose fragments fit one buffer.
// 3. `fs_abuffer_store` appends each fragment's 8-byte key (depth bits,
//    primitive id), the same key the count and opaque passes test, to its
//    pixel's slice (a per-pixel atomic cursor), inside the tile's scissor.
//    Nothing is shaded here.
// 4. `cs_abuffer_sort` sorts each pixel's keys (insertion sort up to 16,
//    heap sort beyond).
// 5. `cs_abuffer_resolve` walks them front to back, rebuilding each
//    fragment's shader input from its key (refragment.wgsl), shading it
//    and compositing it, stopping at zero transmittance: as the CPU, which
//    also stores keys and shades after sorting. One dispatch composites at
//    most `RESOLVE_CHUNK` fragments of each pixel; a deeper pixel keeps its
//    accumulator in `accums` and the number of keys left in `counts`
//    (which the store pass left at the pixel's count), and the host
//    dispatches again until the tile's deepest pixel is done.
//
// Why sort and composite are separate dispatches, and composite in chunks:
// llvmpipe (lavapipe) ends the loops of a shader invocation after 65535
// iterations, all loops together (gallivm's LP_MAX_TGSI_LOOP_ITERATIONS),
// silently. Heap sorting 4096 keys takes some 57000 iterations, and
// re-shading a fragment takes about a dozen (clipping, lights), so in one
// invocation a 4096-layer pixel lost two thirds of its fragments. A chunk
// of 256 fragments leaves each fragment 255 iterations. The sort alone
// still meets the limit, by an estimate of n (log2 n + 2) iterations, near
// 5000 keys per pixel: on lavapipe such a pixel is left partly unsorted
// (composited out of order; no fragment is lost).

// Fragments of a pixel one `cs_abuffer_resolve` invocation composites.
const RESOLVE_CHUNK: u32 = 256u;

@fragment
fn fs_abuffer_count(in: VsOut, @builtin(front_facing) front: bool) -> @location(0) vec4<f32> {
    if !culled(in, front) && in_front_of_opaque(in, fragment_key(in)) {
        atomicAdd(&counts[pixel_index(in)], 1u);
    }
    return vec4<f32>(0.0);
}

@fragment
fn fs_abuffer_store(in: VsOut, @builtin(front_facing) front: bool) -> @location(0) vec4<f32> {
    if culled(in, front) {
        return vec4<f32>(0.0);
    }
    let key = fragment_key(in);
    if in_front_of_opaque(in, key) {
        let p = pixel_of(in);
        let li = (p.y - tile.y0) * tile.width + (p.x - tile.x0);
        let slot = offsets[li] + atomicAdd(&counts[li], 1u);
        // The count pass saw exactly these fragments; the guard only keeps a
        // broken driver from writing out of the slice.
        if slot < offsets[li + 1u] {
            frag_keys[slot] = key;
        }
    }
    return vec4<f32>(0.0);
}

// Short lists: insertion sort by key, in place.
fn insertion_sort(start: u32, end: u32) {
    for (var k = start + 1u; k < end; k++) {
        let fk = frag_keys[k];
        var j = k;
        loop {
            if j <= start {
                break;
            }
            let g = frag_keys[j - 1u];
            if !key_less(fk, g) {
                break;
            }
            frag_keys[j] = g;
            j -= 1u;
        }
        frag_keys[j] = fk;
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
        if child + 1u < n && key_less(frag_keys[start + child], frag_keys[start + child + 1u]) {
            child += 1u;
        }
        let r = frag_keys[start + root];
        let c = frag_keys[start + child];
        if !key_less(r, c) {
            break;
        }
        frag_keys[start + root] = c;
        frag_keys[start + child] = r;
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
        let t = frag_keys[start];
        frag_keys[start] = frag_keys[start + m];
        frag_keys[start + m] = t;
        sift_down(start, 0u, m);
    }
}

// One pixel's keys `frag_keys[start..end]`, sorted in place (also run by
// the sort conformance kernel, conformance.wgsl).
fn sort_keys(start: u32, end: u32) {
    if end - start <= 16u {
        insertion_sort(start, end);
    } else {
        heap_sort(start, end);
    }
}

@compute @workgroup_size(64)
fn cs_abuffer_sort(@builtin(global_invocation_id) gid: vec3<u32>, @builtin(num_workgroups) nwg: vec3<u32>) {
    let i = flat_index(gid, nwg);
    if i >= tile.width * tile.height {
        return;
    }
    sort_keys(offsets[i], offsets[i + 1u]);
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
    let left = min(atomicLoad(&counts[i]), end - start);
    if left == 0u && end > start {
        // Finished by an earlier chunk.
        return;
    }
    var acc = accum_clear();
    if left < end - start {
        acc = Accum(accums[2u * i].xyz, accums[2u * i + 1u].xyz);
    }
    let last = min(end, end - left + RESOLVE_CHUNK);
    var k = end - left;
    for (; k < last; k++) {
        acc = under(acc, shade(refragment(frag_keys[k], x, y)));
        if accum_is_opaque(acc) {
            k = end;
            break;
        }
    }
    atomicStore(&counts[i], end - k);
    if k == end {
        let base = textureLoad(opaque_color, vec2<i32>(i32(x), i32(y)), 0);
        out_pixels[y * globals.width + x] = finish(acc, base);
    } else {
        accums[2u * i] = vec4<f32>(acc.color, 0.0);
        accums[2u * i + 1u] = vec4<f32>(acc.transmittance, 0.0);
    }
}
