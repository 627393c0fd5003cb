//! Opacity models: how an optical depth `tau` becomes an opacity, per channel.
//!
//! Mirrored in `gpu/shaders/opacity.wgsl`, function by function.
//!
//! 1. **Exact emission-absorption.** A slab of optical depth `tau` transmits
//!    `T = exp(-tau)` and has opacity `1 - T`, computed as `-expm1(-tau)` so
//!    that small `tau` keeps its digits (`1 - exp(-1e-8)` is 0 in f32,
//!    `-expm1(-1e-8)` is 1e-8). For `tau = +inf` the opacity is exactly 1;
//!    it never leaves [0, 1].
//! 2. **Linearised alpha.** The first-order expansion `a = tau`, clamped to
//!    [0, 1]. Unclamped, the seed's form `I1*tau + I2*exp(-tau)` grows without
//!    bound for stiff `tau` (emitted light above the source radiance); the
//!    clamp caps it at the opaque result. Error against the exact model:
//!    `tau - (1 - exp(-tau)) = tau^2/2 - tau^3/6 + ...`, so at most `tau^2/2`
//!    for small `tau`, and at most `1/e` (at `tau = 1`) anywhere.
//!
//! Rejected alternative: one function with a `linear: bool` flag; two named
//! functions read better beside the compositing operators.

use glam::Vec3;

/// Largest factor by which grazing view angles may lengthen the path
/// through a slab (`1/|n.v|`, clamped). Keeps silhouettes finite.
pub const MAX_PATH_FACTOR: f32 = 16.0;

/// Optical depth of a surface alpha: the `tau` whose exact opacity is `alpha`,
/// `-ln(1 - alpha)`, computed as `-ln_1p(-alpha)`; `+inf` at alpha 1.
#[inline]
pub fn alpha_optical_depth(alpha: f32) -> f32 {
    if alpha >= 1.0 {
        f32::INFINITY
    } else if alpha <= 0.0 {
        0.0
    } else {
        -(-alpha).ln_1p()
    }
}

/// Per-channel optical depth of a material slab: the surface alpha's depth
/// plus `absorption * thickness`, times the (clamped) path factor.
#[inline]
pub fn optical_depth(alpha: f32, absorption: Vec3, thickness: f32, path_factor: f32) -> Vec3 {
    let tau = Vec3::splat(alpha_optical_depth(alpha)) + absorption * thickness;
    // inf * factor stays inf; factor is finite and >= 1.
    tau * path_factor
}

/// Per-channel opacity of a slab of surface alpha `alpha`, absorption
/// `absorption` over `thickness`, seen with path factor `path`, under
/// `model`. Fast paths that are exact, not approximations: with no
/// absorption and no path stretch the exact opacity is `alpha` itself
/// (`-expm1(ln_1p(-alpha))` would only add rounding), and a grey optical
/// depth is turned into an opacity once, not per channel.
#[inline]
pub fn slab_opacity(
    model: OpacityModel,
    alpha: f32,
    absorption: Vec3,
    thickness: f32,
    path: f32,
) -> Vec3 {
    let plain = (absorption == Vec3::ZERO || thickness == 0.0) && path == 1.0;
    if plain && model == OpacityModel::Exact {
        return Vec3::splat(alpha.clamp(0.0, 1.0));
    }
    let tau = optical_depth(alpha, absorption, thickness, path);
    if tau.x == tau.y && tau.y == tau.z {
        Vec3::splat(model.opacity(tau.x))
    } else {
        Vec3::new(
            model.opacity(tau.x),
            model.opacity(tau.y),
            model.opacity(tau.z),
        )
    }
}

/// Exact opacity `1 - exp(-tau)` as `-expm1(-tau)`, in [0, 1]; NaN-free for
/// every `tau >= 0` including `+inf`.
#[inline]
pub fn exact_opacity(tau: f32) -> f32 {
    if tau.is_nan() || tau <= 0.0 {
        0.0
    } else {
        // exp_m1(-inf) = -1 exactly.
        (-(-tau).exp_m1()).min(1.0)
    }
}

/// Linearised opacity `tau` clamped to [0, 1].
#[inline]
pub fn linear_opacity(tau: f32) -> f32 {
    if tau.is_nan() {
        0.0
    } else {
        tau.clamp(0.0, 1.0)
    }
}

