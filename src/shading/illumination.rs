//! Illumination models: BRDFs and the sum over lights.
//!
//! Mirrored in `gpu/shaders/illumination.wgsl`, function by function.
//!
//! Every model is written as a BRDF `f(l, v)` split into a diffuse part
//! (multiplied by the surface albedo at the fragment) and a specular part,
//! so that Gouraud can light per vertex and still texture per fragment:
//! radiance = albedo * diffuse + specular + emission.
//!
//! 1. Phong and Blinn-Phong use the energy-normalised, reciprocal forms
//!    (Lewis 1994): `kd/pi + ks (s+2)/(2 pi) (r.v)^s` and
//!    `kd/pi + ks (s+8)/(8 pi) (n.h)^s`. The classic `ks (r.v)^s` per unit
//!    irradiance is not reciprocal; we rejected it for that reason.
//! 2. Cook-Torrance: Beckmann `D`, Schlick `F`, the V-cavity `G` of
//!    Cook & Torrance 1982, `D F G / (4 (n.l)(n.v))`, plus `kd/pi` diffuse.
//! 3. Ashikhmin-Shirley 2000: anisotropic specular lobe with exponents
//!    `nu` along the tangent and `nv` along the bitangent, and their coupled
//!    diffuse term. With `nu == nv` it is isotropic.
//! 4. No NaN: every division is guarded; light below the horizon (`n.l <= 0`)
//!    contributes nothing; specular needs `n.v > 0`.

use super::transcendental::{exp, pow};
use crate::scene::{Illumination, Light};
use glam::Vec3;
use std::f32::consts::PI;

/// A BRDF value split into the part the albedo multiplies and the rest.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct Reflectance {
    /// Multiplied by the albedo (base colour) at the fragment.
    pub diffuse: Vec3,
    /// Added as is.
    pub specular: Vec3,
}

impl Reflectance {
    /// Reflected radiance for an albedo.
    #[inline]
    pub fn radiance(&self, albedo: Vec3) -> Vec3 {
        albedo * self.diffuse + self.specular
    }
}

/// `x^5` as `x (x^2)^2`: the multiplications `powi(5)` compiles to,
/// written out so that the lane-wise form (`lanes.rs`) is the same.
#[inline(always)]
pub fn fifth_power(x: f32) -> f32 {
    let x2 = x * x;
    x * (x2 * x2)
}

/// Schlick's Fresnel approximation.
#[inline]
pub fn fresnel_schlick(f0: Vec3, cos_theta: f32) -> Vec3 {
    let m = fifth_power(1.0 - cos_theta.clamp(0.0, 1.0));
    f0 + (Vec3::ONE - f0) * m
}

/// Beckmann microfacet distribution with RMS slope `m`, at `n.h`.
#[inline]
pub fn beckmann(n_dot_h: f32, m: f32) -> f32 {
    let c2 = (n_dot_h * n_dot_h).max(1e-12);
    let tan2 = (1.0 - c2) / c2;
    let m2 = m * m;
    exp(-tan2 / m2) / (PI * m2 * c2 * c2)
}

/// Cook-Torrance V-cavity geometric attenuation (masking and shadowing).
#[inline]
pub fn geometric_attenuation(n_dot_h: f32, n_dot_v: f32, n_dot_l: f32, v_dot_h: f32) -> f32 {
    let vh = v_dot_h.max(1e-12);
    (2.0 * n_dot_h * n_dot_v / vh)
        .min(2.0 * n_dot_h * n_dot_l / vh)
        .min(1.0)
}

/// Ashikhmin-Shirley exponent `(nu (h.t)^2 + nv (h.b)^2) / (1 - (n.h)^2)`,
/// written over `(h.t)^2 + (h.b)^2` (equal in an orthonormal frame) so that
/// it stays finite when `h = n`, where the mean exponent is used.
#[inline]
pub fn ashikhmin_exponent(h_dot_t: f32, h_dot_b: f32, nu: f32, nv: f32) -> f32 {
    let t2 = h_dot_t * h_dot_t;
    let b2 = h_dot_b * h_dot_b;
    let s = t2 + b2;
    if s < 1e-12 {
        0.5 * (nu + nv)
    } else {
        (nu * t2 + nv * b2) / s
    }
}

