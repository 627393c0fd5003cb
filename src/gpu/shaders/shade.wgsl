// shade.wgsl: the fragment stage's glue, mirroring src/shading/mod.rs
// (surface_albedo, alpha_test, surface_radiance, path_factor, make_fragment)
// and src/cpu/shade.rs (interpolate a triangle's attributes at a fragment
// and shade them), plus the per-fragment helpers every strategy shares.

fn is_translucent(m: GpuMaterial) -> bool {
    return m.alpha_mode == 2u;
}

fn surface_albedo(m: GpuMaterial, uv: vec2<f32>, duv: UvDerivatives, vertex_color: vec4<f32>) -> vec4<f32> {
    var c = m.base_color * vertex_color;
//#if textures
    if m.texture >= 0 {
        c *= sample_trilinear(u32(m.texture), uv, duv);
    }
//#endif
    return c;
}

fn alpha_test(m: GpuMaterial, alpha: f32) -> bool {
    if m.alpha_mode == 1u {
        return alpha >= m.cutoff;
    }
    return true;
}

fn surface_radiance(m: GpuMaterial, albedo: vec3<f32>, r: Reflectance) -> vec3<f32> {
    var lit = albedo;
    if m.unlit == 0u {
        lit = albedo * r.diffuse + r.specular;
    }
    return max(lit + m.emissive.xyz, vec3<f32>(0.0));
}

fn path_factor(n_dot_v: f32) -> f32 {
    let c = abs(n_dot_v);
    if c * MAX_PATH_FACTOR <= 1.0 {
        return MAX_PATH_FACTOR;
    }
    return 1.0 / c;
}

fn make_opacity(m: GpuMaterial, model: u32, alpha: f32, path: f32) -> vec3<f32> {
    if is_translucent(m) {
        let tau = optical_depth(alpha, m.absorption.xyz, m.absorption.w, path);
        return vec3<f32>(model_opacity(model, tau.x), model_opacity(model, tau.y), model_opacity(model, tau.z));
    }
    return vec3<f32>(1.0);
}

fn make_fragment(m: GpuMaterial, model: u32, radiance: vec3<f32>, alpha: f32, path: f32, depth: f32, prim: u32) -> Fragment {
    let opacity = make_opacity(m, model, alpha, path);
    return Fragment(radiance * opacity, depth, opacity, prim);
}

// ---- src/cpu/shade.rs ----

fn pixel_of(in: VsOut) -> vec2<u32> {
    return vec2<u32>(in.position.xy);
}

fn pixel_index(in: VsOut) -> u32 {
    let p = pixel_of(in);
    return p.y * globals.width + p.x;
}

fn fragment_depth(in: VsOut) -> f32 {
    return clamp(in.position.z, 0.0, 1.0);
}

// The (depth, primitive id) key every pass orders fragments by, its depth
// the CPU's (key.wgsl).
fn fragment_key(in: VsOut) -> vec2<u32> {
    return sort_key(key_depth(in), in.prim);
}

// Back faces of single-sided materials are culled (the CPU's setup drops them).
fn culled(in: VsOut, front: bool) -> bool {
    return !front && materials[triangles[in.prim].material].double_sided == 0u;
}

// The opaque pass's key at this fragment's pixel.
fn opaque_key_at(in: VsOut) -> vec2<u32> {
    return textureLoad(opaque_key, vec2<i32>(pixel_of(in)), 0).xy;
}

// Whether a fragment of key `key` is in front of the opaque surface (key
// below its key).
fn in_front_of_opaque(in: VsOut, key: vec2<u32>) -> bool {
    return key_less(key, opaque_key_at(in));
}

struct Surface {
    uv: vec2<f32>,
    // Screen derivatives of uv at the pixel centre (textured materials only).
    duv: UvDerivatives,
    color: vec4<f32>,
}

// `pixel`: the fragment's `position.xy` (its pixel centre).
fn uv_and_color(tri: GpuTriangle, w: vec3<f32>, pixel: vec2<f32>) -> Surface {
    let a = vertices[tri.v0];
    let b = vertices[tri.v1];
    let c = vertices[tri.v2];
    var s = Surface(vec2<f32>(0.0), UvDerivatives(vec2<f32>(0.0), vec2<f32>(0.0)), vec4<f32>(1.0));
    if (tri.flags & FLAG_UVS) != 0u {
        s.uv = lerp3_v2(w, a.uv.xy, b.uv.xy, c.uv.xy);
//#if textures
        if materials[tri.material].texture >= 0 {
            let vp = globals.view_proj;
            s.duv = uv_derivatives(vp * vec4<f32>(a.position.xyz, 1.0), vp * vec4<f32>(b.position.xyz, 1.0), vp * vec4<f32>(c.position.xyz, 1.0), a.uv.xy, b.uv.xy, c.uv.xy, pixel, vec2<f32>(f32(globals.width), f32(globals.height)));
        }
//#endif
    }
    if (tri.flags & FLAG_COLORS) != 0u {
        s.color = lerp3_v4(w, a.color, b.color, c.color);
    }
    return s;
}

