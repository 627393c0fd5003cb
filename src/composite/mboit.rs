//! Moment-based OIT's per-pixel logic (Münstermann, Krumpen, Klein, Peters,
//! "Moment-Based Order-Independent Transparency", Proc. ACM CGIT 1(1), I3D
//! 2018), as plain f32 functions that `gpu/shaders/mboit.wgsl` mirrors
//! function by function.
//!
//! Pass 1 adds, per pixel, the absorbance `-ln(1 - a)` of every fragment
//! (per RGB channel: `b0`) and the moments of its warped depth weighted by a
//! scalar absorbance ([`moment_terms`]). Pass 2 reconstructs each
//! fragment's transmittance from them ([`transmittance`]) and adds
//! `T * C` and `T * a`; the resolve normalises those so that the total
//! coverage is `1 - exp(-b0)` per channel ([`resolve`]).
//!
//! Where the constants come from. The paper's own text (its table of moment
//! biases) was not in the reference corpora this was written from; what was
//! found is the authors' CC0 shader code as ported to GLSL by C. Neuhauser
//! (github.com/chrismile/LineVis, `Data/Shaders/Renderers/MBOIT/`:
//! `MomentMath.glsl`, `TrigonometricMomentMath.glsl`, `MomentOIT.glsl`),
//! and a third-party shader citing the paper's supplementary document
//! (`Muenstermann2018-MBOITSupplementary.pdf`) for its per-set biases. Each
//! constant below names which. The algorithms (a Cholesky factorisation of
//! the Hankel matrix of power moments, Peters & Klein's moment shadow
//! mapping, generalised to 6 and 8 moments; of the Toeplitz matrix of
//! trigonometric moments for the Carathéodory-Fejér construction; roots of
//! the kernel polynomial; an interpolating polynomial through the weights
//! at the roots) follow that code; the code here is written anew, with
//! generic loops and closed-form complex root solvers instead of the
//! reference's per-set unrolled ones.
//!
//! Design rules:
//! 1. The moments use one scalar absorbance per fragment, the mean of its
//!    channels' absorbances (so their sum is exactly `mean(b0)`); `b0` is
//!    kept per channel, and a fragment's transmittance per channel is
//!    `exp(-b0_c * A(z))`, `A` the reconstructed fraction of the pixel's
//!    absorbance in front of depth `z`.
//! 2. Everything stays finite: opacities are clamped below 1
//!    ([`MIN_TRANSMITTANCE`]), and a singular or ill-conditioned moment
//!    system (a zero or negative pivot, a non-finite result) falls back to
//!    the next smaller moment set, then to the constant `A = OVERESTIMATION`;
//!    every fragment that fell back is flagged, and its pixel counted in
//!    `RenderStats::guarded_pixels`.
//! 3. The resolve divides by `sum(T * a)`; where that is zero although the
//!    pixel has coverage (every transmittance underflowed) the colour is
//!    what was summed and the pixel is counted in `underflow_pixels`.

// `!(x > 0.0)` is meant: it is true for NaN too, which is what the guards
// must catch (clippy would have `x <= 0.0`, false for NaN).
#![allow(clippy::neg_cmp_op_on_partial_ord)]

use crate::composite::{finish, Accum};
use crate::strategy::MomentSet;
use glam::Vec3;

/// The overestimation parameter: the weight of the fragment's own depth in
/// the interpolation (0: none of its own absorbance dims it, 1: all). The
/// default of the reference setup as ported (`uniformData.overestimation =
/// 0.25f`), 0.25; see the module's note on sources.
pub const OVERESTIMATION: f32 = 0.25;

/// Largest absorbance of one fragment channel: `-ln(1 - a)` is infinite at
/// `a = 1`. `ABSORBANCE_MAX_VALUE = 10.0` in the reference's moment
/// generation (`MomentOIT.glsl`, as ported): a transmittance of at least
/// `exp(-10) = 4.54e-5` per fragment.
pub const ABSORBANCE_MAX: f32 = 10.0;

/// `exp(-ABSORBANCE_MAX)`: the opacity is clamped to `1 - MIN_TRANSMITTANCE`
/// before the logarithm, so `ln` never sees 0 (on either back end).
pub const MIN_TRANSMITTANCE: f32 = 4.539_993e-5;

/// Below this mean `b0` a pixel's moments are not reconstructed and every
/// transmittance is 1: `-ln(1 - 0.001)`, the reference resolve's threshold
/// (`if (b_0 < 0.00100050033f) discard;`). The error it allows is below
/// 1 - exp(-0.001) = 0.1% of transmittance.
pub const MIN_B0: f32 = 0.001_000_500_3;

/// The trigonometric moments' wrapping zone, `pi / 10` radians (the
/// reference's default, `computeWrappingZoneParameters(..., 0.1f * M_PI)`;
/// Peters' note "A brief postscript on moment-based OIT", 2018, says
/// "usually pi/10"). Warped depth `z` in [-1, 1] maps to the phase
/// `(z + 1) * WRAP_PHASE_SCALE` in [0, 2 pi - angle].
pub const WRAPPING_ZONE_ANGLE: f32 = 0.1 * std::f32::consts::PI;

/// `pi - angle / 2` (the reference's `wrapping_zone_parameters.y`).
pub const WRAP_PHASE_SCALE: f32 = 2.984_513;

/// The linear ramp of a root's weight inside the wrapping zone,
/// `clamp(parameter * SCALE + OFFSET, 0, 1)`: `1 / (7 - circle_parameter(2 pi - angle))`
/// and `1 - 7 * SCALE` (the reference's `wrapping_zone_parameters.zw`;
/// checked against [`circle_parameter`] by a unit test).
pub const WRAP_RAMP_SCALE: f32 = 2.793_604_5;

/// See [`WRAP_RAMP_SCALE`].
pub const WRAP_RAMP_OFFSET: f32 = -18.555_231;

/// Most moments a set keeps (besides `b0`).
pub const MAX_MOMENTS: usize = 8;

/// The bias vectors of the power moments in single precision, the
/// reference's (`MomentOIT.glsl`, `resolveMoments`, `SINGLE_PRECISION`):
/// the moments are mixed towards these by [`bias`] before reconstruction.
const BIAS_VECTOR_4: [f32; 4] = [0.0, 0.375, 0.0, 0.375];
const BIAS_VECTOR_6: [f32; 6] = [0.0, 0.48, 0.0, 0.451, 0.0, 0.45];
const BIAS_VECTOR_8: [f32; 8] = [0.0, 0.75, 0.0, 0.676_666_7, 0.0, 0.63, 0.0, 0.600_303_03];

/// The moment bias (the paper's alpha, its table of biases per technique
/// for 32-bit storage), as a shader citing the paper's supplementary
/// document sets them: 5e-7 (4 power moments; the same value in the
/// reference setup), 5e-6 (6), 5e-5 (8), 4e-4 (2 trigonometric), 2e-4 (3
/// and 4). NOT checked against the paper's own table, which was not found
/// (see the module's note on sources).
pub fn bias(trig: bool, order: usize) -> f32 {
    match (trig, order) {
        (false, 2) => 5e-7,
        (false, 3) => 5e-6,
        (false, _) => 5e-5,
        (true, 2) => 4e-4,
        (true, _) => 2e-4,
    }
}

