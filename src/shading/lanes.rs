//! The sum over lights for [`LANES`] fragments of one surface at once
//! (the CPU's Phong path): [`illumination::illuminate_prepared`] evaluated
//! phase by phase over the lanes instead of fragment by fragment, in SIMD
//! registers ([`super::simd`]).
//!
//! Every lane computes exactly the scalar path's expression, operation for
//! operation and in the same order (the same `glam` calls, or their
//! expansion written out where noted), and takes the scalar path's branches
//! as selections between values it computes: the result is the scalar one
//! bit for bit, whatever the other lanes hold and whichever instruction
//! set runs it (`tests/shading.rs` and the property test below check it
//! against the scalar path over every model, light kind, lane count and
//! [`Isa`]). What changes is the schedule: eight square roots and
//! divisions in one instruction instead of a dependent chain. The lobes
//! of every model are lane-wise too: their powers and exponentials are
//! [`super::transcendental`]'s, whose lane-wise and one-value forms agree
//! bit for bit (the C library's `powf` and `expf`, which the scalar path
//! called before, have no lane-wise form).
//!
//! The model is one for all lanes (a batch is one surface), so the
//! `match` on it is outside the lane loops.

use super::illumination::{ambient_weight, PreparedLight, Reflectance};
pub use super::simd::Isa;
#[cfg(target_arch = "x86_64")]
use super::simd::{Avx2, Sse2};
use super::simd::{Scalar, Wide, F8, M8};
use super::transcendental::{exp_wide, pow_wide};
use crate::scene::Illumination;
use glam::Vec3;
use std::f32::consts::PI;

/// Fragments per batch.
pub const LANES: usize = super::simd::WIDTH;

/// One `f32` per lane, in memory.
pub type Lanes = super::simd::Lanes;

/// One vector per lane, in memory, stored by component.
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

    /// Into registers.
    #[inline(always)]
    pub fn load<W: Wide>(&self, w: W) -> W3<W> {
        W3 {
            x: F8::load(w, &self.x),
            y: F8::load(w, &self.y),
            z: F8::load(w, &self.z),
        }
    }
}

/// One vector per lane in one implementation's registers, by component.
#[derive(Clone, Copy, Debug)]
pub struct W3<W: Wide> {
    /// x of each lane.
    pub x: F8<W>,
    /// y of each lane.
    pub y: F8<W>,
    /// z of each lane.
    pub z: F8<W>,
}

impl<W: Wide> W3<W> {
    /// The same vector in every lane.
    #[inline(always)]
    pub fn splat(w: W, v: Vec3) -> Self {
        W3 {
            x: F8::splat(w, v.x),
            y: F8::splat(w, v.y),
            z: F8::splat(w, v.z),
        }
    }

    /// To memory.
    #[inline(always)]
    pub fn store(&self) -> V3 {
        V3 {
            x: self.x.store(),
            y: self.y.store(),
            z: self.z.store(),
        }
    }

    /// `glam::Vec3::dot` per lane: `(x x') + (y y') + (z z')`.
    #[inline(always)]
    pub fn dot(&self, o: &Self) -> F8<W> {
        self.x * o.x + self.y * o.y + self.z * o.z
    }

    /// `self + o` per lane.
    #[inline(always)]
    pub fn add(&self, o: &Self) -> Self {
        W3 {
            x: self.x + o.x,
            y: self.y + o.y,
            z: self.z + o.z,
        }
    }

    /// `self * s` per lane (each component times the lane's `s`).
    #[inline(always)]
    pub fn scale(&self, s: F8<W>) -> Self {
        W3 {
            x: self.x * s,
            y: self.y * s,
            z: self.z * s,
        }
    }

    /// `self / s` per lane (each component divided by the lane's `s`, as
    /// `glam`'s `Vec3 / f32`).
    #[inline(always)]
    pub fn div(&self, s: F8<W>) -> Self {
        W3 {
            x: self.x / s,
            y: self.y / s,
            z: self.z / s,
        }
    }

    /// `p - self` per lane.
    #[inline(always)]
    pub fn from_point(&self, p: Vec3) -> Self {
        W3::splat(self.x_token(), p).sub(self)
    }

    /// `self - o` per lane.
    #[inline(always)]
    pub fn sub(&self, o: &Self) -> Self {
        W3 {
            x: self.x - o.x,
            y: self.y - o.y,
            z: self.z - o.z,
        }
    }