/// Exact transmittance `exp(-tau)`: underflows to 0, never NaN.
#[inline]
pub fn transmittance(tau: f32) -> f32 {
    if tau.is_nan() || tau <= 0.0 {
        1.0
    } else {
        (-tau).exp()
    }
}

/// The opacity model, chosen per render.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash, serde::Serialize, serde::Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum OpacityModel {
    /// [`exact_opacity`].
    Exact,
    /// [`linear_opacity`].
    Linear,
}

impl OpacityModel {
    /// Both models.
    pub const ALL: [OpacityModel; 2] = [OpacityModel::Exact, OpacityModel::Linear];
    /// Name as the CLI writes it.
    pub fn name(self) -> &'static str {
        match self {
            OpacityModel::Exact => "exact",
            OpacityModel::Linear => "linear",
        }
    }
    /// Opacity of optical depth `tau` under this model.
    #[inline]
    pub fn opacity(self, tau: f32) -> f32 {
        match self {
            OpacityModel::Exact => exact_opacity(tau),
            OpacityModel::Linear => linear_opacity(tau),
        }
    }
}

impl std::str::FromStr for OpacityModel {
    type Err = crate::Error;
    fn from_str(s: &str) -> crate::Result<Self> {
        match s {
            "exact" => Ok(OpacityModel::Exact),
            "linear" => Ok(OpacityModel::Linear),
            _ => Err(crate::Error::UnknownName {
                kind: "opacity model",
                name: s.into(),
                known: "exact, linear".into(),
            }),
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn exact_keeps_small_tau() {
        // Relative error of one f32 ulp or so: expm1 is accurate there.
        let o = exact_opacity(1e-8);
        assert!((o - 1e-8).abs() <= 1e-8 * 1e-6, "{o}");
    }

    #[test]
    fn extremes_are_finite_and_in_range() {
        for tau in [0.0, 1e-30, 1e-8, 0.5, 1.0, 88.0, 1e4, 1e30, f32::INFINITY] {
            for m in OpacityModel::ALL {
                let o = m.opacity(tau);
                assert!((0.0..=1.0).contains(&o), "{m:?} {tau} -> {o}");
            }
            assert!((0.0..=1.0).contains(&transmittance(tau)));
        }
        assert_eq!(exact_opacity(f32::INFINITY), 1.0);
        assert_eq!(transmittance(1e4), 0.0);
    }

    #[test]
    fn each_function_at_its_edges() {
        assert_eq!(alpha_optical_depth(1.0), f32::INFINITY);
        assert_eq!(alpha_optical_depth(1.5), f32::INFINITY);
        assert_eq!(alpha_optical_depth(0.0), 0.0);
        assert_eq!(alpha_optical_depth(-0.5), 0.0);
        // -ln(1 - 0.5) = ln 2, to an ulp.
        let ln2 = alpha_optical_depth(0.5);
        assert!(
            (ln2 - std::f32::consts::LN_2).abs() <= f32::EPSILON,
            "{ln2}"
        );
        for bad in [f32::NAN, -1.0, -0.0] {
            assert_eq!(exact_opacity(bad), 0.0, "{bad}");
            assert_eq!(transmittance(bad), 1.0, "{bad}");
        }
        assert_eq!(linear_opacity(f32::NAN), 0.0);
        assert_eq!(linear_opacity(-1.0), 0.0);
        assert_eq!(linear_opacity(0.25), 0.25);
        assert_eq!(linear_opacity(2.0), 1.0);
        // exp(-ln 2) = 1/2, to an ulp.
        let half = transmittance(std::f32::consts::LN_2);
        assert!((half - 0.5).abs() <= f32::EPSILON, "{half}");
        let o = exact_opacity(std::f32::consts::LN_2);
        assert!((o - 0.5).abs() <= f32::EPSILON, "{o}");
    }

    #[test]
    fn slab_opacity_takes_each_term_and_its_fast_paths_are_exact() {
        // 8 eps: a few f32 roundings on either side (ln_1p and expm1 here,
        // exp and 0.7's own rounding in the expectation); a missing or
        // doubled term is off by 1e-2 or more.
        let close = |a: Vec3, b: Vec3| (a - b).abs().max_element() <= 8.0 * f32::EPSILON;
        let exact = OpacityModel::Exact;
        // No absorption (or no thickness) and no stretch: alpha itself, bit
        // for bit. 0.123 is one of the alphas (47 of 0.001..0.999) whose
        // round trip through ln_1p and expm1 is not exact (0.12300001), so
        // only the fast path gives it back.
        for a in [0.3, 0.123] {
            assert_eq!(slab_opacity(exact, a, Vec3::ZERO, 0.0, 1.0), Vec3::splat(a));
            assert_eq!(
                slab_opacity(exact, a, Vec3::new(1.0, 2.0, 3.0), 0.0, 1.0),
                Vec3::splat(a)
            );
            assert_eq!(slab_opacity(exact, a, Vec3::ZERO, 5.0, 1.0), Vec3::splat(a));
        }
        assert_ne!(exact_opacity(alpha_optical_depth(0.123)), 0.123);
        assert_eq!(slab_opacity(exact, 0.3, Vec3::ONE, 2.0, 1.0).x, {
            exact_opacity(alpha_optical_depth(0.3) + 2.0)
        });
        // Absorption per channel over the thickness: 1 - (1 - a) exp(-k d).
        let k = Vec3::new(1.0, 2.0, 3.0);
        let got = slab_opacity(exact, 0.3, k, 0.5, 1.0);
        let want = Vec3::ONE - 0.7 * (-k * 0.5).exp();
        assert!(close(got, want), "{got} vs {want}");
        assert!(got.x < got.y && got.y < got.z, "{got}");
        // Two channels alike and the third not is not grey (the shortcut
        // takes one channel's opacity for all three only when all agree).
        for k in [Vec3::new(1.0, 1.0, 3.0), Vec3::new(1.0, 3.0, 3.0)] {
            let got = slab_opacity(exact, 0.3, k, 0.5, 1.0);
            let want = Vec3::ONE - 0.7 * (-k * 0.5).exp();
            assert!(close(got, want), "{k}: {got} vs {want}");
        }
        // The path factor stretches the whole depth: 1 - (1 - a)^2 at 2.
        let got = slab_opacity(exact, 0.3, Vec3::ZERO, 0.0, 2.0);
        assert!(close(got, Vec3::splat(0.51)), "{got}");
        let got = slab_opacity(exact, 0.3, k, 0.5, 2.0);
        let want = Vec3::ONE - 0.49 * (-k).exp();
        assert!(close(got, want), "{got} vs {want}");
        // Linear has no fast path: tau = -ln(0.7) = 0.3567, not 0.3.
        let lin = slab_opacity(OpacityModel::Linear, 0.3, Vec3::ZERO, 0.0, 1.0);
        assert!(close(lin, Vec3::splat(-(0.7f32.ln()))), "{lin}");
        let lin = slab_opacity(OpacityModel::Linear, 0.3, k, 0.5, 1.0);
        let want = (Vec3::splat(-(0.7f32.ln())) + k * 0.5).min(Vec3::ONE);
        assert!(close(lin, want), "{lin} vs {want}");
        // Opaque stays opaque whatever the rest.
        assert_eq!(slab_opacity(exact, 1.0, k, 0.5, 3.0), Vec3::ONE);
    }

    #[test]
    fn model_names_round_trip_and_unknown_names_are_errors() {
        for m in OpacityModel::ALL {
            assert_eq!(m.name().parse::<OpacityModel>().unwrap(), m);
        }
        assert_eq!(OpacityModel::Exact.name(), "exact");
        assert_eq!(OpacityModel::Linear.name(), "linear");
        assert_eq!(OpacityModel::Linear.opacity(2.0), 1.0);
        assert!(OpacityModel::Exact.opacity(2.0) < 1.0);
        let e = "lineal".parse::<OpacityModel>().unwrap_err().to_string();
        assert!(e.contains("lineal") && e.contains("exact, linear"), "{e}");
    }

    #[test]
    fn alpha_round_trips_through_exact() {
        for a in [0.0f32, 1e-7, 0.1, 0.45, 0.9, 0.999_999, 1.0] {
            let back = exact_opacity(alpha_optical_depth(a));
            // ln_1p then expm1: a few ulps of a.
            assert!(
                (back - a).abs() <= 4.0 * f32::EPSILON * a.max(1e-30),
                "{a} -> {back}"
            );
        }
    }
}