/// Whether a set's moments are trigonometric.
pub fn is_trig(set: MomentSet) -> bool {
    matches!(set, MomentSet::Trig2 | MomentSet::Trig3 | MomentSet::Trig4)
}

/// The set's order k: k + 1 is the size of its Hankel (power: 2k moments)
/// or Toeplitz (trigonometric: k complex moments) matrix.
pub fn order(set: MomentSet) -> usize {
    match set {
        MomentSet::Power4 | MomentSet::Trig2 => 2,
        MomentSet::Power6 | MomentSet::Trig3 => 3,
        MomentSet::Power8 | MomentSet::Trig4 => 4,
    }
}

/// Floats of moments a set keeps per pixel besides the 3 of `b0`: 2k.
pub fn floats(set: MomentSet) -> usize {
    2 * order(set)
}

/// Floats per pixel pass 2 sums on the CPU ([`Weighted`]).
pub const WEIGHTED_FLOATS: u64 = 7;

/// Rgba32Float moment targets on the GPU: `b0` (3 floats) and the moments.
pub fn moment_targets(set: MomentSet) -> u64 {
    (3 + floats(set) as u64).div_ceil(4)
}

/// Compositing bytes per pixel of `cpu/mboit.rs`: `b0` and the set's
/// moments, and the [`Weighted`] sums.
pub fn cpu_bytes_per_pixel(set: MomentSet) -> u64 {
    4 * (3 + floats(set) as u64 + WEIGHTED_FLOATS)
}

/// Compositing bytes per pixel of `gpu/mboit.rs`: its Rgba32Float moment
/// targets and two Rgba32Float weighted-sum targets.
pub fn gpu_bytes_per_pixel(set: MomentSet) -> u64 {
    16 * (moment_targets(set) + 2)
}

/// The set's index in the GPU's parameters (`MomentSet::ALL` order).
pub fn index(set: MomentSet) -> u32 {
    MomentSet::ALL.iter().position(|s| *s == set).unwrap_or(1) as u32
}

/// The set of an index of [`index`].
pub fn set_of(trig: bool, order: usize) -> MomentSet {
    match (trig, order) {
        (false, 2) => MomentSet::Power4,
        (false, 3) => MomentSet::Power6,
        (false, _) => MomentSet::Power8,
        (true, 2) => MomentSet::Trig2,
        (true, 3) => MomentSet::Trig3,
        (true, _) => MomentSet::Trig4,
    }
}

/// A pixel's moments: per-channel absorbance and the raw (unnormalised)
/// moments, `m[i] = sum(beta * z^(i+1))` (power) or
/// `m[2l], m[2l+1] = sum(beta * (cos, sin)((l+1) phase))` (trigonometric).
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct Moments {
    /// Per-channel total absorbance `sum(-ln(1 - a_c))`.
    pub b0: [f32; 3],
    /// Moments (only the set's first [`floats`] are used).
    pub m: [f32; MAX_MOMENTS],
}

/// The logarithmic depth warp of the paper (power and trigonometric moments
/// alike): view depth `d` to `2 ln(d / near) / ln(far / near) - 1` in
/// [-1, 1], computed from the window depth of a Vulkan perspective
/// projection, `d = near / (1 - depth (1 - near / far))`.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct DepthWarp {
    /// `1 - near / far`.
    pub k: f32,
    /// `near / far`: the smallest `1 - depth k` (at depth 1), so that `ln`
    /// never sees 0 where `k` rounds to 1.
    pub floor: f32,
    /// `1 / ln(far / near)`.
    pub inv_log: f32,
}

impl DepthWarp {
    /// The warp of a camera's planes (validated scenes have
    /// `0 < near < far`, finite; anything else gets near / far = 1e-6).
    pub fn new(znear: f32, zfar: f32) -> DepthWarp {
        let r = znear / zfar;
        let r = if r > 0.0 && r < 1.0 { r } else { 1e-6 };
        DepthWarp {
            k: 1.0 - r,
            floor: r,
            inv_log: 1.0 / -r.ln(),
        }
    }

    /// Warped depth in [-1, 1] of a window depth in [0, 1].
    #[inline]
    pub fn warp(&self, depth: f32) -> f32 {
        let s = (1.0 - depth * self.k).max(self.floor);
        let w = -s.ln() * self.inv_log;
        (2.0 * w - 1.0).clamp(-1.0, 1.0)
    }
}

/// Per-channel absorbance `-ln(1 - a)`, the opacity clamped to
/// `1 - MIN_TRANSMITTANCE` (so at most [`ABSORBANCE_MAX`]).
#[inline]
pub fn absorbance(opacity: [f32; 3]) -> [f32; 3] {
    opacity.map(|a| -(1.0 - a).max(MIN_TRANSMITTANCE).ln())
}

/// What one fragment adds in pass 1 (the GPU's additive blending sums
/// these): its per-channel absorbance and its moments at warped depth `z`,
/// weighted by the scalar absorbance `mean(absorbance)` (design rule 1).
#[inline]
pub fn moment_terms(set: MomentSet, z: f32, opacity: [f32; 3]) -> Moments {
    let b0 = absorbance(opacity);
    let beta = (b0[0] + b0[1] + b0[2]) / 3.0;
    let mut m = [0.0f32; MAX_MOMENTS];
    let k = order(set);
    if is_trig(set) {
        let phase = (z + 1.0) * WRAP_PHASE_SCALE;
        let u = C::new(phase.cos(), phase.sin());
        let mut p = u;
        for l in 0..k {
            m[2 * l] = beta * p.re;
            m[2 * l + 1] = beta * p.im;
            p = p.mul(u);
        }
    } else {
        let mut p = z;
        for v in m.iter_mut().take(2 * k) {
            *v = beta * p;
            p *= z;
        }
    }
    Moments { b0, m }
}

/// Adds `t` to `acc` (pass 1 on the CPU).
#[inline]
pub fn add_moments(acc: &mut Moments, t: &Moments) {
    for c in 0..3 {
        acc.b0[c] += t.b0[c];
    }
    for i in 0..MAX_MOMENTS {
        acc.m[i] += t.m[i];
    }
}

/// The reconstructed fraction `A` of the pixel's absorbance in front of
/// warped depth `z`, and whether a guard fired (design rule 2).
pub fn absorbance_fraction(set: MomentSet, mom: &Moments, z: f32) -> (f32, bool) {
    absorbance_fraction_at(set, &Reconstruction::new(set, mom), mom, z)
}

/// What a pixel's reconstruction needs from its moments alone, worked out
/// once for all of the pixel's fragments (`cpu/mboit.rs`): the mean
/// absorbance and, at the set's order, the biased normalised moments and
/// the LDL factors of their Hankel (power) or Toeplitz (trigonometric)
/// matrix. The reconstruction at a depth then solves with them; the values
/// are those of [`absorbance_fraction`] bit for bit (the same operations
/// on the same values: it is built on this).
pub struct Reconstruction {
    /// `mean(b0)`.
    b0: f32,
    /// The factors at the set's order (`None`: a pivot was not positive,
    /// or `b0` is below [`MIN_B0`]).
    top: Option<Factor>,
}

