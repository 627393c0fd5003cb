// interpolate.wgsl: mirrors src/shading/interpolate.rs function by function.
//
// `barycentric` has no WGSL twin: for the passes that shade as they draw,
// the hardware rasterizer produces both weight sets (the A-buffer's resolve
// computes them itself, with `perspective_correct`, in refragment.wgsl).
// The vertex stage (vertex.wgsl) emits
// the unit barycentrics of the original triangle twice, once perspective
// interpolated (the CPU's `Weights::persp`) and once `@interpolate(linear)`
// (the CPU's `Weights::screen`); clipping keeps them relative to the
// original three vertices, as the CPU's clipped-vertex lambdas do.

const MIN_NORMAL_LENGTH: f32 = 1e-4;

// Screen derivatives of the texture coordinate at a pixel (per pixel step,
// x right, y down). Declared in every variant: `surface_albedo` takes one.
struct UvDerivatives {
    dx: vec2<f32>,
    dy: vec2<f32>,
}

// Whether `x` is finite (neither infinite nor NaN), from its bits so that no
// compiler can assume it away.
fn is_finite(x: f32) -> bool {
    return (bitcast<u32>(x) & 0x7f800000u) != 0x7f800000u;
}

// glam's `try_normalize`, with the `None` case replaced by `fallback`.
fn try_normalize(v: vec3<f32>, fallback: vec3<f32>) -> vec3<f32> {
    let len = length(v);
    if len > 0.0 {
        let rcp = 1.0 / len;
        if is_finite(rcp) && rcp > 0.0 {
            return v * rcp;
        }
    }
    return fallback;
}

// Whether `try_normalize` would succeed.
fn can_normalize(v: vec3<f32>) -> bool {
    let len = length(v);
    if len > 0.0 {
        let rcp = 1.0 / len;
        return is_finite(rcp) && rcp > 0.0;
    }
    return false;
}

fn lerp3_f32(w: vec3<f32>, a: f32, b: f32, c: f32) -> f32 {
    return a * w.x + b * w.y + c * w.z;
}

fn lerp3_v2(w: vec3<f32>, a: vec2<f32>, b: vec2<f32>, c: vec2<f32>) -> vec2<f32> {
    return a * w.x + b * w.y + c * w.z;
}

fn lerp3_v3(w: vec3<f32>, a: vec3<f32>, b: vec3<f32>, c: vec3<f32>) -> vec3<f32> {
    return a * w.x + b * w.y + c * w.z;
}

fn lerp3_v4(w: vec3<f32>, a: vec4<f32>, b: vec4<f32>, c: vec4<f32>) -> vec4<f32> {
    return a * w.x + b * w.y + c * w.z;
}

fn phong_normal(w: vec3<f32>, n0: vec3<f32>, n1: vec3<f32>, n2: vec3<f32>, face: vec3<f32>) -> vec3<f32> {
    let n = lerp3_v3(w, n0, n1, n2);
    let len = length(n);
    if !(len >= MIN_NORMAL_LENGTH) || dot(n, face) < 0.0 {
        return face;
    }
    return n / len;
}

fn orthonormal_tangent(n: vec3<f32>) -> vec3<f32> {
    // copysign(1, n.z): the sign bit decides, so -0.0 gives -1 as in Rust.
    let sign = select(1.0, -1.0, (bitcast<u32>(n.z) & 0x80000000u) != 0u);
    let a = -1.0 / (sign + n.z);
    let b = n.x * n.y * a;
    return vec3<f32>(1.0 + sign * n.x * n.x * a, sign * b, -sign * n.x);
}

struct TangentFrame {
    t: vec3<f32>,
    b: vec3<f32>,
}

fn tangent_frame(n: vec3<f32>, t: vec3<f32>, sign: f32) -> TangentFrame {
    let g = t - n * dot(n, t);
    var tt: vec3<f32>;
    if can_normalize(g) {
        tt = try_normalize(g, n);
    } else {
        tt = orthonormal_tangent(n);
    }
    let s = select(1.0, -1.0, sign < 0.0);
    return TangentFrame(tt, cross(n, tt) * s);
}

//#if textures
// d(uv)/dx and d(uv)/dy of the perspective-correct uv at framebuffer position
// `pixel` (the pixel centre, `position.xy`), analytic from the triangle's
// clip-space vertices (2D homogeneous rasterization; the derivation is in
// interpolate.rs). Not `dpdx`/`dpdy`: a quad's differences, which neither the
// CPU nor a compute pass re-shading one fragment could reproduce.
fn uv_derivatives(c0: vec4<f32>, c1: vec4<f32>, c2: vec4<f32>, uv0: vec2<f32>, uv1: vec2<f32>, uv2: vec2<f32>, pixel: vec2<f32>, size: vec2<f32>) -> UvDerivatives {
    let v0 = c0.xyw;
    let v1 = c1.xyw;
    let v2 = c2.xyw;
    let r0 = cross(v1, v2);
    let r1 = cross(v2, v0);
    let r2 = cross(v0, v1);
    let ndc = vec3<f32>(2.0 * pixel.x / size.x - 1.0, 1.0 - 2.0 * pixel.y / size.y, 1.0);
    let q = vec3<f32>(dot(r0, ndc), dot(r1, ndc), dot(r2, ndc));
    let s = q.x + q.y + q.z;
    let t = (uv0 * q.x + uv1 * q.y + uv2 * q.z) / s;
    let sx = r0.x + r1.x + r2.x;
    let sy = r0.y + r1.y + r2.y;
    let nx = uv0 * r0.x + uv1 * r1.x + uv2 * r2.x;
    let ny = uv0 * r0.y + uv1 * r1.y + uv2 * r2.y;
    return UvDerivatives((nx - t * sx) / s * (2.0 / size.x), (ny - t * sy) / s * (-2.0 / size.y));
}
//#endif