/// The BRDF `f(l, v)` of a model at a point with unit normal `n` and unit
/// tangent frame `(t, b)`; `l` and `v` are unit vectors away from the
/// surface. Zero where `n.l <= 0`.
pub fn brdf(model: &Illumination, n: Vec3, t: Vec3, b: Vec3, l: Vec3, v: Vec3) -> Reflectance {
    let nl = n.dot(l);
    let nv = n.dot(v);
    if nl <= 0.0 {
        return Reflectance::default();
    }
    let h = (l + v).try_normalize();
    let spec_ok = nv > 0.0 && h.is_some();
    let h = h.unwrap_or(n);
    let nh = n.dot(h).max(0.0);
    match *model {
        Illumination::Phong {
            kd, ks, shininess, ..
        } => {
            let r = 2.0 * nl * n - l;
            let rv = r.dot(v).max(0.0);
            let s = if nv > 0.0 {
                ks * (shininess + 2.0) / (2.0 * PI) * pow(rv, shininess)
            } else {
                0.0
            };
            Reflectance {
                diffuse: Vec3::splat(kd / PI),
                specular: Vec3::splat(s),
            }
        }
        Illumination::BlinnPhong {
            kd, ks, shininess, ..
        } => {
            let s = if spec_ok {
                ks * (shininess + 8.0) / (8.0 * PI) * pow(nh, shininess)
            } else {
                0.0
            };
            Reflectance {
                diffuse: Vec3::splat(kd / PI),
                specular: Vec3::splat(s),
            }
        }
        Illumination::CookTorrance { roughness, f0, kd } => {
            let specular = if spec_ok {
                cook_torrance_specular(f0, roughness, nl, nv, nh, v.dot(h))
            } else {
                Vec3::ZERO
            };
            Reflectance {
                diffuse: Vec3::splat(kd / PI),
                specular,
            }
        }
        Illumination::AshikhminShirley {
            nu,
            nv: nv_exp,
            rs,
            rd,
        } => {
            let diffuse = ashikhmin_diffuse(rs, rd, nl, nv);
            let specular = if spec_ok {
                let hk = h.dot(l);
                ashikhmin_specular(rs, nu, nv_exp, nl, nv, nh, hk, h.dot(t), h.dot(b))
            } else {
                Vec3::ZERO
            };
            Reflectance { diffuse, specular }
        }
    }
}

/// Cook-Torrance's specular term `D F G / (4 (n.l)(n.v))` from the cosines
/// (`vh = v.h`, clamped here), for [`brdf`] and its lane-wise form.
#[inline(always)]
pub fn cook_torrance_specular(
    f0: Vec3,
    roughness: f32,
    nl: f32,
    nv: f32,
    nh: f32,
    vh: f32,
) -> Vec3 {
    let vh = vh.max(0.0);
    let d = beckmann(nh, roughness);
    let f = fresnel_schlick(f0, vh);
    let g = geometric_attenuation(nh, nv, nl, vh);
    f * (d * g / (4.0 * nl * nv).max(1e-12))
}

/// Ashikhmin and Shirley's (2000) coupled diffuse term:
/// `28 rd / (23 pi) (1 - rs) (1 - (1 - n.l/2)^5) (1 - (1 - n.v/2)^5)`.
#[inline(always)]
pub fn ashikhmin_diffuse(rs: Vec3, rd: f32, nl: f32, nv: f32) -> Vec3 {
    let diffuse_scalar = 28.0 * rd / (23.0 * PI);
    let lobe = |x: f32| 1.0 - fifth_power(1.0 - 0.5 * x.max(0.0));
    (Vec3::ONE - rs) * (diffuse_scalar * lobe(nl) * lobe(nv))
}

/// Ashikhmin-Shirley's anisotropic specular lobe from the cosines
/// (`hk = h.l`, clamped here; `ht`, `hb` against the tangent frame).
#[allow(clippy::too_many_arguments)]
#[inline(always)]
pub fn ashikhmin_specular(
    rs: Vec3,
    nu: f32,
    nv_exp: f32,
    nl: f32,
    nv: f32,
    nh: f32,
    hk: f32,
    ht: f32,
    hb: f32,
) -> Vec3 {
    let hk = hk.max(1e-12);
    let e = ashikhmin_exponent(ht, hb, nu, nv_exp);
    let norm = ((nu + 1.0) * (nv_exp + 1.0)).sqrt() / (8.0 * PI);
    let s = norm * pow(nh, e) / (hk * nl.max(nv));
    fresnel_schlick(rs, hk) * s
}

