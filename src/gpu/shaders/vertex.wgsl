// vertex.wgsl: the vertex stage, mirroring src/cpu/setup.rs. Vertex pulling:
// the draw's vertex index names a slot of `draw_order` (three vertices per
// slot), the slot names the primitive, and the shader reads all three of its
// vertices from storage, so it knows the face normal and the facing (the
// sign of det[x y w] of the clip-space vertices: the orientation of the
// visible part of the triangle, clipped or not) and can light flat and
// Gouraud triangles exactly as the CPU's triangle setup does.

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

@vertex
fn vs_main(@builtin(vertex_index) vi: u32) -> VsOut {
    let prim = draw_order[vi / 3u];
    let corner = vi % 3u;
    let tri = triangles[prim];
    let m = materials[tri.material];
    let p0 = vertices[tri.v0].position.xyz;
    let p1 = vertices[tri.v1].position.xyz;
    let p2 = vertices[tri.v2].position.xyz;
    let c0 = globals.view_proj * vec4<f32>(p0, 1.0);
    let c1 = globals.view_proj * vec4<f32>(p1, 1.0);
    let c2 = globals.view_proj * vec4<f32>(p2, 1.0);
    let det = dot(c0.xyw, cross(c1.xyw, c2.xyw));
    let flipped = det < 0.0;
    let sign = select(1.0, -1.0, flipped);
    let face = try_normalize(cross(p1 - p0, p2 - p0), vec3<f32>(0.0, 0.0, 1.0)) * sign;

    var out: VsOut;
    out.position = select(select(c2, c1, corner == 1u), c0, corner == 0u);
    out.bary = unit3(corner);
    out.bary_screen = unit3(corner);
    out.prim = prim;
    out.flipped = select(0u, 1u, flipped);
    out.gouraud_diffuse = vec3<f32>(0.0);
    out.gouraud_specular = vec3<f32>(0.0);
    out.flat_diffuse = vec3<f32>(0.0);
    out.flat_specular = vec3<f32>(0.0);
    if m.unlit != 0u {
        return out;
    }
    let mode = shading_mode(m);
    let eye = globals.eye.xyz;
    if mode == 0u {
        let c = (p0 + p1 + p2) / 3.0;
        let v = try_normalize(eye - c, face);
        let fr = tangent_frame(face, orthonormal_tangent(face), 1.0);
        let r = illuminate(m, c, face, fr.t, fr.b, v);
        out.flat_diffuse = r.diffuse;
        out.flat_specular = r.specular;
    } else if mode == 1u {
        let vert = vertices[pick3_u32(corner, tri.v0, tri.v1, tri.v2)];
        let pos = vert.position.xyz;
        let n = vert.normal.xyz * sign;
        let v = try_normalize(eye - pos, n);
        var fr: TangentFrame;
        if (tri.flags & FLAG_TANGENTS) != 0u {
            fr = tangent_frame(n, vert.tangent.xyz, vert.tangent.w);
        } else {
            fr = tangent_frame(n, orthonormal_tangent(n), 1.0);
        }
        let r = illuminate(m, pos, n, fr.t, fr.b, v);
        out.gouraud_diffuse = r.diffuse;
        out.gouraud_specular = r.specular;
    }
    return out;
}