    /// `lerp3(w, a, b, c)` per lane (`a w.x + b w.y + c w.z`, summed left
    /// to right) for weights `wt` of each lane.
    #[inline(always)]
    pub fn lerp3(wt: &Self, a: Vec3, b: Vec3, c: Vec3) -> Self {
        let s = |v: f32| F8::splat(wt.x_token(), v);
        W3 {
            x: s(a.x) * wt.x + s(b.x) * wt.y + s(c.x) * wt.z,
            y: s(a.y) * wt.x + s(b.y) * wt.y + s(c.y) * wt.z,
            z: s(a.z) * wt.x + s(b.z) * wt.y + s(c.z) * wt.z,
        }
    }

    /// Per lane `if pick { a } else { b }`, bit for bit.
    #[inline(always)]
    pub fn select(pick: M8<W>, a: &Self, b: &Self) -> Self {
        W3 {
            x: pick.select(a.x, b.x),
            y: pick.select(a.y, b.y),
            z: pick.select(a.z, b.z),
        }
    }

    /// `glam::Vec3::try_normalize` per lane (`self * (1 / sqrt(self.self))`
    /// where that reciprocal is finite and positive), with `fallback`'s lane
    /// where it is not; and which lanes normalised.
    #[inline(always)]
    pub fn try_normalize_or(&self, fallback: &Self) -> (Self, M8<W>) {
        let w = self.x_token();
        let rcp = F8::splat(w, 1.0) / self.dot(self).sqrt();
        // `rcp.is_finite() && rcp > 0`: a NaN fails both comparisons.
        let ok = rcp.gt(F8::splat(w, 0.0)) & rcp.lt(F8::splat(w, f32::INFINITY));
        (W3::select(ok, &self.scale(rcp), fallback), ok)
    }

    /// `glam::Vec3::cross` per lane.
    #[inline(always)]
    pub fn cross(&self, o: &Self) -> Self {
        W3 {
            x: self.y * o.z - o.y * self.z,
            y: self.z * o.x - o.z * self.x,
            z: self.x * o.y - o.x * self.y,
        }
    }

