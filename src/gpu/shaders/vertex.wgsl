// vertex.wgsl: the vertex stage, mirroring src/vertex/ (its clip-space
// geometry is clip.wgsl's). Vertex pulling:
// the draw's vertex index names a slot of `draw_order` (three vertices per
// slot), the slot names the primitive, and the shader reads all three of its
// vertices from storage, so it knows the face normal and the facing (the
// sign of det[x y w] of the clip-space vertices: the orientation of the
// visible part of the triangle, clipped or not) and can light flat and
// Gouraud triangles exactly as the CPU's triangle setup does. The lighting
// is in functions of the triangle (`flat_lighting`, `gouraud_lighting`) that
// the A-buffer's resolve calls too, when it re-shades a stored key
// (refragment.wgsl).

struct VsOut {
    @builtin(position) position: vec4<f32>,
    // Barycentrics of the original triangle, perspective-correct (the CPU's `Weights::persp`).
    @location(0) bary: vec3<f32>,
    // The same, affine in screen space (the CPU's `Weights::screen`).
    @location(1) @interpolate(linear) bary_screen: vec3<f32>,
    @location(2) @interpolate(flat) prim: u32,
    @location(3) @interpolate(flat) flipped: u32,
    // Gouraud: per-vertex reflectance, affine in screen space.
    @location(4) @interpolate(linear) gouraud_diffuse: vec3<f32>,
    @location(5) @interpolate(linear) gouraud_specular: vec3<f32>,
    // Flat: one reflectance per triangle.
    @location(6) @interpolate(flat) flat_diffuse: vec3<f32>,
    @location(7) @interpolate(flat) flat_specular: vec3<f32>,
}

// Shading mode of a material (the override first): 0 flat, 1 Gouraud, 2 Phong.
fn shading_mode(m: GpuMaterial) -> u32 {
    if globals.shading_override != 0u {
        return globals.shading_override - 1u;
    }
    return m.shading;
}

fn pick3_u32(k: u32, a: u32, b: u32, c: u32) -> u32 {
    return select(select(c, b, k == 1u), a, k == 0u);
}

fn unit3(k: u32) -> vec3<f32> {
    return vec3<f32>(select(0.0, 1.0, k == 0u), select(0.0, 1.0, k == 1u), select(0.0, 1.0, k == 2u));
}

// Whether the back face is shown (the CPU's `!front`): det[x y w] < 0.
fn is_flipped(c: ClipTri) -> bool {
    return dot(c.c0.xyw, cross(c.c1.xyw, c.c2.xyw)) < 0.0;
}

// The CPU's `Lighting::Flat`: lit once at the centroid with the face normal.
fn flat_lighting(m: GpuMaterial, tri: GpuTriangle, face: vec3<f32>) -> Reflectance {
    let c = (vertices[tri.v0].position.xyz + vertices[tri.v1].position.xyz + vertices[tri.v2].position.xyz) / 3.0;
    let v = try_normalize(globals.eye.xyz - c, face);
    let fr = tangent_frame(face, orthonormal_tangent(face), 1.0);
    return illuminate(m, c, face, fr.t, fr.b, v);
}

// The CPU's `Lighting::Gouraud[corner]`: lit at the vertex with its normal
// (flipped with the face, renormalised, the face normal when it cannot be).
fn gouraud_lighting(m: GpuMaterial, tri: GpuTriangle, corner: u32, face: vec3<f32>, flipped: bool) -> Reflectance {
    let vert = vertices[pick3_u32(corner, tri.v0, tri.v1, tri.v2)];
    let pos = vert.position.xyz;
    let n = try_normalize(vert.normal.xyz * select(1.0, -1.0, flipped), face);
    let v = try_normalize(globals.eye.xyz - pos, n);
    var fr: TangentFrame;
    if (tri.flags & FLAG_TANGENTS) != 0u {
        fr = tangent_frame(n, vert.tangent.xyz, vert.tangent.w);
    } else {
        fr = tangent_frame(n, orthonormal_tangent(n), 1.0);
    }
    return illuminate(m, pos, n, fr.t, fr.b, v);
}

// What the vertex shader and the A-buffer resolve (`refragment`) fill in
// alike: the primitive, its facing, and flat lighting (one per triangle);
// position, barycentrics and Gouraud lighting are the caller's.
fn vs_out_base(prim: u32, tri: GpuTriangle, m: GpuMaterial, flipped: bool) -> VsOut {
    var out: VsOut;
    out.prim = prim;
    out.flipped = select(0u, 1u, flipped);
    out.gouraud_diffuse = vec3<f32>(0.0);
    out.gouraud_specular = vec3<f32>(0.0);
    out.flat_diffuse = vec3<f32>(0.0);
    out.flat_specular = vec3<f32>(0.0);
    if m.unlit == 0u && shading_mode(m) == 0u {
        let r = flat_lighting(m, tri, face_normal(tri, flipped));
        out.flat_diffuse = r.diffuse;
        out.flat_specular = r.specular;
    }
    return out;
}

@vertex
fn vs_main(@builtin(vertex_index) vi: u32) -> VsOut {
    let prim = draw_order[vi / 3u];
    let corner = vi % 3u;
    let tri = triangles[prim];
    let m = materials[tri.material];
    let c = clip_tri(tri);
    let flipped = is_flipped(c);

    var out = vs_out_base(prim, tri, m, flipped);
    out.position = select(select(c.c2, c.c1, corner == 1u), c.c0, corner == 0u);
    out.bary = unit3(corner);
    out.bary_screen = unit3(corner);
    if m.unlit == 0u && shading_mode(m) == 1u {
        let r = gouraud_lighting(m, tri, corner, face_normal(tri, flipped), flipped);
        out.gouraud_diffuse = r.diffuse;
        out.gouraud_specular = r.specular;
    }
    return out;
}