/// Ambient weight of a model (how much ambient light the albedo reflects).
#[inline]
pub fn ambient_weight(model: &Illumination) -> f32 {
    match *model {
        Illumination::Phong { ka, .. } | Illumination::BlinnPhong { ka, .. } => ka,
        Illumination::CookTorrance { kd, .. } => kd,
        Illumination::AshikhminShirley { rd, .. } => rd,
    }
}

/// A light as the sum over lights reads it, with what is constant over a
/// frame worked out once ([`prepare_lights`]): a directional light's unit
/// vector towards it (normalised once per frame instead of once per
/// fragment and light; the same value either way).
#[derive(Clone, Copy, Debug)]
pub enum PreparedLight {
    /// Unit vector towards the light, and the irradiance.
    Directional {
        /// `normalize(-direction)`.
        l: Vec3,
        /// Irradiance.
        irradiance: Vec3,
    },
    /// A point light, as in [`Light::Point`].
    Point {
        /// Position.
        position: Vec3,
        /// Intensity.
        intensity: Vec3,
    },
    /// Ambient radiance, as in [`Light::Ambient`].
    Ambient {
        /// Radiance.
        radiance: Vec3,
    },
    /// A directional light without a direction (zero or not finite): it
    /// lights nothing.
    Dark,
}

impl From<&Light> for PreparedLight {
    #[inline]
    fn from(light: &Light) -> PreparedLight {
        match *light {
            Light::Directional {
                direction,
                irradiance,
            } => match (-direction).try_normalize() {
                Some(l) => PreparedLight::Directional { l, irradiance },
                None => PreparedLight::Dark,
            },
            Light::Point {
                position,
                intensity,
            } => PreparedLight::Point {
                position,
                intensity,
            },
            Light::Ambient { radiance } => PreparedLight::Ambient { radiance },
        }
    }
}

/// The lights of a frame, prepared for [`illuminate_prepared`].
pub fn prepare_lights(lights: &[Light]) -> Vec<PreparedLight> {
    lights.iter().map(PreparedLight::from).collect()
}

/// Outgoing radiance towards `v` at `pos` summed over `lights`, as a
/// [`Reflectance`] (BRDF times irradiance times `n.l`, plus ambient).
pub fn illuminate(
    model: &Illumination,
    lights: &[Light],
    pos: Vec3,
    n: Vec3,
    t: Vec3,
    b: Vec3,
    v: Vec3,
) -> Reflectance {
    sum_lights(
        model,
        lights.iter().map(PreparedLight::from),
        pos,
        n,
        t,
        b,
        v,
    )
}

/// [`illuminate`] over prepared lights: the same arithmetic, without the
/// per-fragment normalisation of directional lights (the CPU's Phong path).
#[inline]
pub fn illuminate_prepared(
    model: &Illumination,
    lights: &[PreparedLight],
    pos: Vec3,
    n: Vec3,
    t: Vec3,
    b: Vec3,
    v: Vec3,
) -> Reflectance {
    sum_lights(model, lights.iter().copied(), pos, n, t, b, v)
}

#[inline]
fn sum_lights(
    model: &Illumination,
    lights: impl Iterator<Item = PreparedLight>,
    pos: Vec3,
    n: Vec3,
    t: Vec3,
    b: Vec3,
    v: Vec3,
) -> Reflectance {
    let mut out = Reflectance::default();
    for light in lights {
        let (l, e) = match light {
            PreparedLight::Directional { l, irradiance } => (l, irradiance),
            PreparedLight::Dark => continue,
            PreparedLight::Point {
                position,
                intensity,
            } => {
                let d = position - pos;
                let d2 = d.length_squared();
                match d.try_normalize() {
                    // Clamped distance: a light on the surface is not infinitely bright.
                    Some(l) => (l, intensity / d2.max(1e-8)),
                    None => continue,
                }
            }
            PreparedLight::Ambient { radiance } => {
                out.diffuse += radiance * ambient_weight(model);
                continue;
            }
        };
        let nl = n.dot(l);
        if nl <= 0.0 {
            continue;
        }
        let f = brdf(model, n, t, b, l, v);
        out.diffuse += f.diffuse * e * nl;
        out.specular += f.specular * e * nl;
    }
    out
}

#[cfg(test)]
mod tests {
    use super::*;
    use proptest::prelude::*;