impl Reconstruction {
    /// The reconstruction of moments `mom` of set `set`.
    pub fn new(set: MomentSet, mom: &Moments) -> Reconstruction {
        let b0 = (mom.b0[0] + mom.b0[1] + mom.b0[2]) / 3.0;
        let top = (b0 >= MIN_B0)
            .then(|| factor(is_trig(set), order(set), mom, b0))
            .flatten();
        Reconstruction { b0, top }
    }
}

/// [`absorbance_fraction`] from the pixel's [`Reconstruction`] (of the
/// same `set` and `mom`).
pub fn absorbance_fraction_at(
    set: MomentSet,
    rec: &Reconstruction,
    mom: &Moments,
    z: f32,
) -> (f32, bool) {
    let b0 = rec.b0;
    if !(b0 >= MIN_B0) {
        return (0.0, false);
    }
    let trig = is_trig(set);
    let top = order(set);
    let mut k = top;
    while k >= 2 {
        // The orders below the top are factored where they are needed
        // (only where the top's pivots or result fail: rare).
        let a = if k == top {
            rec.top.as_ref().and_then(|f| solve(k, f, z))
        } else {
            factor(trig, k, mom, b0).and_then(|f| solve(k, &f, z))
        };
        if let Some((a, degraded)) = a {
            return (a, degraded || k != top);
        }
        k -= 1;
    }
    (OVERESTIMATION, true)
}

/// Per-channel transmittance in front of warped depth `z`,
/// `clamp(exp(-b0_c A), 0, 1)` (the reference's `saturate`), and whether a
/// guard fired.
#[inline]
pub fn transmittance(set: MomentSet, mom: &Moments, z: f32) -> ([f32; 3], bool) {
    transmittance_at(set, &Reconstruction::new(set, mom), mom, z)
}

/// [`transmittance`] from the pixel's [`Reconstruction`].
#[inline]
pub fn transmittance_at(
    set: MomentSet,
    rec: &Reconstruction,
    mom: &Moments,
    z: f32,
) -> ([f32; 3], bool) {
    let (a, guarded) = absorbance_fraction_at(set, rec, mom, z);
    (mom.b0.map(|b| (-b * a).exp().clamp(0.0, 1.0)), guarded)
}

/// Pass 2's per-pixel sums.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct Weighted {
    /// `sum(T_c * C_c)` over the pixel's fragments (premultiplied colour).
    pub color: [f32; 3],
    /// `sum(T_c * a_c)`.
    pub opacity: [f32; 3],
    /// Fragments whose reconstruction took a guarded branch.
    pub guarded: f32,
}

/// What one fragment adds in pass 2.
#[inline]
pub fn weighted_terms(t: [f32; 3], color: [f32; 3], opacity: [f32; 3], guarded: bool) -> Weighted {
    Weighted {
        color: [t[0] * color[0], t[1] * color[1], t[2] * color[2]],
        opacity: [t[0] * opacity[0], t[1] * opacity[1], t[2] * opacity[2]],
        guarded: if guarded { 1.0 } else { 0.0 },
    }
}

/// Adds `t` to `acc` (pass 2 on the CPU).
#[inline]
pub fn add_weighted(acc: &mut Weighted, t: &Weighted) {
    for c in 0..3 {
        acc.color[c] += t.color[c];
        acc.opacity[c] += t.opacity[c];
    }
    acc.guarded += t.guarded;
}

/// The pixel: `sum(T C) / sum(T a) * (1 - exp(-b0))` per channel over
/// `base * exp(-b0)` ([`finish`]), and whether it underflowed (some channel
/// has coverage but `sum(T a)` is 0: its colour is then `sum(T C)`).
#[inline]
pub fn resolve(b0: [f32; 3], w: &Weighted, base: [f32; 4]) -> ([f32; 4], bool) {
    let mut color = [0.0f32; 3];
    let mut total = [1.0f32; 3];
    let mut underflow = false;
    for c in 0..3 {
        total[c] = (-b0[c]).exp();
        let coverage = 1.0 - total[c];
        if w.opacity[c] > 0.0 {
            color[c] = w.color[c] / w.opacity[c] * coverage;
        } else {
            color[c] = w.color[c];
            underflow = underflow || coverage > 0.0;
        }
    }
    let acc = Accum {
        color: Vec3::from(color),
        transmittance: Vec3::from(total),
    };
    (finish(acc, base), underflow)
}

/// `circleToParameter` of the reference: a parameter growing monotonically
/// with the angle of a point on the unit circle (not its arc length), in
/// [0, 8).
#[inline]
pub fn circle_parameter(p: C) -> f32 {
    let mut r = p.im.abs() - p.re.abs();
    if p.re < 0.0 {
        r = 2.0 - r;
    }
    if p.im < 0.0 {
        r = 6.0 - r;
    }
    r
}

/// The weight of a root: 1 if it comes before the fragment's point on the
/// circle, plus the wrapping zone's linear ramp (the reference's
/// `getRootWeightFactor`).
#[inline]
fn root_weight(depth_parameter: f32, root_parameter: f32) -> f32 {
    let binary = if root_parameter < depth_parameter {
        1.0
    } else {
        0.0
    };
    binary + (root_parameter * WRAP_RAMP_SCALE + WRAP_RAMP_OFFSET).clamp(0.0, 1.0)
}

const N: usize = 5;

/// The bias vector of order-k power moments (its 2k moments).
fn bias_vector(k: usize) -> &'static [f32] {
    match k {
        2 => &BIAS_VECTOR_4,
        3 => &BIAS_VECTOR_6,
        _ => &BIAS_VECTOR_8,
    }
}

/// The factors of an order-k reconstruction ([`Reconstruction`]).
enum Factor {
    /// Power moments.
    Power(PowerFactor),
    /// Trigonometric moments.
    Trig(TrigFactor),
}

/// `b[0] = 1` and the biased normalised power moments, and the LDL^T
/// factors of their Hankel matrix `H[i][j] = b[i + j]`.
struct PowerFactor {
    b: [f32; 2 * N - 1],
    l: [[f32; N]; N],
    d: [f32; N],
}

/// `b[0] = 1` and the biased normalised trigonometric moments, and the
/// LDL^H factors of their Toeplitz matrix.
struct TrigFactor {
    b: [C; N],
    l: [[C; N]; N],
    d: [f32; N],
}

/// The order-k factors of moments `mom` of mean absorbance `b0`: `None`
/// where a pivot is not positive.
fn factor(trig: bool, k: usize, mom: &Moments, b0: f32) -> Option<Factor> {
    if trig {
        trig_factor(k, mom, b0).map(Factor::Trig)
    } else {
        power_factor(k, mom, b0).map(Factor::Power)
    }
}

/// The order-k reconstruction at warped depth `z` from its factors:
/// `None` where the result is not finite.
fn solve(k: usize, f: &Factor, z: f32) -> Option<(f32, bool)> {
    match f {
        Factor::Power(f) => power_solve(k, f, z),
        Factor::Trig(f) => trig_solve(k, f, z),
    }
}

