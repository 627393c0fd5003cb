// illumination.wgsl: mirrors src/shading/illumination.rs function by
// function, with the same guards (no NaN: every division guarded, light
// below the horizon contributes nothing, specular needs n.v > 0).
//
// A material's model is `GpuMaterial.model`: 0 Phong, 1 Blinn-Phong,
// 2 Cook-Torrance, 3 Ashikhmin-Shirley; `params` and `spec_color` hold its
// parameters as src/gpu/layout.rs documents.
//
// `//#if MODEL` blocks hold each model's code: a variant is built with only
// the models its scene uses (src/gpu/variants.rs).

const PI: f32 = 3.14159265358979323846;

struct Reflectance {
    diffuse: vec3<f32>,
    specular: vec3<f32>,
}

// Rust's `powf` on [0, inf) x [0, inf): WGSL's `pow` is undefined at x = 0
// (and gives NaN for 0^0), Rust's is 0 (1 for y = 0).
fn powf(x: f32, y: f32) -> f32 {
    if y == 0.0 {
        return 1.0;
    }
    if x <= 0.0 {
        return 0.0;
    }
    return pow(x, y);
}

//#if cook_torrance || ashikhmin_shirley
// `powi(5)`.
fn powi5(x: f32) -> f32 {
    let x2 = x * x;
    return x2 * x2 * x;
}

fn fresnel_schlick(f0: vec3<f32>, cos_theta: f32) -> vec3<f32> {
    let m = powi5(1.0 - clamp(cos_theta, 0.0, 1.0));
    return f0 + (vec3<f32>(1.0) - f0) * m;
}

//#endif
//#if cook_torrance
fn beckmann(n_dot_h: f32, m: f32) -> f32 {
    let c2 = max(n_dot_h * n_dot_h, 1e-12);
    let tan2 = (1.0 - c2) / c2;
    let m2 = m * m;
    return exp(-tan2 / m2) / (PI * m2 * c2 * c2);
}
//#endif

//#if cook_torrance
fn geometric_attenuation(n_dot_h: f32, n_dot_v: f32, n_dot_l: f32, v_dot_h: f32) -> f32 {
    let vh = max(v_dot_h, 1e-12);
    return min(min(2.0 * n_dot_h * n_dot_v / vh, 2.0 * n_dot_h * n_dot_l / vh), 1.0);
}
//#endif

//#if ashikhmin_shirley
fn ashikhmin_exponent(h_dot_t: f32, h_dot_b: f32, nu: f32, nv: f32) -> f32 {
    let t2 = h_dot_t * h_dot_t;
    let b2 = h_dot_b * h_dot_b;
    let s = t2 + b2;
    if s < 1e-12 {
        return 0.5 * (nu + nv);
    }
    return (nu * t2 + nv * b2) / s;
}
//#endif