    fn unit(theta: f32, phi: f32) -> Vec3 {
        Vec3::new(
            theta.sin() * phi.cos(),
            theta.sin() * phi.sin(),
            theta.cos(),
        )
    }

    fn models() -> Vec<Illumination> {
        vec![
            Illumination::Phong {
                ka: 0.1,
                kd: 0.8,
                ks: 0.5,
                shininess: 20.0,
            },
            Illumination::BlinnPhong {
                ka: 0.1,
                kd: 0.8,
                ks: 0.5,
                shininess: 60.0,
            },
            Illumination::CookTorrance {
                roughness: 0.3,
                f0: Vec3::new(0.04, 0.5, 0.9),
                kd: 0.7,
            },
            Illumination::AshikhminShirley {
                nu: 10.0,
                nv: 400.0,
                rs: Vec3::splat(0.3),
                rd: 0.8,
            },
        ]
    }

    /// `brdf` in `f64` with the C library's `powf` and `exp`, from the
    /// same `f32` vectors: the oracle for the `f32` path and its own
    /// `transcendental::pow`/`exp`. Returns the diffuse and specular
    /// factors and the effective exponent (how much a relative error of
    /// the cosine the lobe is a power of grows in the lobe).
    fn brdf_f64(
        model: &Illumination,
        n: Vec3,
        t: Vec3,
        b: Vec3,
        l: Vec3,
        v: Vec3,
    ) -> ([f64; 3], [f64; 3], f64) {
        use std::f64::consts::PI;
        let d = |a: Vec3| [a.x as f64, a.y as f64, a.z as f64];
        let dot = |a: [f64; 3], b: [f64; 3]| a[0] * b[0] + a[1] * b[1] + a[2] * b[2];
        let (n, t, b, l, v) = (d(n), d(t), d(b), d(l), d(v));
        let (nl, nv) = (dot(n, l), dot(n, v));
        let zero = ([0.0; 3], [0.0; 3], 0.0);
        if nl <= 0.0 {
            return zero;
        }
        let hs = [l[0] + v[0], l[1] + v[1], l[2] + v[2]];
        let len = dot(hs, hs).sqrt();
        let h = hs.map(|c| c / len);
        let spec_ok = nv > 0.0;
        let nh = dot(n, h).max(0.0);
        let fresnel =
            |f0: Vec3, c: f64| d(f0).map(|f| f + (1.0 - f) * (1.0 - c.clamp(0.0, 1.0)).powi(5));
        match *model {
            Illumination::Phong {
                kd, ks, shininess, ..
            } => {
                let r = [0, 1, 2].map(|i| 2.0 * nl * n[i] - l[i]);
                let rv = dot(r, v).max(0.0);
                let sh = shininess as f64;
                let s = if spec_ok {
                    ks as f64 * (sh + 2.0) / (2.0 * PI) * rv.powf(sh)
                } else {
                    0.0
                };
                ([kd as f64 / PI; 3], [s; 3], sh)
            }
            Illumination::BlinnPhong {
                kd, ks, shininess, ..
            } => {
                let sh = shininess as f64;
                let s = if spec_ok {
                    ks as f64 * (sh + 8.0) / (8.0 * PI) * nh.powf(sh)
                } else {
                    0.0
                };
                ([kd as f64 / PI; 3], [s; 3], sh)
            }
            Illumination::CookTorrance { roughness, f0, kd } => {
                let m2 = roughness as f64 * roughness as f64;
                let c2 = (nh * nh).max(1e-12);
                let vh = dot(v, h).max(0.0);
                let dd = (-(1.0 - c2) / c2 / m2).exp() / (PI * m2 * c2 * c2);
                let g = (2.0 * nh * nv / vh.max(1e-12))
                    .min(2.0 * nh * nl / vh.max(1e-12))
                    .min(1.0);
                let k = dd * g / (4.0 * nl * nv).max(1e-12);
                let s = if spec_ok {
                    fresnel(f0, vh).map(|f| f * k)
                } else {
                    [0.0; 3]
                };
                ([kd as f64 / PI; 3], s, 2.0 / (c2 * m2) + 4.0)
            }
            Illumination::AshikhminShirley {
                nu,
                nv: nv_exp,
                rs,
                rd,
            } => {
                let (nu, nve) = (nu as f64, nv_exp as f64);
                let lobe = |x: f64| 1.0 - (1.0 - 0.5 * x.max(0.0)).powi(5);
                let diffuse =
                    d(rs).map(|r| 28.0 * rd as f64 / (23.0 * PI) * (1.0 - r) * lobe(nl) * lobe(nv));
                let (ht, hb) = (dot(h, t), dot(h, b));
                let sum = ht * ht + hb * hb;
                let e = if sum < 1e-12 {
                    0.5 * (nu + nve)
                } else {
                    (nu * ht * ht + nve * hb * hb) / sum
                };
                let hk = dot(h, l).max(1e-12);
                let k =
                    ((nu + 1.0) * (nve + 1.0)).sqrt() / (8.0 * PI) * nh.powf(e) / (hk * nl.max(nv));
                let s = if spec_ok {
                    fresnel(rs, hk).map(|f| f * k)
                } else {
                    [0.0; 3]
                };
                (diffuse, s, e + 5.0)
            }
        }
    }