/// The factors of the order-k power-moment reconstruction (k + 1 points of
/// support): `None` where a pivot is not positive.
fn power_factor(k: usize, mom: &Moments, b0: f32) -> Option<PowerFactor> {
    let n = k + 1;
    let bv = bias_vector(k);
    let alpha = bias(false, k);
    // b[0] = 1, b[i] the biased normalised moments (mix(b, bias_vector, alpha)).
    let mut b = [0.0f32; 2 * N - 1];
    b[0] = 1.0;
    for i in 0..2 * k {
        b[i + 1] = (mom.m[i] / b0) * (1.0 - alpha) + bv[i] * alpha;
    }
    // LDL^T of the Hankel matrix H[i][j] = b[i + j].
    let mut l = [[0.0f32; N]; N];
    let mut d = [0.0f32; N];
    for j in 0..n {
        let mut dj = b[2 * j];
        for q in 0..j {
            dj -= l[j][q] * l[j][q] * d[q];
        }
        if !(dj > 0.0) || !dj.is_finite() {
            return None;
        }
        d[j] = dj;
        for i in j + 1..n {
            let mut s = b[i + j];
            for q in 0..j {
                s -= l[i][q] * l[j][q] * d[q];
            }
            l[i][j] = s / dj;
        }
    }
    Some(PowerFactor { b, l, d })
}

/// Order-k power-moment reconstruction at `z` from its factors: `None`
/// where the result is not finite.
fn power_solve(k: usize, f: &PowerFactor, z: f32) -> Option<(f32, bool)> {
    let n = k + 1;
    let PowerFactor { b, l, d } = f;
    // Solve H c = (1, z, ..., z^k): the kernel polynomial's coefficients.
    let mut c = [C::ZERO; N];
    let mut p = 1.0f32;
    for ci in c.iter_mut().take(n) {
        *ci = C::real(p);
        p *= z;
    }
    for i in 0..n {
        for q in 0..i {
            c[i] = c[i].sub(c[q].scale(l[i][q]));
        }
    }
    for i in 0..n {
        c[i] = c[i].scale(1.0 / d[i]);
    }
    for i in (0..n).rev() {
        for q in i + 1..n {
            c[i] = c[i].sub(c[q].scale(l[q][i]));
        }
    }
    let deg = degree(k, &c);
    let roots = roots(deg, &c);
    let mut x = [C::ZERO; N];
    let mut f = [0.0f32; N];
    x[0] = C::real(z);
    f[0] = OVERESTIMATION;
    for i in 0..deg {
        // The roots are real (H is positive definite); keep the real part.
        x[i + 1] = C::real(roots[i].re);
        f[i + 1] = if roots[i].re < z { 1.0 } else { 0.0 };
    }
    let q = interpolate(deg, &x, &f);
    let mut a = q[0].re;
    for j in 1..=deg {
        a += q[j].re * b[j];
    }
    a.is_finite().then_some((a, deg != k))
}

/// The factors of the order-k trigonometric-moment reconstruction: `None`
/// where a pivot is not positive.
fn trig_factor(k: usize, mom: &Moments, b0: f32) -> Option<TrigFactor> {
    let n = k + 1;
    let scale = 1.0 - bias(true, k);
    let mut b = [C::ZERO; N];
    b[0] = C::real(1.0);
    for (j, bj) in b.iter_mut().enumerate().take(n).skip(1) {
        *bj = C::new(mom.m[2 * j - 2] / b0, mom.m[2 * j - 1] / b0).scale(scale);
    }
    // LDL^H of the Toeplitz matrix T[i][j] = b[i - j] (i >= j), conj(b[j - i]).
    let mut l = [[C::ZERO; N]; N];
    let mut d = [0.0f32; N];
    for j in 0..n {
        let mut dj = 1.0f32;
        for q in 0..j {
            dj -= l[j][q].norm2() * d[q];
        }
        if !(dj > 0.0) || !dj.is_finite() {
            return None;
        }
        d[j] = dj;
        for i in j + 1..n {
            let mut s = b[i - j];
            for q in 0..j {
                s = s.sub(l[i][q].mul(l[j][q].conj()).scale(d[q]));
            }
            l[i][j] = s.scale(1.0 / dj);
        }
    }
    Some(TrigFactor { b, l, d })
}

/// Order-k trigonometric-moment reconstruction at `z` from its factors:
/// `None` where the result is not finite.
fn trig_solve(k: usize, f: &TrigFactor, z: f32) -> Option<(f32, bool)> {
    let n = k + 1;
    let TrigFactor { b, l, d } = f;
    let phase = (z + 1.0) * WRAP_PHASE_SCALE;
    let u = C::new(phase.cos(), phase.sin());
    let mut c = [C::ZERO; N];
    let mut p = C::real(1.0);
    for ci in c.iter_mut().take(n) {
        *ci = p;
        p = p.mul(u);
    }
    for i in 0..n {
        for q in 0..i {
            c[i] = c[i].sub(l[i][q].mul(c[q]));
        }
    }
    for i in 0..n {
        c[i] = c[i].scale(1.0 / d[i]);
    }
    for i in (0..n).rev() {
        for q in i + 1..n {
            c[i] = c[i].sub(l[q][i].conj().mul(c[q]));
        }
    }
    // The kernel polynomial has the conjugated coefficients.
    for ci in c.iter_mut().take(n) {
        *ci = ci.conj();
    }
    let deg = degree(k, &c);
    let roots = roots(deg, &c);
    let mut x = [C::ZERO; N];
    let mut f = [0.0f32; N];
    x[0] = u;
    f[0] = OVERESTIMATION;
    let depth_parameter = circle_parameter(u);
    for i in 0..deg {
        x[i + 1] = roots[i];
        f[i + 1] = root_weight(depth_parameter, circle_parameter(roots[i]));
    }
    let q = interpolate(deg, &x, &f);
    let mut a = 0.0f32;
    for j in 0..=deg {
        a += b[j].mul(q[j]).re;
    }
    a.is_finite().then_some((a, deg != k))
}

/// Relative size below which the kernel polynomial's leading coefficient
/// counts as 0: its degree drops and a root has gone to infinity. That
/// root carries no mass of the canonical representation, so the
/// interpolation runs through the finite points only, one degree lower (a
/// guarded branch: the reference divides by the zero coefficient and gets
/// NaN; symmetric layer pairs hit it exactly, see the unit tests).
pub const LEADING_EPSILON: f32 = 1e-5;

/// The kernel polynomial's effective degree (at least 1).
fn degree(k: usize, c: &[C; N]) -> usize {
    let mut big = 0.0f32;
    for ci in c.iter().take(k + 1) {
        big = big.max(ci.norm2());
    }
    let mut deg = k;
    while deg > 1 && !(c[deg].norm2() > LEADING_EPSILON * LEADING_EPSILON * big) {
        deg -= 1;
    }
    deg
}

/// Coefficients (ascending) of the degree-k polynomial through
/// `(x[i], f[i])`, i = 0..=k: Newton's divided differences, then expanded.
fn interpolate(k: usize, x: &[C; N], f: &[f32; N]) -> [C; N] {
    let mut dd = [C::ZERO; N];
    for i in 0..=k {
        dd[i] = C::real(f[i]);
    }
    for lvl in 1..=k {
        for i in (lvl..=k).rev() {
            dd[i] = dd[i].sub(dd[i - 1]).div(x[i].sub(x[i - lvl]));
        }
    }
    // p = dd[k]; p = p (x - x[j]) + dd[j] for j = k-1 down to 0.
    let mut p = [C::ZERO; N];
    p[0] = dd[k];
    for j in (0..k).rev() {
        let deg = k - 1 - j; // degree of p before this step
        p[deg + 1] = p[deg];
        for i in (1..=deg).rev() {
            p[i] = p[i - 1].sub(p[i].mul(x[j]));
        }
        p[0] = dd[j].sub(p[0].mul(x[j]));
    }
    p
}

