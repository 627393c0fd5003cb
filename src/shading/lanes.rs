//! The sum over lights for [`LANES`] fragments of one surface at once
//! (the CPU's Phong path): [`illumination::illuminate_prepared`] evaluated
//! phase by phase over arrays of fragments instead of fragment by fragment.
//!
//! Every lane computes exactly the scalar path's expression, operation for
//! operation and in the same order (the same `glam` calls, or their
//! expansion written out where noted), and takes the scalar path's branches
//! as selections between values it computes: the result is the scalar one
//! bit for bit, whatever the other lanes hold (`tests/shading.rs` checks it
//! against `shade_reference` over every model, light kind and lane count).
//! What changes is the schedule: eight independent square roots and
//! divisions in flight instead of one dependent chain, and loops over
//! `[f32; 8]` that the compiler vectorises. Transcendentals (`powf`, `exp`)
//! are still called once per lane, on the lanes that need them.
//!
//! The model is one for all lanes (a batch is one surface), so the
//! `match` on it is outside the lane loops.

use super::illumination::{
    ambient_weight, ashikhmin_diffuse, ashikhmin_specular, cook_torrance_specular, PreparedLight,
    Reflectance,
};
use crate::scene::Illumination;
use glam::Vec3;
use std::array::from_fn;
use std::f32::consts::PI;

/// Fragments per batch.
pub const LANES: usize = 8;

/// One `f32` per lane.
pub type Lanes = [f32; LANES];

/// One vector per lane, stored by component.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct V3 {
    /// x of each lane.
    pub x: Lanes,
    /// y of each lane.
    pub y: Lanes,
    /// z of each lane.
    pub z: Lanes,
}

impl V3 {
    /// The same vector in every lane.
    #[inline(always)]
    pub fn splat(v: Vec3) -> V3 {
        V3 {
            x: [v.x; LANES],
            y: [v.y; LANES],
            z: [v.z; LANES],
        }
    }

    /// Lane `i`.
    #[inline(always)]
    pub fn get(&self, i: usize) -> Vec3 {
        Vec3::new(self.x[i], self.y[i], self.z[i])
    }

    /// Sets lane `i`.
    #[inline(always)]
    pub fn set(&mut self, i: usize, v: Vec3) {
        self.x[i] = v.x;
        self.y[i] = v.y;
        self.z[i] = v.z;
    }

    /// Per lane `f(i)`.
    #[inline(always)]
    pub fn from_fn(mut f: impl FnMut(usize) -> Vec3) -> V3 {
        let mut out = V3::default();
        for i in 0..LANES {
            out.set(i, f(i));
        }
        out
    }

    /// `glam::Vec3::dot` per lane: `(x x') + (y y') + (z z')`.
    #[inline(always)]
    fn dot(&self, o: &V3) -> Lanes {
        from_fn(|i| (self.x[i] * o.x[i]) + (self.y[i] * o.y[i]) + (self.z[i] * o.z[i]))
    }

    /// `self + o` per lane.
    #[inline(always)]
    fn add(&self, o: &V3) -> V3 {
        V3 {
            x: from_fn(|i| self.x[i] + o.x[i]),
            y: from_fn(|i| self.y[i] + o.y[i]),
            z: from_fn(|i| self.z[i] + o.z[i]),
        }
    }

    /// `glam::Vec3::try_normalize` per lane (`self * (1 / sqrt(self.self))`
    /// where that reciprocal is finite and positive), with `fallback`'s lane
    /// where it is not; and which lanes normalised.
    #[inline(always)]
    fn try_normalize_or(&self, fallback: &V3) -> (V3, [bool; LANES]) {
        let d = self.dot(self);
        let rcp: Lanes = from_fn(|i| 1.0 / d[i].sqrt());
        let ok: [bool; LANES] = from_fn(|i| rcp[i].is_finite() && rcp[i] > 0.0);
        let pick = |a: &Lanes, f: &Lanes| -> Lanes {
            from_fn(|i| if ok[i] { a[i] * rcp[i] } else { f[i] })
        };
        (
            V3 {
                x: pick(&self.x, &fallback.x),
                y: pick(&self.y, &fallback.y),
                z: pick(&self.z, &fallback.z),
            },
            ok,
        )
    }
}

