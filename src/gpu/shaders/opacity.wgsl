// opacity.wgsl: mirrors src/shading/opacity.rs function by function.
//
// WGSL has neither expm1 nor log1p; both are polyfilled here:
// * expm1: Taylor series (Horner, 9 terms) for |x| < 0.5, where `exp(x) - 1`
//   would cancel, and `exp(x) - 1` elsewhere. The series' truncation error
//   below 0.5 is x^10/10! < 3e-10 relative; above, the result is at least
//   0.39 in magnitude, so exp's few-ULP error stays a few ULP.
// * log1p: for |x| < 0.5 the series `2 atanh(s)`, `s = x / (2 + x)`
//   (|s| <= 1/3, 10 odd terms: truncation below 1e-10 relative); `log(1 + x)`
//   elsewhere. (Goldberg's `log(u) x / (u - 1)` was tried first and
//   rejected: it needs a log accurate near 1, and GPU logs are only
//   accurate to an absolute error there, 3% off at x = -1e-7 on lavapipe.)
// `alpha_optical_depth(1)` returns f32::MAX rather than +inf (WGSL has no
// infinity constant); every opacity and transmittance computed from it is
// the same as from +inf (1, 1 and 0).

const MAX_PATH_FACTOR: f32 = 16.0;
const F32_MAX: f32 = 0x1.fffffep+127f;

fn expm1(x: f32) -> f32 {
    if abs(x) < 0.5 {
        // x (1 + x/2 (1 + x/3 (1 + ... (1 + x/9)))).
        var s = 1.0 + x / 9.0;
        s = 1.0 + x / 8.0 * s;
        s = 1.0 + x / 7.0 * s;
        s = 1.0 + x / 6.0 * s;
        s = 1.0 + x / 5.0 * s;
        s = 1.0 + x / 4.0 * s;
        s = 1.0 + x / 3.0 * s;
        s = 1.0 + x / 2.0 * s;
        return x * s;
    }
    return exp(x) - 1.0;
}

fn log1p(x: f32) -> f32 {
    if abs(x) < 0.5 {
        let s = x / (2.0 + x);
        let s2 = s * s;
        var p = 1.0 / 19.0;
        p = 1.0 / 17.0 + s2 * p;
        p = 1.0 / 15.0 + s2 * p;
        p = 1.0 / 13.0 + s2 * p;
        p = 1.0 / 11.0 + s2 * p;
        p = 1.0 / 9.0 + s2 * p;
        p = 1.0 / 7.0 + s2 * p;
        p = 1.0 / 5.0 + s2 * p;
        p = 1.0 / 3.0 + s2 * p;
        p = 1.0 + s2 * p;
        return 2.0 * s * p;
    }
    return log(1.0 + x);
}

fn alpha_optical_depth(alpha: f32) -> f32 {
    if alpha >= 1.0 {
        return F32_MAX;
    } else if alpha <= 0.0 {
        return 0.0;
    }
    return -log1p(-alpha);
}

fn optical_depth(alpha: f32, absorption: vec3<f32>, thickness: f32, path_factor: f32) -> vec3<f32> {
    let tau = vec3<f32>(alpha_optical_depth(alpha)) + absorption * thickness;
    return tau * path_factor;
}

fn exact_opacity(tau: f32) -> f32 {
    // `!(tau > 0)` also catches NaN.
    if !(tau > 0.0) {
        return 0.0;
    }
    return min(-expm1(-tau), 1.0);
}

fn linear_opacity(tau: f32) -> f32 {
    if tau != tau {
        return 0.0;
    }
    return clamp(tau, 0.0, 1.0);
}

fn transmittance(tau: f32) -> f32 {
    if !(tau > 0.0) {
        return 1.0;
    }
    return exp(-tau);
}

// OpacityModel: 0 exact, 1 linear.
fn model_opacity(model: u32, tau: f32) -> f32 {
    if model == 1u {
        return linear_opacity(tau);
    }
    return exact_opacity(tau);
}
