// conformance.wgsl: runs the shading functions over a table of inputs so
// that a test can compare them with the Rust functions (src/gpu/conformance.rs
// lists the operations). Not part of any render.

@group(2) @binding(0) var<storage, read> conf_cases: array<ConformanceCase>;
@group(2) @binding(1) var<storage, read_write> conf_out: array<vec4<f32>>;

@compute @workgroup_size(64)
fn cs_conformance(@builtin(global_invocation_id) gid: vec3<u32>) {
    let i = gid.x;
    if i >= arrayLength(&conf_cases) {
        return;
    }
    let c = conf_cases[i];
    var r0 = vec4<f32>(0.0);
    var r1 = vec4<f32>(0.0);
    switch c.op {
        case 0u: {
            r0.x = expm1(c.a.x);
        }
        case 1u: {
            r0.x = exact_opacity(c.a.x);
        }
        case 2u: {
            r0.x = linear_opacity(c.a.x);
        }
        case 3u: {
            r0.x = transmittance(c.a.x);
        }
        case 4u: {
            r0.x = exact_opacity(alpha_optical_depth(c.a.x));
        }
        case 5u: {
            var m: GpuMaterial;
            m.model = c.model;
            m.params = c.a;
            m.spec_color = c.b;
            let f = brdf(m, vec3<f32>(0.0, 0.0, 1.0), vec3<f32>(1.0, 0.0, 0.0), vec3<f32>(0.0, 1.0, 0.0), c.c.xyz, c.d.xyz);
            r0 = vec4<f32>(f.diffuse, 0.0);
            r1 = vec4<f32>(f.specular, 0.0);
        }
        case 6u: {
            r0.x = beckmann(c.a.x, c.a.y);
            r0.y = geometric_attenuation(c.a.x, c.a.z, c.a.w, c.b.x);
            r0.z = ashikhmin_exponent(c.b.y, c.b.z, c.b.w, c.c.x);
            r1 = vec4<f32>(fresnel_schlick(c.d.xyz, c.d.w), 0.0);
        }
        case 7u: {
            r0 = vec4<f32>(orthonormal_tangent(c.a.xyz), 0.0);
            r1 = vec4<f32>(phong_normal(c.b.xyz, vec3<f32>(1.0, 0.0, 0.0), vec3<f32>(0.0, 1.0, 0.0), c.c.xyz, vec3<f32>(0.0, 0.0, 1.0)), 0.0);
        }
        default: {
            r0.x = log1p(c.a.x);
        }
    }
    conf_out[2u * i] = r0;
    conf_out[2u * i + 1u] = r1;
}

// The A-buffer's per-pixel sort (abuffer.wgsl `sort_keys`) over a hand-made
// key list, all of `frag_keys` one pixel (src/gpu/conformance.rs `sort_keys`).
@compute @workgroup_size(1)
fn cs_sort_conformance() {
    sort_keys(0u, arrayLength(&frag_keys));
}