/// The k roots of the degree-k polynomial `sum(c[i] x^i)`, k in 1..=4, in
/// closed form over the complex numbers.
fn roots(k: usize, c: &[C; N]) -> [C; 4] {
    let inv = c[k].recip();
    let m = |i: usize| c[i].mul(inv);
    match k {
        1 => [m(0).neg(), C::ZERO, C::ZERO, C::ZERO],
        2 => {
            let [r0, r1] = quadratic(m(1), m(0));
            [r0, r1, C::ZERO, C::ZERO]
        }
        3 => {
            let [r0, r1, r2] = cubic(m(2), m(1), m(0));
            [r0, r1, r2, C::ZERO]
        }
        _ => quartic(m(3), m(2), m(1), m(0)),
    }
}

/// Roots of `x^2 + b x + c`, without cancellation (the larger one from the
/// formula, the other by Vieta).
fn quadratic(b: C, c: C) -> [C; 2] {
    let h = b.scale(0.5);
    let s = h.mul(h).sub(c).sqrt();
    let q = if h.conj().mul(s).re >= 0.0 {
        h.add(s).neg()
    } else {
        s.sub(h)
    };
    if q.norm2() == 0.0 {
        return [C::ZERO, C::ZERO];
    }
    [q, c.div(q)]
}

/// Roots of `x^3 + a x^2 + b x + c` (Cardano, on the depressed cubic).
fn cubic(a: C, b: C, c: C) -> [C; 3] {
    let a3 = a.scale(1.0 / 3.0);
    // t = x + a/3: t^3 + p t + q.
    let p = b.sub(a.mul(a3));
    let q = a3.mul(a3).mul(a3).scale(2.0).sub(a3.mul(b)).add(c);
    let hq = q.scale(-0.5);
    let s = hq.mul(hq).add(p.mul(p).mul(p).scale(1.0 / 27.0)).sqrt();
    let w0 = hq.add(s);
    let w1 = hq.sub(s);
    let w = if w0.norm2() >= w1.norm2() { w0 } else { w1 };
    let u = w.cbrt();
    let omega = C::new(-0.5, 0.866_025_4);
    let mut out = [C::ZERO; 3];
    let mut uj = u;
    for o in out.iter_mut() {
        let t = if uj.norm2() == 0.0 {
            C::ZERO
        } else {
            uj.sub(p.div(uj.scale(3.0)))
        };
        *o = t.sub(a3);
        uj = uj.mul(omega);
    }
    out
}

/// Roots of `x^4 + a x^3 + b x^2 + c x + d` (Ferrari: the depressed
/// quartic as a difference of squares, through its resolvent cubic).
fn quartic(a: C, b: C, c: C, d: C) -> [C; 4] {
    let a4 = a.scale(0.25);
    let a4_2 = a4.mul(a4);
    // y = x + a/4: y^4 + p y^2 + q y + r.
    let p = b.sub(a4_2.scale(6.0));
    let q = c.sub(a4.mul(b).scale(2.0)).add(a4_2.mul(a4).scale(8.0));
    let r = d
        .sub(a4.mul(c))
        .add(a4_2.mul(b))
        .sub(a4_2.mul(a4_2).scale(3.0));
    // Resolvent: m^3 + p m^2 + (p^2/4 - r) m - q^2/8 = 0; its root of
    // largest magnitude.
    let ms = cubic(p, p.mul(p).scale(0.25).sub(r), q.mul(q).scale(-0.125));
    let mut m = ms[0];
    for mi in &ms[1..] {
        if mi.norm2() > m.norm2() {
            m = *mi;
        }
    }
    let out = if m.norm2() == 0.0 {
        // q = 0: y^4 + p y^2 + r, a quadratic in y^2.
        let [s0, s1] = quadratic(p, r);
        let (y0, y1) = (s0.sqrt(), s1.sqrt());
        [y0, y0.neg(), y1, y1.neg()]
    } else {
        let s = m.scale(2.0).sqrt();
        let half = p.scale(0.5).add(m);
        let t = q.div(s.scale(2.0));
        let [y0, y1] = quadratic(s.neg(), half.add(t));
        let [y2, y3] = quadratic(s, half.sub(t));
        [y0, y1, y2, y3]
    };
    out.map(|y| y.sub(a4))
}

/// A complex number in f32 (the WGSL mirror is a `vec2<f32>`).
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct C {
    /// Real part.
    pub re: f32,
    /// Imaginary part.
    pub im: f32,
}

impl C {
    const ZERO: C = C { re: 0.0, im: 0.0 };