    proptest! {
        /// The `f32` BRDFs, with `transcendental::pow` and `exp`, against
        /// the `f64` formulas with the C library's: the cosines carry a
        /// few `f32` roundings (2^-21 relative), which a lobe that is a
        /// power `y` of its cosine multiplies by `y`; `pow` adds at most
        /// 2^-22 (1 + |y log2 x|) (below 2^-16 for every lobe here); the
        /// rest of the chain is a dozen roundings (2^-20).
        #[test]
        fn every_model_is_its_formula_in_f64(t1 in 0.0f32..1.55, p1 in 0.0f32..std::f32::consts::TAU, t2 in 0.0f32..1.55, p2 in 0.0f32..std::f32::consts::TAU) {
            let (n, t, b) = (Vec3::Z, Vec3::X, Vec3::Y);
            let (l, v) = (unit(t1, p1), unit(t2, p2));
            // Away from the thresholds where f32 and f64 may branch apart.
            prop_assume!(l.z > 1e-3 && v.z > 1e-3);
            for m in models() {
                let got = brdf(&m, n, t, b, l, v);
                let (dw, sw, y) = brdf_f64(&m, n, t, b, l, v);
                let tol = 2f64.powi(-20) + y * 2f64.powi(-21) + 2f64.powi(-16);
                for c in 0..3 {
                    for (g, w) in [(got.diffuse[c] as f64, dw[c]), (got.specular[c] as f64, sw[c])] {
                        // Relative, or absolute below 1e-30 (where f32
                        // flushes the power to 0).
                        prop_assert!((g - w).abs() <= tol * w.abs() + 1e-30, "{} channel {c}: {g:e} against {w:e} (tolerance {tol:e})", m.name());
                    }
                }
            }
        }

        #[test]
        fn non_negative_and_reciprocal(t1 in 0.0f32..1.55, p1 in 0.0f32..std::f32::consts::TAU, t2 in 0.0f32..1.55, p2 in 0.0f32..std::f32::consts::TAU) {
            let (n, t, b) = (Vec3::Z, Vec3::X, Vec3::Y);
            let (l, v) = (unit(t1, p1), unit(t2, p2));
            for m in models() {
                let f = brdf(&m, n, t, b, l, v);
                let g = brdf(&m, n, t, b, v, l);
                prop_assert!(f.diffuse.min_element() >= 0.0 && f.specular.min_element() >= 0.0, "{m:?}");
                prop_assert!(f.diffuse.is_finite() && f.specular.is_finite());
                // Reciprocity up to f32 rounding of the two evaluation orders:
                // relative 1e-4 covers `pow` of large exponents near 1
                // (`transcendental::pow`: 2^-22 (1 + |y log2 x|)).
                let tol = |a: Vec3| 1e-4 * a.abs().max_element().max(1e-6);
                prop_assert!((f.diffuse - g.diffuse).abs().max_element() <= tol(f.diffuse), "{m:?} {f:?} {g:?}");
                prop_assert!((f.specular - g.specular).abs().max_element() <= tol(f.specular), "{m:?} {f:?} {g:?}");
            }
        }

        #[test]
        fn ashikhmin_isotropic_when_exponents_equal(t1 in 0.0f32..1.5, p1 in 0.0f32..std::f32::consts::TAU, t2 in 0.0f32..1.5, p2 in 0.0f32..std::f32::consts::TAU, rot in 0.0f32..std::f32::consts::TAU) {
            let m = Illumination::AshikhminShirley { nu: 50.0, nv: 50.0, rs: Vec3::splat(0.2), rd: 0.5 };
            let (l, v) = (unit(t1, p1), unit(t2, p2));
            let f = brdf(&m, Vec3::Z, Vec3::X, Vec3::Y, l, v);
            // Rotating the tangent frame about n must not change an isotropic BRDF.
            let (t, b) = (Vec3::new(rot.cos(), rot.sin(), 0.0), Vec3::new(-rot.sin(), rot.cos(), 0.0));
            let g = brdf(&m, Vec3::Z, t, b, l, v);
            prop_assert!((f.specular - g.specular).abs().max_element() <= 1e-4 * f.specular.max_element().max(1e-6));
        }
    }