    /// The implementation's token.
    #[inline(always)]
    fn x_token(&self) -> W {
        self.x.token()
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

/// `out + f * e * nl` per lane and channel where `on`, as the scalar sum
/// does it (`(f e) nl`); lanes that are off keep their value exactly (an
/// added zero could turn `-0.0` into `+0.0`).
#[inline(always)]
fn accumulate<W: Wide>(out: &W3<W>, f: &W3<W>, e: &W3<W>, nl: F8<W>, on: M8<W>) -> W3<W> {
    let sum = W3 {
        x: out.x + f.x * e.x * nl,
        y: out.y + f.y * e.y * nl,
        z: out.z + f.z * e.z * nl,
    };
    W3::select(on, &sum, out)
}

/// [`illuminate_wide`] on the instruction set `isa` (the baseline where
/// this CPU does not run it), from and to memory.
#[allow(clippy::too_many_arguments)]
pub fn illuminate_lanes(
    isa: Isa,
    model: &Illumination,
    lights: &[PreparedLight],
    pos: &V3,
    n: &V3,
    t: &V3,
    b: &V3,
    v: &V3,
    live: usize,
) -> ReflectanceLanes {
    /// One implementation: load, sum, store.
    #[inline(always)]
    #[allow(clippy::too_many_arguments)]
    fn on<W: Wide>(
        w: W,
        model: &Illumination,
        lights: &[PreparedLight],
        [pos, n, t, b, v]: [&V3; 5],
        live: usize,
    ) -> ReflectanceLanes {
        let (d, s) = illuminate_wide(
            w,
            model,
            lights,
            &pos.load(w),
            &n.load(w),
            &t.load(w),
            &b.load(w),
            &v.load(w),
            live,
        );
        ReflectanceLanes {
            diffuse: d.store(),
            specular: s.store(),
        }
    }
    /// [`on`] compiled for AVX2.
    ///
    /// # Safety
    /// None beyond the token's: it exists only where the CPU has AVX2.
    #[cfg(target_arch = "x86_64")]
    #[target_feature(enable = "avx2")]
    unsafe fn on_avx2(
        w: Avx2,
        model: &Illumination,
        lights: &[PreparedLight],
        args: [&V3; 5],
        live: usize,
    ) -> ReflectanceLanes {
        on(w, model, lights, args, live)
    }
    let args = [pos, n, t, b, v];
    match isa {
        #[cfg(target_arch = "x86_64")]
        Isa::Avx2 if Avx2::new().is_some() => {
            let w = Avx2::new().expect("checked");
            // SAFETY: the token proves the CPU runs AVX2, all that
            // `on_avx2`'s target feature requires.
            unsafe { on_avx2(w, model, lights, args, live) }
        }
        #[cfg(target_arch = "x86_64")]
        Isa::Sse2 | Isa::Avx2 if Sse2::new().is_some() => {
            on(Sse2::new().expect("checked"), model, lights, args, live)
        }
        _ => on(Scalar, model, lights, args, live),
    }
}

/// [`illumination::illuminate_prepared`] for [`LANES`] fragments of one
/// model, in `w`'s registers: positions `pos`, unit normals `n`, tangent
/// frames `(t, b)` (read by the anisotropic model only) and unit view
/// vectors `v`; the diffuse and specular reflectance. Lanes at or past
/// `live` are not computed (their values are unspecified). Always inlined,
/// so that it is compiled for the instruction set of its caller.
///
/// [`illumination::illuminate_prepared`]: super::illumination::illuminate_prepared
#[allow(clippy::too_many_arguments)]
#[inline(always)]
pub fn illuminate_wide<W: Wide>(
    w: W,
    model: &Illumination,
    lights: &[PreparedLight],
    pos: &W3<W>,
    n: &W3<W>,
    t: &W3<W>,
    b: &W3<W>,
    v: &W3<W>,
    live: usize,
) -> (W3<W>, W3<W>) {
    let zero = W3::splat(w, Vec3::ZERO);
    let (mut diffuse, mut specular) = (zero, zero);
    let alive = M8::first(w, live);
    for light in lights {
        let (l, e) = match *light {
            PreparedLight::Directional { l, irradiance } => {
                (W3::splat(w, l), W3::splat(w, irradiance))
            }
            PreparedLight::Dark => continue,
            PreparedLight::Point {
                position,
                intensity,
            } => {
                // d = position - pos; l = d.try_normalize();
                // e = intensity / d2.max(1e-8), as the scalar sum.
                let d = pos.from_point(position);
                let d2 = d.dot(&d);
                // Where d does not normalise, l = 0: n.l = 0 skips the
                // lane below, as the scalar sum skips it.
                let (l, _) = d.try_normalize_or(&zero);
                let m = d2.max(F8::splat(w, 1e-8));
                (l, W3::splat(w, intensity).div(m))
            }
            PreparedLight::Ambient { radiance } => {
                // (Added to every lane: those past `live` are unspecified.)
                diffuse = diffuse.add(&W3::splat(w, radiance * ambient_weight(model)));
                continue;
            }
        };
        let nl = n.dot(&l);
        // The scalar sum skips `nl <= 0` (and lets a NaN through).
        let on = alive & !nl.le(F8::splat(w, 0.0));
        if !on.any() {
            continue;
        }
        let (fd, fs) = brdf_wide(w, model, n, t, b, &l, v, nl, on);
        diffuse = accumulate(&diffuse, &fd, &e, nl, on);
        specular = accumulate(&specular, &fs, &e, nl, on);
    }
    (diffuse, specular)
}

/// [`interpolate::orthonormal_tangent`] per lane: Duff et al.'s basis
/// vector for unit normals `n`.
///
/// [`interpolate::orthonormal_tangent`]: super::interpolate::orthonormal_tangent
#[inline(always)]
pub fn orthonormal_tangent_wide<W: Wide>(n: &W3<W>) -> W3<W> {
    let w = n.x.token();
    let one = F8::splat(w, 1.0);
    let minus = F8::splat(w, -1.0);
    // sign = 1f32.copysign(n.z): -1 where the sign bit of n.z is set, which
    // `exponent` counts as 256 (NaN and -0 included, as `copysign`).
    let sign = n.z.exponent().ge(F8::splat(w, 256.0)).select(minus, one);
    let a = minus / (sign + n.z);
    let b = n.x * n.y * a;
    W3 {
        x: one + sign * n.x * n.x * a,
        y: sign * b,
        z: minus * sign * n.x,
    }
}

/// [`interpolate::tangent_frame`] per lane: `t` made orthogonal to `n`
/// (Gram-Schmidt; the generated tangent where that does not normalise)
/// and the bitangent `sign * n x t`, `sign` being -1 or 1 per lane.
///
/// [`interpolate::tangent_frame`]: super::interpolate::tangent_frame
#[inline(always)]
pub fn tangent_frame_wide<W: Wide>(n: &W3<W>, t: &W3<W>, sign: F8<W>) -> (W3<W>, W3<W>) {
    let d = n.dot(t);
    let u = t.sub(&n.scale(d));
    let (t, _) = u.try_normalize_or(&orthonormal_tangent_wide(n));
    let b = n.cross(&t).scale(sign);
    (t, b)
}

/// `x^5` per lane as [`illumination::fifth_power`]: `x (x^2)^2`.
///
/// [`illumination::fifth_power`]: super::illumination::fifth_power
#[inline(always)]
fn fifth_power<W: Wide>(x: F8<W>) -> F8<W> {
    let x2 = x * x;
    x * (x2 * x2)
}

/// [`illumination::fresnel_schlick`] per lane: `f0 + (1 - f0) m`,
/// `m = (1 - cos.clamp(0, 1))^5`, per channel.
///
/// [`illumination::fresnel_schlick`]: super::illumination::fresnel_schlick
#[inline(always)]
fn fresnel_wide<W: Wide>(w: W, f0: Vec3, cos: F8<W>) -> W3<W> {
    let m = fifth_power(F8::splat(w, 1.0) - cos.clamp(0.0, 1.0));
    W3 {
        x: F8::splat(w, f0.x) + F8::splat(w, 1.0 - f0.x) * m,
        y: F8::splat(w, f0.y) + F8::splat(w, 1.0 - f0.y) * m,
        z: F8::splat(w, f0.z) + F8::splat(w, 1.0 - f0.z) * m,
    }
}

/// Ashikhmin-Shirley's diffuse lobe per lane: `1 - (1 - x.max(0) / 2)^5`
/// (`0.5 * x.max(0)`, as `ashikhmin_diffuse`).
#[inline(always)]
fn ashikhmin_lobe<W: Wide>(w: W, x: F8<W>) -> F8<W> {
    let one = F8::splat(w, 1.0);
    one - fifth_power(one - F8::splat(w, 0.5) * x.max(F8::splat(w, 0.0)))
}

/// `s` where `on`, else 0, in all three channels.
#[inline(always)]
fn grey_where<W: Wide>(w: W, on: M8<W>, s: F8<W>) -> W3<W> {
    let s = on.select(s, F8::splat(w, 0.0));
    W3 { x: s, y: s, z: s }
}

/// `v` where `on`, else 0.
#[inline(always)]
fn where_on<W: Wide>(w: W, on: M8<W>, v: &W3<W>) -> W3<W> {
    W3::select(on, v, &W3::splat(w, Vec3::ZERO))
}

/// [`illumination::brdf`] per lane where `on` (lanes where not `n.l <= 0`),
/// given `nl = n.l`: the diffuse and specular factors; other lanes are
/// unspecified. Each lobe is its scalar function's expression
/// (`illumination.rs`: `cook_torrance_specular` with `beckmann` and
/// `geometric_attenuation`, `ashikhmin_diffuse`, `ashikhmin_specular`
/// with `ashikhmin_exponent`) in its order; where the scalar function
/// branches, both sides are computed and selected.
///
/// [`illumination::brdf`]: super::illumination::brdf
#[allow(clippy::too_many_arguments)]
#[inline(always)]
fn brdf_wide<W: Wide>(
    w: W,
    model: &Illumination,
    n: &W3<W>,
    t: &W3<W>,
    b: &W3<W>,
    l: &W3<W>,
    v: &W3<W>,
    nl: F8<W>,
    on: M8<W>,
) -> (W3<W>, W3<W>) {
    let zero = F8::splat(w, 0.0);
    let nv = n.dot(v);
    // h = (l + v).try_normalize(); spec_ok = nv > 0 && h.is_some();
    // h = h.unwrap_or(n); nh = n.h.max(0).
    let (h, h_ok) = l.add(v).try_normalize_or(n);
    let spec_ok = on & h_ok & nv.gt(zero);
    let nh = n.dot(&h).max(zero);
    match *model {
        Illumination::Phong {
            kd, ks, shininess, ..
        } => {
            // r = 2 nl n - l (`2.0 * nl * n - l`: (2 nl) times each of n);
            // s = ks (shininess + 2) / (2 pi) rv.max(0)^shininess.
            let r = n.scale(F8::splat(w, 2.0) * nl).sub(l);
            let rv = r.dot(v).max(zero);
            let c = ks * (shininess + 2.0) / (2.0 * PI);
            let s = F8::splat(w, c) * pow_wide(rv, F8::splat(w, shininess));
            (
                W3::splat(w, Vec3::splat(kd / PI)),
                grey_where(w, on & nv.gt(zero), s),
            )
        }
        Illumination::BlinnPhong {
            kd, ks, shininess, ..
        } => {
            let c = ks * (shininess + 8.0) / (8.0 * PI);
            let s = F8::splat(w, c) * pow_wide(nh, F8::splat(w, shininess));
            (
                W3::splat(w, Vec3::splat(kd / PI)),
                grey_where(w, spec_ok, s),
            )
        }
        Illumination::CookTorrance { roughness, f0, kd } => {
            // cook_torrance_specular(f0, roughness, nl, nv, nh, v.h):
            let vh = v.dot(&h).max(zero);
            // beckmann(nh, roughness): c2 = (nh nh).max(1e-12),
            // tan2 = (1 - c2) / c2, exp(-tan2 / m2) / (pi m2 c2 c2).
            let c2 = (nh * nh).max(F8::splat(w, 1e-12));
            let tan2 = (F8::splat(w, 1.0) - c2) / c2;
            let m2 = roughness * roughness;
            let d = exp_wide(F8::splat(w, -1.0) * tan2 / F8::splat(w, m2))
                / (F8::splat(w, PI * m2) * c2 * c2);
            let f = fresnel_wide(w, f0, vh);
            // geometric_attenuation(nh, nv, nl, vh): vh' = vh.max(1e-12),
            // (2 nh nv / vh').min(2 nh nl / vh').min(1).
            let vhg = vh.max(F8::splat(w, 1e-12));
            let g = (F8::splat(w, 2.0) * nh * nv / vhg)
                .min(F8::splat(w, 2.0) * nh * nl / vhg)
                .min(F8::splat(w, 1.0));
            // f (d g / (4 nl nv).max(1e-12)).
            let s = d * g / (F8::splat(w, 4.0) * nl * nv).max(F8::splat(w, 1e-12));
            (
                W3::splat(w, Vec3::splat(kd / PI)),
                where_on(w, spec_ok, &f.scale(s)),
            )
        }
        Illumination::AshikhminShirley {
            nu,
            nv: nv_exp,
            rs,
            rd,
        } => {
            // ashikhmin_diffuse(rs, rd, nl, nv): (1 - rs) (28 rd / (23 pi)
            // lobe(nl) lobe(nv)), lobe(x) = 1 - (1 - x.max(0) / 2)^5.
            let dsc = 28.0 * rd / (23.0 * PI);
            let dl = F8::splat(w, dsc) * ashikhmin_lobe(w, nl) * ashikhmin_lobe(w, nv);
            let one_minus = Vec3::ONE - rs;
            let diffuse = W3 {
                x: F8::splat(w, one_minus.x) * dl,
                y: F8::splat(w, one_minus.y) * dl,
                z: F8::splat(w, one_minus.z) * dl,
            };
            // ashikhmin_specular(rs, nu, nv, nl, nv, nh, h.l, h.t, h.b):
            let hk = h.dot(l).max(F8::splat(w, 1e-12));
            let (ht, hb) = (h.dot(t), h.dot(b));
            // ashikhmin_exponent: t2 + b2 < 1e-12 ? (nu + nv) / 2 :
            // (nu t2 + nv b2) / (t2 + b2).
            let (t2, b2) = (ht * ht, hb * hb);
            let sum = t2 + b2;
            let e = sum.lt(F8::splat(w, 1e-12)).select(
                F8::splat(w, 0.5 * (nu + nv_exp)),
                (F8::splat(w, nu) * t2 + F8::splat(w, nv_exp) * b2) / sum,
            );
            let norm = ((nu + 1.0) * (nv_exp + 1.0)).sqrt() / (8.0 * PI);
            let s = F8::splat(w, norm) * pow_wide(nh, e) / (hk * nl.max(nv));
            let specular = fresnel_wide(w, rs, hk).scale(s);
            (where_on(w, on, &diffuse), where_on(w, spec_ok, &specular))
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

    /// The lane-wise tangent frames are `interpolate`'s bit for bit: unit
    /// normals all over the sphere (both signs of `n.z`, the poles, `-0`),
    /// tangents in general position, parallel to `n` (the generated
    /// fallback) and zero, both handednesses, on every instruction set.
    #[test]
    fn tangent_frames_are_the_scalar_ones_bit_for_bit() {
        use crate::shading::interpolate::{orthonormal_tangent, tangent_frame};
        fn frames<W: Wide>(w: W, n: &V3, t: &V3, sign: &[f32; LANES]) -> [[Vec3; 3]; LANES] {
            let (n, t) = (n.load(w), t.load(w));
            let g = orthonormal_tangent_wide(&n).store();
            let (ft, fb) = tangent_frame_wide(&n, &t, F8::load(w, sign));
            let (ft, fb) = (ft.store(), fb.store());
            std::array::from_fn(|i| [g.get(i), ft.get(i), fb.get(i)])
        }
        let mut s = 0x9e37_79b9_7f4a_7c15u64;
        let mut next = || {
            s ^= s << 13;
            s ^= s >> 7;
            s ^= s << 17;
            (s >> 40) as f32 / (1u64 << 24) as f32 * 2.0 - 1.0
        };
        let mut cases: Vec<(Vec3, Vec3)> = vec![
            (Vec3::Z, Vec3::X),
            (-Vec3::Z, Vec3::X),
            (Vec3::new(0.6, 0.8, 0.0), Vec3::Z),
            (Vec3::new(0.6, 0.8, -0.0), Vec3::Z),
            (Vec3::Y, Vec3::Y),
            (Vec3::new(0.0, 0.6, -0.8), Vec3::ZERO),
        ];
        for k in 0..2000 {
            let n = Vec3::new(next(), next(), next()).normalize_or(Vec3::Z);
            let t = match k % 4 {
                0 => n * 2.0,
                _ => Vec3::new(next(), next(), next()),
            };
            cases.push((n, t));
        }
        let mut checked = 0;
        for chunk in cases.chunks(LANES) {
            let (mut n, mut t) = (V3::default(), V3::default());
            let mut sign = [1.0; LANES];
            for (i, &(ni, ti)) in chunk.iter().enumerate() {
                n.set(i, ni);
                t.set(i, ti);
                sign[i] = if (checked + i) % 3 == 0 { -1.0 } else { 1.0 };
            }
            let bits = |v: Vec3| v.to_array().map(f32::to_bits);
            for isa in Isa::ALL.into_iter().filter(|i| i.available()) {
                let got = match isa {
                    #[cfg(target_arch = "x86_64")]
                    Isa::Avx2 => frames(Avx2::new().expect("available"), &n, &t, &sign),
                    #[cfg(target_arch = "x86_64")]
                    Isa::Sse2 => frames(Sse2::new().expect("available"), &n, &t, &sign),
                    _ => frames(Scalar, &n, &t, &sign),
                };
                for (i, &(ni, ti)) in chunk.iter().enumerate() {
                    let (ft, fb) = tangent_frame(ni, ti, sign[i]);
                    let want = [orthonormal_tangent(ni), ft, fb];
                    for (g, w) in got[i].iter().zip(want) {
                        assert_eq!(
                            bits(*g),
                            bits(w),
                            "{isa:?}: n {ni}, t {ti}, sign {}",
                            sign[i]
                        );
                    }
                }
            }
            checked += chunk.len();
        }
        assert_eq!(checked, 2006);
    }

    proptest! {
        #![proptest_config(ProptestConfig::with_cases(2000))]
        /// Every lane equals the scalar sum over lights bit for bit, for
        /// any normals, view vectors (below the horizon too), tangent
        /// frames and positions (a point light on the surface included),
        /// every model, any number of live lanes and every instruction set
        /// this CPU runs.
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
            for isa in Isa::ALL.into_iter().filter(|i| i.available()) {
            let got = illuminate_lanes(isa, &m, &lights, &pos, &n, &t, &b, &v, live);
            for i in 0..live {
                let want = illuminate_prepared(&m, &lights, pos.get(i), n.get(i), t.get(i), b.get(i), v.get(i));
                let g = got.get(i);
                let bits = |r: &Reflectance| (r.diffuse.to_array().map(f32::to_bits), r.specular.to_array().map(f32::to_bits));
                prop_assert_eq!(bits(&g), bits(&want), "{:?} lane {} of {}: {:?} against {:?}", isa, i, live, g, want);
            }
            }
        }
    }
}