    /// `re + i im`.
    pub fn new(re: f32, im: f32) -> C {
        C { re, im }
    }
    fn real(re: f32) -> C {
        C { re, im: 0.0 }
    }
    fn add(self, o: C) -> C {
        C::new(self.re + o.re, self.im + o.im)
    }
    fn sub(self, o: C) -> C {
        C::new(self.re - o.re, self.im - o.im)
    }
    fn neg(self) -> C {
        C::new(-self.re, -self.im)
    }
    fn scale(self, s: f32) -> C {
        C::new(self.re * s, self.im * s)
    }
    fn mul(self, o: C) -> C {
        C::new(
            self.re * o.re - self.im * o.im,
            self.re * o.im + self.im * o.re,
        )
    }
    fn conj(self) -> C {
        C::new(self.re, -self.im)
    }
    fn norm2(self) -> f32 {
        self.re * self.re + self.im * self.im
    }
    fn recip(self) -> C {
        self.conj().scale(1.0 / self.norm2())
    }
    fn div(self, o: C) -> C {
        self.mul(o.recip())
    }
    /// Principal square root.
    fn sqrt(self) -> C {
        let r = self.norm2().sqrt();
        let re = ((r + self.re) * 0.5).max(0.0).sqrt();
        let im = ((r - self.re) * 0.5).max(0.0).sqrt();
        C::new(re, if self.im < 0.0 { -im } else { im })
    }
    /// Principal cube root (0 for 0).
    fn cbrt(self) -> C {
        let r2 = self.norm2();
        if r2 == 0.0 {
            return C::ZERO;
        }
        let m = r2.powf(1.0 / 6.0);
        let t = self.im.atan2(self.re) / 3.0;
        C::new(m * t.cos(), m * t.sin())
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// A polynomial of real ascending coefficients `v` (the rest zero).
    fn poly(v: &[f32]) -> [C; N] {
        let mut c = [C::ZERO; N];
        for (ci, &x) in c.iter_mut().zip(v) {
            *ci = C::real(x);
        }
        c
    }

    fn frags(set: MomentSet, list: &[(f32, f32)]) -> Moments {
        let mut m = Moments::default();
        for &(z, a) in list {
            add_moments(&mut m, &moment_terms(set, z, [a; 3]));
        }
        m
    }

    /// One fragment's pass-1 terms against their definitions, in f64:
    /// per-channel absorbance `-ln(1 - a)`, its mean `beta`, and the moments
    /// `beta z^(i+1)` (power) or `beta (cos, sin)((l + 1) phase)` with
    /// `phase = (z + 1) WRAP_PHASE_SCALE` (trigonometric), the unused ones
    /// zero. f32 evaluation (ln, cos, sin, up to 8 products): well below
    /// 1e-5 on values of order 1.
    #[test]
    fn moment_terms_are_their_definitions() {
        let opacity = [0.3f32, 0.5, 0.7];
        let b0: Vec<f64> = opacity.iter().map(|&a| -(1.0 - a as f64).ln()).collect();
        let beta = b0.iter().sum::<f64>() / 3.0;
        for set in MomentSet::ALL {
            let k = order(set);
            for z in [-0.9f32, -0.2, 0.35, 0.8] {
                let t = moment_terms(set, z, opacity);
                let mut want = [0.0f64; MAX_MOMENTS];
                let zd = z as f64;
                if matches!(set, MomentSet::Trig2 | MomentSet::Trig3 | MomentSet::Trig4) {
                    let phase = (zd + 1.0) * WRAP_PHASE_SCALE as f64;
                    for l in 0..k {
                        want[2 * l] = beta * ((l + 1) as f64 * phase).cos();
                        want[2 * l + 1] = beta * ((l + 1) as f64 * phase).sin();
                    }
                } else {
                    for (i, w) in want.iter_mut().take(2 * k).enumerate() {
                        *w = beta * zd.powi(i as i32 + 1);
                    }
                }
                for (c, (&got, &w)) in t.b0.iter().zip(&b0).enumerate() {
                    assert!((got as f64 - w).abs() < 1e-5, "{set:?} b0[{c}]");
                }
                for (i, (&got, &w)) in t.m.iter().zip(&want).enumerate() {
                    assert!(
                        (got as f64 - w).abs() < 1e-5,
                        "{set:?} z {z}: moment {i} is {got}, want {w}"
                    );
                }
            }
        }
    }

    /// The warp of the paper, `2 ln(d / near) / ln(far / near) - 1`, at view
    /// depths `d` from near to far given as Vulkan window depths
    /// `(1 - near / d) / (1 - near / far)`. f32 logarithms of values of
    /// order 1: within 1e-5.
    #[test]
    fn the_depth_warp_is_logarithmic_in_view_depth() {
        let (near, far) = (0.1f64, 100.0f64);
        let warp = DepthWarp::new(near as f32, far as f32);
        for d in [0.1, 0.13, 0.5, 3.0, 17.0, 40.0, 99.0, 100.0] {
            let depth = ((1.0 - near / d) / (1.0 - near / far)) as f32;
            let want = 2.0 * (d / near).ln() / (far / near).ln() - 1.0;
            let got = warp.warp(depth) as f64;
            assert!((got - want).abs() < 1e-5, "d {d}: {got} against {want}");
        }
    }

    /// The GPU's set index is the position in `MomentSet::ALL`, and
    /// `set_of` inverts it through the set's kind and order.
    #[test]
    fn set_indices_are_positions_and_invert() {
        for (i, set) in MomentSet::ALL.into_iter().enumerate() {
            assert_eq!(index(set), i as u32, "{set:?}");
            assert_eq!(set_of(is_trig(set), order(set)), set);
        }
    }

    /// Moments of at most two fragments determine them (every set here
    /// has order 2 or more: its bound is sharp away from the support), so
    /// the transmittance the reconstruction gives in front of, between and
    /// behind two layers of opacity 0.5 at warped depths -0.3 and 0.4 is
    /// the exact 1, 0.5, 0.25, and that of one layer 1 and 0.5, and no
    /// guard fires. The sets' biases (up to 4e-4, `bias`) and f32 make them
    /// differ by up to 2.2e-4 (measured); the bound 2e-3 is far below the
    /// 0.25 between consecutive values.
    #[test]
    fn transmittance_of_one_and_two_layers_is_exact() {
        for set in MomentSet::ALL {
            let one = frags(set, &[(0.0, 0.5)]);
            let two = frags(set, &[(-0.3, 0.5), (0.4, 0.5)]);
            for (m, z, want) in [
                (&one, -0.5, 1.0),
                (&one, 0.5, 0.5),
                (&two, -0.6, 1.0),
                (&two, 0.05, 0.5),
                (&two, 0.7, 0.25),
            ] {
                let (t, guarded) = transmittance(set, m, z);
                assert!(!guarded, "{set:?} at {z}");
                for c in t {
                    assert!(
                        (c - want).abs() < 2e-3,
                        "{set:?} at {z}: {t:?}, want {want}"
                    );
                }
            }
        }
    }

    /// Moments the top order cannot reconstruct (the last moment made
    /// impossible: a negative sixth power moment, a trigonometric one of
    /// modulus 5 times the total) fall back to the order below, which reads
    /// only the moments before it: the same absorbance fraction as the
    /// smaller set of the same kind gives, flagged as degraded. The true
    /// moments of the same fragments reconstruct at the top order,
    /// unflagged.
    #[test]
    fn an_impossible_last_moment_falls_back_to_the_order_below() {
        for (top, below) in [
            (MomentSet::Power6, MomentSet::Power4),
            (MomentSet::Trig3, MomentSet::Trig2),
        ] {
            let good = frags(top, &[(-0.4, 0.5), (0.3, 0.6)]);
            let mut bad = good;
            if is_trig(top) {
                bad.m[4] = 5.0 * bad.b0[0];
                bad.m[5] = 0.0;
            } else {
                bad.m[5] = -10.0 * bad.b0[0];
            }
            for z in [-0.6f32, 0.0, 0.5] {
                let (a, degraded) = absorbance_fraction(top, &bad, z);
                let (want, below_degraded) = absorbance_fraction(below, &bad, z);
                assert!(!below_degraded, "{below:?} at {z}");
                assert!(degraded, "{top:?} at {z}: the fallback is flagged");
                assert_eq!(a, want, "{top:?} at {z}");
                assert!(!absorbance_fraction(top, &good, z).1, "{top:?} at {z}");
            }
        }
    }

    /// Each order's bias vector has that order's 2k moments, and is the
    /// moment vector of a distribution on more than k points (what makes
    /// the biased Hankel matrix positive definite): every pivot of the LDL
    /// of `H[i][j] = (1, bv)[i + j]`, in f64, is positive.
    #[test]
    fn each_order_has_its_own_bias_vector() {
        for k in 2..=4 {
            let bv = bias_vector(k);
            assert_eq!(bv.len(), 2 * k, "order {k}");
            let b: Vec<f64> = std::iter::once(1.0)
                .chain(bv.iter().map(|&v| f64::from(v)))
                .collect();
            let n = k + 1;
            let mut l = vec![vec![0.0f64; n]; n];
            let mut d = vec![0.0f64; n];
            for j in 0..n {
                d[j] = b[2 * j] - (0..j).map(|q| l[j][q] * l[j][q] * d[q]).sum::<f64>();
                assert!(d[j] > 0.0, "order {k}: pivot {j} is {}", d[j]);
                for i in j + 1..n {
                    let s = b[i + j] - (0..j).map(|q| l[i][q] * l[j][q] * d[q]).sum::<f64>();
                    l[i][j] = s / d[j];
                }
            }
        }
    }

    /// A root's weight: 1 where its circle parameter is below the
    /// fragment's (strictly: a root at the fragment's own point is not in
    /// front of it, the reference's `<`), plus a ramp from 0 where the
    /// wrapping zone begins (`circle_parameter` at angle `-angle`, about
    /// 6.64) to 1 at its end (7). The ramp's ends and middle are computed
    /// here from the angle, not from the ramp's constants (which carry 5
    /// to 6 digits, `wrapping_zone_constants_follow_from_the_angle`), so
    /// they hold to 1e-3.
    #[test]
    fn a_root_weight_ramps_across_the_wrapping_zone() {
        let t = WRAPPING_ZONE_ANGLE;
        let begin = circle_parameter(C::new((-t).cos(), (-t).sin()));
        assert!((6.5..7.0).contains(&begin), "{begin}");
        let mid = 0.5 * (begin + 7.0);
        for (depth, binary) in [(-2.0, 0.0), (8.0, 1.0)] {
            assert_eq!(root_weight(depth, begin - 0.1), binary);
            assert_eq!(root_weight(depth, 3.0), binary);
            for (root, ramp) in [(begin, 0.0), (mid, 0.5), (7.0, 1.0)] {
                let w = root_weight(depth, root);
                assert!((w - binary - ramp).abs() < 1e-3, "{depth} {root}: {w}");
            }
        }
        assert_eq!(root_weight(0.5, 0.5), 0.0);
        assert_eq!(root_weight(0.5, 0.4), 1.0);
    }

    /// A fragment at the near plane (warped depth -1: phase 0, the point
    /// (1, 0) of the circle, where the circle parameter starts) has nothing
    /// in front of it, whatever lies behind: transmittance 1 within the
    /// sets' bias and f32 (2e-3, as in the test above).
    #[test]
    fn a_fragment_at_the_near_plane_has_nothing_in_front() {
        assert_eq!(circle_parameter(C::new(1.0, 0.0)), -1.0);
        for set in MomentSet::ALL {
            let m = frags(set, &[(0.0, 0.5), (0.5, 0.5)]);
            let (t, guarded) = transmittance(set, &m, -1.0);
            assert!(!guarded, "{set:?}");
            for c in t {
                assert!((c - 1.0).abs() < 2e-3, "{set:?}: {t:?}");
            }
        }
    }

    #[test]
    fn wrapping_zone_constants_follow_from_the_angle() {
        let t = WRAPPING_ZONE_ANGLE;
        assert!((WRAP_PHASE_SCALE - (std::f32::consts::PI - 0.5 * t)).abs() < 1e-6);
        let begin = circle_parameter(C::new((-t).cos(), (-t).sin()));
        let scale = 1.0 / (7.0 - begin);
        assert!((WRAP_RAMP_SCALE - scale).abs() < 1e-4, "{scale}");
        assert!((WRAP_RAMP_OFFSET - (1.0 - 7.0 * scale)).abs() < 1e-3);
        assert!((MIN_TRANSMITTANCE - (-ABSORBANCE_MAX).exp()).abs() < 1e-10);
        // 0.999 rounds in f32 by up to 6e-8 of itself: 1e-7 on its log.
        assert!((MIN_B0 + (1.0f32 - 0.001).ln()).abs() < 1e-7);
    }

    #[test]
    fn root_solvers_find_known_roots() {
        // (x - 1)(x + 2)(x - 0.5)(x + 0.25) and its lower-degree factors.
        let check = |got: &[C], want: &[f32]| {
            for w in want {
                let best = got
                    .iter()
                    .map(|g| ((g.re - w).powi(2) + g.im.powi(2)).sqrt())
                    .fold(f32::INFINITY, f32::min);
                // f32 closed forms on well-separated roots: measured < 1e-5.
                assert!(best < 1e-4, "root {w} not in {got:?}");
            }
        };
        check(&quadratic(C::real(1.0), C::real(-2.0)), &[1.0, -2.0]);
        // (x-1)(x+2)(x-0.5) = x^3 + 0.5x^2 - 2.5x + 1
        check(
            &cubic(C::real(0.5), C::real(-2.5), C::real(1.0)),
            &[1.0, -2.0, 0.5],
        );
        // times (x + 0.25): x^4 + 0.75x^3 - 2.375x^2 + 0.375x + 0.25
        check(
            &quartic(
                C::real(0.75),
                C::real(-2.375),
                C::real(0.375),
                C::real(0.25),
            ),
            &[1.0, -2.0, 0.5, -0.25],
        );
    }

    /// `roots` of a polynomial in ascending coefficients, at each degree
    /// 1 to 4 and not monic (it divides by the leading coefficient and
    /// picks the closed form by degree): 2 (x - 0.5) and its products with
    /// (x + 2), (x - 1) and (x + 0.25), to the solvers' 1e-4 above.
    #[test]
    fn roots_of_each_degree_from_ascending_coefficients() {
        for (k, coefficients, want) in [
            (1, &[-1.0, 2.0][..], &[0.5][..]),
            (2, &[-2.0, 3.0, 2.0][..], &[0.5, -2.0][..]),
            (3, &[2.0, -5.0, 1.0, 2.0][..], &[0.5, -2.0, 1.0][..]),
            (
                4,
                &[0.5, 0.75, -4.75, 1.5, 2.0][..],
                &[0.5, -2.0, 1.0, -0.25][..],
            ),
        ] {
            let got = roots(k, &poly(coefficients));
            for w in want {
                let best = got[..k]
                    .iter()
                    .map(|g| ((g.re - w).powi(2) + g.im.powi(2)).sqrt())
                    .fold(f32::INFINITY, f32::min);
                assert!(best < 1e-4, "degree {k}: root {w} not in {got:?}");
            }
        }
    }

    /// The quartic solves through the resolvent cubic's root of largest
    /// modulus: the others can be near zero (their product is q^2/8), where
    /// f32's absolute error in them is a large relative one, and the
    /// roots built on them are wrong. Measured with the smallest root
    /// instead: errors of 0.06 to 1.2 on the real quartics below. With the
    /// cubic's first root (the one of largest real part), 3.7e-3 on the
    /// complex one: its depressed roots 0.001 +- i, -0.001 +- 0.5i pair
    /// into sums 0.002, 1.5i and 0.5i, so its resolvent roots are 2e-6,
    /// -1.125 and -0.125, and the first is the tiny one.
    /// Roots of order 1, the monic coefficients formed in f64, then
    /// rounded to f32: measured error below 1e-6 (8e-7 on the complex
    /// one), held to 1e-5.
    #[test]
    fn the_quartic_keeps_its_digits_through_the_largest_resolvent_root() {
        let real = |v: [f64; 4]| v.map(|re| (re, 0.0));
        for want in [
            real([0.25, 0.5, 0.75, 1.0]),
            real([0.1, 0.2, 0.3, 0.4]),
            real([0.1, 0.2, 0.30001, 0.4]),
            real([-0.5, -0.25, 0.25, 0.5000001]),
            real([-2.0, -1.0, 1.001, 1.999]),
            real([-3.0, -1.0, 1.0, 3.0001]),
            [(0.501, 1.0), (0.501, -1.0), (0.499, 0.5), (0.499, -0.5)],
        ] {
            // prod (x - w), ascending, in complex f64 (real for these).
            let mut c = vec![(1.0f64, 0.0f64)];
            for (wr, wi) in want {
                let mut next = vec![(0.0, 0.0); c.len() + 1];
                for (i, &(cr, ci)) in c.iter().enumerate() {
                    next[i + 1].0 += cr;
                    next[i + 1].1 += ci;
                    next[i].0 -= wr * cr - wi * ci;
                    next[i].1 -= wr * ci + wi * cr;
                }
                c = next;
            }
            assert!(c.iter().all(|v| v.1.abs() < 1e-12), "{c:?}");
            let [a, b, cc, d] = [c[3], c[2], c[1], c[0]].map(|v| C::real(v.0 as f32));
            let got = quartic(a, b, cc, d);
            for (wr, wi) in want {
                let best = got
                    .iter()
                    .map(|g| ((g.re as f64 - wr).powi(2) + (g.im as f64 - wi).powi(2)).sqrt())
                    .fold(f64::INFINITY, f64::min);
                assert!(
                    best < 1e-5,
                    "{want:?}: root {wr}+{wi}i not in {got:?} ({best:e})"
                );
            }
        }
    }

    /// The quadratic takes the larger root from the formula and the other
    /// by Vieta, so widely separated roots keep their digits: the roots
    /// of x^2 - 1e4 x + 1 are 1e4 and 1e-4 (the formula alone would give the small one as
    /// a difference of two f32 values near 5000: 0). Relative error 1e-3.
    #[test]
    fn the_quadratic_keeps_widely_separated_roots() {
        let r = quadratic(C::real(-1e4), C::real(1.0));
        for w in [1e4f32, 1e-4] {
            let best = r
                .iter()
                .map(|g| ((g.re - w).powi(2) + g.im.powi(2)).sqrt() / w)
                .fold(f32::INFINITY, f32::min);
            assert!(best < 1e-3, "root {w} not in {r:?}");
        }
    }

    /// The kernel polynomial's degree drops while its leading coefficient
    /// is at most `LEADING_EPSILON` of the largest in modulus (of all
    /// k + 1), and never below 1.
    #[test]
    fn the_degree_drops_past_negligible_leading_coefficients_only() {
        for (k, coefficients, want) in [
            (3, &[1.0, 2.0, 3.0, 4.0][..], 3),
            // 1e-6 is below 1e-5 of 3; 1e-4 is not.
            (3, &[1.0, 2.0, 3.0, 1e-6][..], 2),
            (3, &[1.0, 2.0, 3.0, 1e-4][..], 3),
            // Two negligible coefficients, then 2.
            (3, &[1.0, 2.0, 1e-7, 1e-7][..], 1),
            // The largest is the one below the leading one.
            (2, &[1e-3, 1.0, 1e-6][..], 1),
            // 5e-4 is below 1e-5 of 100, though large against 1e-10.
            (3, &[100.0, 0.0, 0.0, 5e-4][..], 1),
            // Never below 1, not even for a zero polynomial.
            (2, &[0.0, 0.0, 0.0][..], 1),
            (4, &[1.0, 0.0, 0.0, 0.0, 0.0][..], 1),
        ] {
            assert_eq!(degree(k, &poly(coefficients)), want, "{coefficients:?}");
        }
    }

    /// Trigonometric moments place a fragment 0.05 in front of a single
    /// layer in front of it, and 0.05 behind it behind (the depth's point
    /// on the circle is the moments' own, `(z + 1) WRAP_PHASE_SCALE`):
    /// transmittance measured at least 0.9984 and within 0.0023 of 0.5;
    /// the bounds 0.99 and 0.01 leave room for f32 and the bias, and a
    /// point shifted by the wrapping zone's angle (0.1 in depth) reads 0.50
    /// in front.
    #[test]
    fn trigonometric_moments_resolve_a_layer_to_a_twentieth() {
        for set in [MomentSet::Trig2, MomentSet::Trig3, MomentSet::Trig4] {
            let m = frags(set, &[(0.0, 0.5)]);
            let (front, _) = transmittance(set, &m, -0.05);
            let (back, _) = transmittance(set, &m, 0.05);
            assert!(
                front.iter().all(|&t| t >= 0.99),
                "{set:?} in front: {front:?}"
            );
            assert!(
                back.iter().all(|&t| (t - 0.5).abs() < 0.01),
                "{set:?} behind: {back:?}"
            );
        }
    }

    #[test]
    fn two_separated_layers_reconstruct_their_order() {
        // A layer at z = -0.5 and one at 0.5, absorbance 1 each: in front of
        // the first nothing absorbs, behind it half of the total.
        for set in MomentSet::ALL {
            let m = frags(set, &[(-0.5, 0.6), (0.5, 0.6)]);
            let (front, g0) = absorbance_fraction(set, &m, -0.9);
            let (between, g1) = absorbance_fraction(set, &m, 0.0);
            let (back, g2) = absorbance_fraction(set, &m, 0.9);
            // z = 0 lies exactly between the layers: the symmetric case
            // whose kernel polynomial loses its leading term (guarded).
            assert!(!g0 && !g2, "{set:?} guarded");
            let _ = g1;
            // MBOIT's bounds between the layers are loose; measured front
            // <= 0.05, between 0.3..0.7, back >= 0.9 for every set.
            assert!(front < 0.15, "{set:?} front {front}");
            assert!((0.2..0.8).contains(&between), "{set:?} between {between}");
            assert!(back > 0.85, "{set:?} back {back}");
        }
    }

    #[test]
    fn degenerate_moments_stay_finite() {
        for set in MomentSet::ALL {
            let cases: [&[(f32, f32)]; 4] = [
                &[(0.3, 0.5)],
                &[(0.3, 0.5); 40],
                &[(1.0, 1.0), (1.0, 1.0)],
                &[(-1.0, 0.999_999), (-1.0, 0.2)],
            ];
            for list in cases {
                let m = frags(set, list);
                for z in [-1.0, 0.3, 1.0] {
                    let (t, _) = transmittance(set, &m, z);
                    assert!(t.iter().all(|v| v.is_finite() && (0.0..=1.0).contains(v)));
                }
            }
        }
    }

    #[test]
    fn impossible_moments_take_the_guard_and_stay_finite() {
        for set in MomentSet::ALL {
            // Moments no distribution has (power: E[z^2] < E[z]^2; trig:
            // |E[u]| > 1), as f32 rounding of near-singular sums can make:
            // every pivot test fails down to order 2, so A is the constant.
            let mut m = Moments {
                b0: [1.0; 3],
                ..Moments::default()
            };
            m.m[..2].copy_from_slice(if is_trig(set) {
                &[0.9, 0.9]
            } else {
                &[0.5, -0.5]
            });
            let (a, guarded) = absorbance_fraction(set, &m, 0.2);
            assert!(guarded, "{set:?} not guarded");
            assert_eq!(a, OVERESTIMATION, "{set:?}");
            let (t, _) = transmittance(set, &m, 0.2);
            assert!(t.iter().all(|v| v.is_finite()), "{set:?}: {t:?}");
        }
    }

    #[test]
    fn the_depth_warp_spans_minus_one_to_one() {
        let w = DepthWarp::new(0.1, 100.0);
        assert!((w.warp(0.0) + 1.0).abs() < 1e-6);
        assert!((w.warp(1.0) - 1.0).abs() < 1e-4);
        let w = DepthWarp::new(1e-4, 1e6);
        assert_eq!(w.warp(1.0), 1.0);
        assert!(w.warp(0.5) > -1.0 && w.warp(0.5) < 1.0);
    }
}