/// Lane-wise [`Reflectance`].
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct ReflectanceLanes {
    /// Multiplied by the albedo.
    pub diffuse: V3,
    /// Added as is.
    pub specular: V3,
}

impl ReflectanceLanes {
    /// Lane `i`.
    #[inline(always)]
    pub fn get(&self, i: usize) -> Reflectance {
        Reflectance {
            diffuse: self.diffuse.get(i),
            specular: self.specular.get(i),
        }
    }
}

/// `out += f * e * nl` per lane and channel where `on`, as the scalar sum
/// does it (`(f e) nl`); lanes that are off keep their value exactly (an
/// added zero could turn `-0.0` into `+0.0`).
#[inline(always)]
fn accumulate(out: &mut V3, f: &V3, e: &V3, nl: &Lanes, on: &[bool; LANES]) {
    for i in 0..LANES {
        if on[i] {
            out.x[i] += f.x[i] * e.x[i] * nl[i];
            out.y[i] += f.y[i] * e.y[i] * nl[i];
            out.z[i] += f.z[i] * e.z[i] * nl[i];
        }
    }
}

/// [`illumination::illuminate_prepared`] for [`LANES`] fragments of one
/// model: positions `pos`, unit normals `n`, tangent frames `(t, b)` (read
/// by the anisotropic model only) and unit view vectors `v`. Lanes at or
/// past `live` are not computed (their values are unspecified).
///
/// [`illumination::illuminate_prepared`]: super::illumination::illuminate_prepared
#[allow(clippy::too_many_arguments)]
pub fn illuminate_lanes(
    model: &Illumination,
    lights: &[PreparedLight],
    pos: &V3,
    n: &V3,
    t: &V3,
    b: &V3,
    v: &V3,
    live: usize,
) -> ReflectanceLanes {
    let mut out = ReflectanceLanes::default();
    let alive: [bool; LANES] = from_fn(|i| i < live);
    for light in lights {
        let (l, e, lit) = match *light {
            PreparedLight::Directional { l, irradiance } => {
                (V3::splat(l), V3::splat(irradiance), alive)
            }
            PreparedLight::Dark => continue,
            PreparedLight::Point {
                position,
                intensity,
            } => {
                // d = position - pos; l = d.try_normalize();
                // e = intensity / d2.max(1e-8), as the scalar sum.
                let d = V3 {
                    x: from_fn(|i| position.x - pos.x[i]),
                    y: from_fn(|i| position.y - pos.y[i]),
                    z: from_fn(|i| position.z - pos.z[i]),
                };
                let d2 = d.dot(&d);
                // Where d does not normalise, l = 0: n.l = 0 skips the
                // lane below, as the scalar sum skips it.
                let (l, _) = d.try_normalize_or(&V3::default());
                let m: Lanes = from_fn(|i| d2[i].max(1e-8));
                let e = V3 {
                    x: from_fn(|i| intensity.x / m[i]),
                    y: from_fn(|i| intensity.y / m[i]),
                    z: from_fn(|i| intensity.z / m[i]),
                };
                (l, e, alive)
            }
            PreparedLight::Ambient { radiance } => {
                let r = radiance * ambient_weight(model);
                for i in 0..live {
                    out.diffuse.x[i] += r.x;
                    out.diffuse.y[i] += r.y;
                    out.diffuse.z[i] += r.z;
                }
                continue;
            }
        };
        let nl = n.dot(&l);
        // The scalar sum skips `nl <= 0` (and lets a NaN through).
        #[allow(clippy::neg_cmp_op_on_partial_ord)]
        let on: [bool; LANES] = from_fn(|i| lit[i] && !(nl[i] <= 0.0));
        if !on.iter().any(|&o| o) {
            continue;
        }
        let f = brdf_lanes(model, n, t, b, &l, v, &nl, &on);
        accumulate(&mut out.diffuse, &f.diffuse, &e, &nl, &on);
        accumulate(&mut out.specular, &f.specular, &e, &nl, &on);
    }
    out
}