    /// The exponent of Ashikhmin and Shirley's specular lobe,
    /// `nu cos^2 phi + nv sin^2 phi` in the paper's form
    /// `(nu (h.u)^2 + nv (h.v)^2) / (1 - (h.n)^2)`, computed in f64 for
    /// half vectors round the normal of an orthonormal frame (where
    /// `1 - (n.h)^2 = (h.t)^2 + (h.b)^2`, the form the code divides by),
    /// and at `h = n`, where both vanish and the mean exponent is taken.
    /// Rounding: a few f32 ulps of each product; 1e-5 relative is far below
    /// what a wrong operator moves (nu and nv differ by 10x here).
    #[test]
    fn ashikhmin_exponent_is_the_papers() {
        let (nu, nv) = (100.0f32, 10.0f32);
        for (theta, phi) in [
            (0.3f32, 0.0f32),
            (0.7, 0.5),
            (1.2, 1.3),
            (0.05, 2.5),
            (1.5, 4.0),
        ] {
            let h = unit(theta, phi);
            let (ht, hb, hn) = (h.x as f64, h.y as f64, h.z as f64);
            let want = (nu as f64 * ht * ht + nv as f64 * hb * hb) / (1.0 - hn * hn);
            let got = ashikhmin_exponent(h.x, h.y, nu, nv) as f64;
            assert!(
                (got - want).abs() <= 1e-5 * want,
                "theta {theta}, phi {phi}: {got} against {want}"
            );
        }
        assert_eq!(
            ashikhmin_exponent(0.0, 0.0, nu, nv),
            55.0,
            "h = n: the mean"
        );
    }

    /// Ashikhmin and Shirley's coupled diffuse term against its formula,
    /// `28 rd / (23 pi) (1 - rs) (1 - (1 - n.l/2)^5) (1 - (1 - n.v/2)^5)`,
    /// in f64 (f32 products and a fifth power: 1e-5 relative is ample).
    #[test]
    fn ashikhmin_diffuse_is_the_papers() {
        let rs = Vec3::new(0.04, 0.3, 0.9);
        for (rd, nl, nv) in [(0.5f32, 0.9f32, 0.2f32), (0.8, 0.1, 0.95), (0.3, 0.6, 0.6)] {
            let got = ashikhmin_diffuse(rs, rd, nl, nv);
            let lobe = |x: f64| 1.0 - (1.0 - 0.5 * x).powi(5);
            for c in 0..3 {
                let want = 28.0 * rd as f64 / (23.0 * std::f64::consts::PI)
                    * (1.0 - rs[c] as f64)
                    * lobe(nl as f64)
                    * lobe(nv as f64);
                let g = got[c] as f64;
                assert!(
                    (g - want).abs() <= 1e-5 * want,
                    "rd {rd}, n.l {nl}, n.v {nv}: {g} against {want}"
                );
            }
        }
    }

    /// No model reflects specularly towards a view at or below the horizon
    /// (`n.v <= 0`, the view exactly in the tangent plane included), even
    /// where its lobe would be bright there (Phong's mirror direction lies
    /// 37 degrees above the view here).
    #[test]
    fn no_specular_at_or_below_the_horizon() {
        let l = Vec3::new(-0.6, 0.0, 0.8);
        for v in [Vec3::X, Vec3::new(0.8, 0.0, -0.6)] {
            for m in models() {
                let r = brdf(&m, Vec3::Z, Vec3::X, Vec3::Y, l, v);
                assert_eq!(r.specular, Vec3::ZERO, "{} at n.v = {}", m.name(), v.z);
            }
        }
    }