fn brdf(m: GpuMaterial, n: vec3<f32>, t: vec3<f32>, b: vec3<f32>, l: vec3<f32>, v: vec3<f32>) -> Reflectance {
    let nl = dot(n, l);
    let nv = dot(n, v);
    var out = Reflectance(vec3<f32>(0.0), vec3<f32>(0.0));
    if nl <= 0.0 {
        return out;
    }
    let h_ok = can_normalize(l + v);
    let spec_ok = nv > 0.0 && h_ok;
    let h = try_normalize(l + v, n);
    let nh = max(dot(n, h), 0.0);
    let p = m.params;
    switch m.model {
//#if phong
        case 0u: {
            // Phong: ka, kd, ks, shininess.
            let r = 2.0 * nl * n - l;
            let rv = max(dot(r, v), 0.0);
            var s = 0.0;
            if nv > 0.0 {
                s = p.z * (p.w + 2.0) / (2.0 * PI) * powf(rv, p.w);
            }
            out = Reflectance(vec3<f32>(p.y / PI), vec3<f32>(s));
        }
//#endif
//#if blinn_phong
        case 1u: {
            // Blinn-Phong: ka, kd, ks, shininess.
            var s = 0.0;
            if spec_ok {
                s = p.z * (p.w + 8.0) / (8.0 * PI) * powf(nh, p.w);
            }
            out = Reflectance(vec3<f32>(p.y / PI), vec3<f32>(s));
        }
//#endif
//#if cook_torrance
        case 2u: {
            // Cook-Torrance: roughness, kd; spec_color = f0.
            var specular = vec3<f32>(0.0);
            if spec_ok {
                let vh = max(dot(v, h), 0.0);
                let d = beckmann(nh, p.x);
                let f = fresnel_schlick(m.spec_color.xyz, vh);
                let g = geometric_attenuation(nh, nv, nl, vh);
                specular = f * (d * g / max(4.0 * nl * nv, 1e-12));
            }
            out = Reflectance(vec3<f32>(p.y / PI), specular);
        }
//#endif
//#if ashikhmin_shirley
        case 3u: {
            // Ashikhmin-Shirley: nu, nv, rd; spec_color = rs.
            let rs = m.spec_color.xyz;
            let diffuse_scalar = 28.0 * p.z / (23.0 * PI);
            let lobe_l = 1.0 - powi5(1.0 - 0.5 * max(nl, 0.0));
            let lobe_v = 1.0 - powi5(1.0 - 0.5 * max(nv, 0.0));
            let diffuse = (vec3<f32>(1.0) - rs) * (diffuse_scalar * lobe_l * lobe_v);
            var specular = vec3<f32>(0.0);
            if spec_ok {
                let hk = max(dot(h, l), 1e-12);
                let e = ashikhmin_exponent(dot(h, t), dot(h, b), p.x, p.y);
                let norm = sqrt((p.x + 1.0) * (p.y + 1.0)) / (8.0 * PI);
                let s = norm * powf(nh, e) / (hk * max(nl, nv));
                specular = fresnel_schlick(rs, hk) * s;
            }
            out = Reflectance(diffuse, specular);
        }
//#endif
        default: {
            // A model this variant was built without: no material of the
            // scene uses it, so no fragment gets here.
        }
    }
    return out;
}

fn ambient_weight(m: GpuMaterial) -> f32 {
    switch m.model {
        case 0u, 1u: {
            return m.params.x;
        }
        case 2u: {
            return m.params.y;
        }
        default: {
            return m.params.z;
        }
    }
}

// Light kinds: 0 directional (vector = direction, value = irradiance),
// 1 point (vector = position, value = intensity), 2 ambient (value = radiance).
fn illuminate(m: GpuMaterial, pos: vec3<f32>, n: vec3<f32>, t: vec3<f32>, b: vec3<f32>, v: vec3<f32>) -> Reflectance {
    var out = Reflectance(vec3<f32>(0.0), vec3<f32>(0.0));
//#if lighting
    for (var i = 0u; i < globals.light_count; i++) {
        let light = lights[i];
        var l: vec3<f32>;
        var e: vec3<f32>;
        if light.kind == 0u {
            let d = -light.vector.xyz;
            if !can_normalize(d) {
                continue;
            }
            l = try_normalize(d, d);
            e = light.value.xyz;
        } else if light.kind == 1u {
            let d = light.vector.xyz - pos;
            let d2 = dot(d, d);
            if !can_normalize(d) {
                continue;
            }
            l = try_normalize(d, d);
            e = light.value.xyz / max(d2, 1e-8);
        } else {
            out.diffuse += light.value.xyz * ambient_weight(m);
            continue;
        }
        let nl = dot(n, l);
        if nl <= 0.0 {
            continue;
        }
        let f = brdf(m, n, t, b, l, v);
        out.diffuse += f.diffuse * e * nl;
        out.specular += f.specular * e * nl;
    }
//#endif
    return out;
}