fn alpha_at(in: VsOut) -> f32 {
    let tri = triangles[in.prim];
    let m = materials[tri.material];
    let s = uv_and_color(tri, in.bary, in.position.xy);
    return surface_albedo(m, s.uv, s.duv, s.color).w;
}

fn face_normal(tri: GpuTriangle, flipped: bool) -> vec3<f32> {
    let p0 = vertices[tri.v0].position.xyz;
    let p1 = vertices[tri.v1].position.xyz;
    let p2 = vertices[tri.v2].position.xyz;
    return try_normalize(cross(p1 - p0, p2 - p0), vec3<f32>(0.0, 0.0, 1.0)) * select(1.0, -1.0, flipped);
}

fn shade(in: VsOut) -> Fragment {
    let tri = triangles[in.prim];
    let m = materials[tri.material];
    let a = vertices[tri.v0];
    let b = vertices[tri.v1];
    let c = vertices[tri.v2];
    let wp = in.bary;
    let surf = uv_and_color(tri, wp, in.position.xy);
    let albedo = surface_albedo(m, surf.uv, surf.duv, surf.color);
    let lit = m.unlit == 0u;
    let mode = shading_mode(m);
    let grazing = globals.grazing != 0u;
    var pos = vec3<f32>(0.0);
    if (lit && mode == 2u) || grazing {
        pos = lerp3_v3(wp, a.position.xyz, b.position.xyz, c.position.xyz);
    }
    let flipped = in.flipped != 0u;
    let face = face_normal(tri, flipped);
    var normal = face;
    var refl = Reflectance(vec3<f32>(0.0), vec3<f32>(0.0));
    if lit {
        if mode == 0u {
            refl = Reflectance(in.flat_diffuse, in.flat_specular);
        } else if mode == 1u {
            refl = Reflectance(in.gouraud_diffuse, in.gouraud_specular);
        } else {
            let s = select(1.0, -1.0, flipped);
            let n = phong_normal(wp, a.normal.xyz * s, b.normal.xyz * s, c.normal.xyz * s, face);
            normal = n;
            var fr: TangentFrame;
            if (tri.flags & FLAG_TANGENTS) != 0u {
                let tv = lerp3_v4(wp, a.tangent, b.tangent, c.tangent);
                fr = tangent_frame(n, tv.xyz, tv.w);
            } else {
                fr = tangent_frame(n, orthonormal_tangent(n), 1.0);
            }
            let v = try_normalize(globals.eye.xyz - pos, n);
            refl = illuminate(m, pos, n, fr.t, fr.b, v);
        }
    }
    let radiance = surface_radiance(m, albedo.xyz, refl);
    var path = 1.0;
    if grazing {
        let v = try_normalize(globals.eye.xyz - pos, normal);
        path = path_factor(dot(normal, v));
    }
    return make_fragment(m, globals.opacity_model, radiance, clamp(albedo.w, 0.0, 1.0), path, fragment_depth(in), in.prim);
}

// The opacity `shade` would give, without the illumination (for the
// painters' transmittance pass).
fn shade_opacity(in: VsOut) -> vec3<f32> {
    let tri = triangles[in.prim];
    let m = materials[tri.material];
    let wp = in.bary;
    let surf = uv_and_color(tri, wp, in.position.xy);
    let albedo = surface_albedo(m, surf.uv, surf.duv, surf.color);
    var path = 1.0;
    if globals.grazing != 0u {
        let a = vertices[tri.v0];
        let b = vertices[tri.v1];
        let c = vertices[tri.v2];
        let pos = lerp3_v3(wp, a.position.xyz, b.position.xyz, c.position.xyz);
        let flipped = in.flipped != 0u;
        let face = face_normal(tri, flipped);
        var normal = face;
        if m.unlit == 0u && shading_mode(m) == 2u {
            let s = select(1.0, -1.0, flipped);
            normal = phong_normal(wp, a.normal.xyz * s, b.normal.xyz * s, c.normal.xyz * s, face);
        }
        let v = try_normalize(globals.eye.xyz - pos, normal);
        path = path_factor(dot(normal, v));
    }
    return make_opacity(m, globals.opacity_model, clamp(albedo.w, 0.0, 1.0), path);
}

// Flattened index of a compute invocation over a 2D grid of 64-wide groups.
fn flat_index(gid: vec3<u32>, nwg: vec3<u32>) -> u32 {
    return gid.x + gid.y * nwg.x * 64u;
}