    /// Ashikhmin and Shirley's specular lobe against its formula in f64,
    /// `sqrt((nu + 1)(nv + 1)) / (8 pi) (n.h)^e / ((h.l) max(n.l, n.v))
    /// F(h.l)`, `F` Schlick's and `e` the exponent of
    /// `ashikhmin_exponent_is_the_papers`, for directions of an orthonormal
    /// frame `n = z`, `t = x`, `b = y`. `transcendental::pow` of exponents
    /// up to 100 (`2^-22 (1 + |y log2 x|)`, below 3e-6 here) and a
    /// division: 1e-4 relative, far below the lobe's changes.
    #[test]
    fn ashikhmin_specular_is_the_papers() {
        let (rs, nu, nv_exp) = (Vec3::new(0.05, 0.4, 0.9), 100.0f32, 10.0f32);
        for (l, v) in [
            (unit(0.4, 0.2), unit(0.5, 3.0)),
            (unit(0.9, 1.0), unit(0.2, 4.5)),
            (unit(0.1, 0.0), unit(1.2, 2.0)),
        ] {
            let h = (l + v).normalize();
            let (nl, nv, nh, hk) = (l.z, v.z, h.z, h.dot(l));
            let got = ashikhmin_specular(rs, nu, nv_exp, nl, nv, nh, hk, h.x, h.y);
            let (hx, hy, hz) = (h.x as f64, h.y as f64, h.z as f64);
            let e = (nu as f64 * hx * hx + nv_exp as f64 * hy * hy) / (1.0 - hz * hz);
            let norm =
                ((nu as f64 + 1.0) * (nv_exp as f64 + 1.0)).sqrt() / (8.0 * std::f64::consts::PI);
            let lobe = norm * hz.powf(e) / (hk as f64 * (nl as f64).max(nv as f64));
            for c in 0..3 {
                let f = rs[c] as f64 + (1.0 - rs[c] as f64) * (1.0 - hk as f64).powi(5);
                let want = f * lobe;
                let g = got[c] as f64;
                assert!(
                    (g - want).abs() <= 1e-4 * want,
                    "l {l}, v {v}: channel {c} {g} against {want}"
                );
            }
        }
    }

    /// An ambient light adds its radiance times the model's ambient weight
    /// (`ka` for Phong and Blinn-Phong, `kd` for Cook-Torrance, `rd` for
    /// Ashikhmin-Shirley) to the diffuse factor, whatever the directions,
    /// and nothing specular.
    #[test]
    fn ambient_light_is_weighted_by_the_model() {
        let radiance = Vec3::new(0.5, 1.0, 2.0);
        let lights = [Light::Ambient { radiance }];
        for (m, weight) in models().into_iter().zip([0.1f32, 0.1, 0.7, 0.8]) {
            let r = illuminate(&m, &lights, Vec3::ZERO, Vec3::Z, Vec3::X, Vec3::Y, -Vec3::Z);
            assert_eq!(r.diffuse, radiance * weight, "{}", m.name());
            assert_eq!(r.specular, Vec3::ZERO, "{}", m.name());
        }
    }

    #[test]
    fn anisotropic_lobe_depends_on_frame() {
        let m = Illumination::AshikhminShirley {
            nu: 5.0,
            nv: 500.0,
            rs: Vec3::splat(0.2),
            rd: 0.5,
        };
        let l = unit(0.6, 0.0);
        let v = unit(0.4, 2.5);
        let a = brdf(&m, Vec3::Z, Vec3::X, Vec3::Y, l, v);
        let b = brdf(&m, Vec3::Z, Vec3::Y, -Vec3::X, l, v);
        assert!((a.specular - b.specular).abs().max_element() > 1e-3 * a.specular.max_element());
    }

    #[test]
    fn grazing_and_degenerate_directions_are_finite() {
        for m in models() {
            for (l, v) in [
                (Vec3::X, -Vec3::X),
                (Vec3::Z, -Vec3::Z),
                (Vec3::new(1.0, 0.0, 1e-7).normalize(), Vec3::Z),
                (Vec3::Z, Vec3::Z),
            ] {
                let f = brdf(&m, Vec3::Z, Vec3::X, Vec3::Y, l, v);
                assert!(
                    f.diffuse.is_finite() && f.specular.is_finite(),
                    "{m:?} {l} {v} {f:?}"
                );
            }
        }
    }
}
