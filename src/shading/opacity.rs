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