/// [`illumination::brdf`] per lane where `on` (lanes where not `n.l <= 0`), given
/// `nl = n.l`; other lanes are unspecified.
///
/// [`illumination::brdf`]: super::illumination::brdf
#[allow(clippy::too_many_arguments)]
#[inline(always)]
fn brdf_lanes(
    model: &Illumination,
    n: &V3,
    t: &V3,
    b: &V3,
    l: &V3,
    v: &V3,
    nl: &Lanes,
    on: &[bool; LANES],
) -> ReflectanceLanes {
    let nv = n.dot(v);
    // h = (l + v).try_normalize(); spec_ok = nv > 0 && h.is_some();
    // h = h.unwrap_or(n); nh = n.h.max(0).
    let (h, h_ok) = l.add(v).try_normalize_or(n);
    let spec_ok: [bool; LANES] = from_fn(|i| on[i] && nv[i] > 0.0 && h_ok[i]);
    let nh: Lanes = {
        let d = n.dot(&h);
        from_fn(|i| d[i].max(0.0))
    };
    let scalar = |s: &Lanes| V3 {
        x: *s,
        y: *s,
        z: *s,
    };
    match *model {
        Illumination::Phong {
            kd, ks, shininess, ..
        } => {
            // r = 2 nl n - l (`2.0 * nl * n - l`: (2 nl) times each of n).
            let k2: Lanes = from_fn(|i| 2.0 * nl[i]);
            let r = V3 {
                x: from_fn(|i| k2[i] * n.x[i] - l.x[i]),
                y: from_fn(|i| k2[i] * n.y[i] - l.y[i]),
                z: from_fn(|i| k2[i] * n.z[i] - l.z[i]),
            };
            let rv = r.dot(v);
            let k = ks * (shininess + 2.0) / (2.0 * PI);
            let s: Lanes = from_fn(|i| {
                if on[i] && nv[i] > 0.0 {
                    k * rv[i].max(0.0).powf(shininess)
                } else {
                    0.0
                }
            });
            ReflectanceLanes {
                diffuse: V3::splat(Vec3::splat(kd / PI)),
                specular: scalar(&s),
            }
        }
        Illumination::BlinnPhong {
            kd, ks, shininess, ..
        } => {
            let k = ks * (shininess + 8.0) / (8.0 * PI);
            let s: Lanes = from_fn(|i| {
                if spec_ok[i] {
                    k * nh[i].powf(shininess)
                } else {
                    0.0
                }
            });
            ReflectanceLanes {
                diffuse: V3::splat(Vec3::splat(kd / PI)),
                specular: scalar(&s),
            }
        }
        Illumination::CookTorrance { roughness, f0, kd } => {
            let vh = v.dot(&h);
            let specular = V3::from_fn(|i| {
                if spec_ok[i] {
                    cook_torrance_specular(f0, roughness, nl[i], nv[i], nh[i], vh[i])
                } else {
                    Vec3::ZERO
                }
            });
            ReflectanceLanes {
                diffuse: V3::splat(Vec3::splat(kd / PI)),
                specular,
            }
        }
        Illumination::AshikhminShirley {
            nu,
            nv: nv_exp,
            rs,
            rd,
        } => {
            let diffuse = V3::from_fn(|i| {
                if on[i] {
                    ashikhmin_diffuse(rs, rd, nl[i], nv[i])
                } else {
                    Vec3::ZERO
                }
            });
            let (hl, ht, hb) = (h.dot(l), h.dot(t), h.dot(b));
            let specular = V3::from_fn(|i| {
                if spec_ok[i] {
                    ashikhmin_specular(rs, nu, nv_exp, nl[i], nv[i], nh[i], hl[i], ht[i], hb[i])
                } else {
                    Vec3::ZERO
                }
            });
            ReflectanceLanes { diffuse, specular }
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::scene::Light;
    use crate::shading::illumination::{illuminate_prepared, prepare_lights};
    use proptest::prelude::*;

    fn unit() -> impl Strategy<Value = Vec3> {
        (0.0f32..std::f32::consts::PI, 0.0f32..std::f32::consts::TAU)
            .prop_map(|(t, p)| Vec3::new(t.sin() * p.cos(), t.sin() * p.sin(), t.cos()))
    }

    fn model() -> impl Strategy<Value = Illumination> {
        (0usize..4, 1.0f32..500.0, 0.02f32..1.0, 1.0f32..500.0).prop_map(|(k, s, r, s2)| match k {
            0 => Illumination::Phong {
                ka: 0.1,
                kd: 0.8,
                ks: 0.5,
                shininess: s,
            },
            1 => Illumination::BlinnPhong {
                ka: 0.1,
                kd: 0.8,
                ks: 0.5,
                shininess: s,
            },
            2 => Illumination::CookTorrance {
                roughness: r,
                f0: Vec3::new(0.04, 0.5, 0.9),
                kd: 0.7,
            },
            _ => Illumination::AshikhminShirley {
                nu: s,
                nv: s2,
                rs: Vec3::splat(0.3),
                rd: 0.8,
            },
        })
    }

    proptest! {
        #![proptest_config(ProptestConfig::with_cases(2000))]
        /// Every lane equals the scalar sum over lights bit for bit, for
        /// any normals, view vectors (below the horizon too), tangent
        /// frames and positions (a point light on the surface included),
        /// every model and any number of live lanes.
        #[test]
        fn every_lane_is_the_scalar_sum_bit_for_bit(
            m in model(),
            lanes in proptest::collection::vec((unit(), unit(), unit(), -3.0f32..3.0, -3.0f32..3.0), LANES),
            dir in unit(),
            light_at in (-3.0f32..3.0, -3.0f32..3.0, -3.0f32..3.0),
            live in 1usize..=LANES,
            on_light in any::<bool>(),
        ) {
            let point = Vec3::new(light_at.0, light_at.1, light_at.2);
            let lights = prepare_lights(&[
                Light::Directional { direction: dir, irradiance: Vec3::new(2.0, 1.5, 1.0) },
                Light::Point { position: point, intensity: Vec3::splat(20.0) },
                Light::Directional { direction: Vec3::ZERO, irradiance: Vec3::ONE },
                Light::Ambient { radiance: Vec3::splat(0.25) },
            ]);
            let [mut pos, mut n, mut t, mut b, mut v] = [V3::default(); 5];
            for (i, &(ni, vi, ti, px, py)) in lanes.iter().enumerate() {
                n.set(i, ni);
                v.set(i, vi);
                let tt = (ti - ni * ni.dot(ti)).try_normalize().unwrap_or(Vec3::X);
                t.set(i, tt);
                b.set(i, ni.cross(tt));
                // Lane 0 can sit on the point light, lane 1 just off it
                // (where the clamped distance matters).
                pos.set(i, match i {
                    0 if on_light => point,
                    1 if on_light => point - 1e-5 * ni,
                    _ => Vec3::new(px, py, 0.5),
                });
            }
            let got = illuminate_lanes(&m, &lights, &pos, &n, &t, &b, &v, live);
            for i in 0..live {
                let want = illuminate_prepared(&m, &lights, pos.get(i), n.get(i), t.get(i), b.get(i), v.get(i));
                let g = got.get(i);
                let bits = |r: &Reflectance| (r.diffuse.to_array().map(f32::to_bits), r.specular.to_array().map(f32::to_bits));
                prop_assert_eq!(bits(&g), bits(&want), "lane {} of {}: {:?} against {:?}", i, live, g, want);
            }
        }
    }
}
