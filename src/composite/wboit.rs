//! Weighted blended OIT's per-pixel logic (McGuire & Bavoil, "Weighted
//! Blended Order-Independent Transparency", JCGT 2(2), 2013, section 3 and
//! equations 6-10), shared by `cpu/wboit.rs` and mirrored operation for
//! operation in `gpu/shaders/wboit.wgsl`.
//!
//! One unordered pass accumulates, per pixel and per RGB channel `c`:
//! the weighted premultiplied colour `Σ w·C_c`, the weighted opacity
//! `Σ w·a_c` and the revealage `Π (1 - a_c)`; the resolve is
//! `colour_c = Σ w·C_c / Σ w·a_c · (1 - Π (1 - a_c))` in front of the base
//! (opaque surface or background) times the revealage (the paper's eq. 6,
//! per channel). A single fragment is therefore exact in every channel (the
//! weight cancels), and the coverage `1 - Π (1 - a_c)` is exact for any
//! input; what WBOIT approximates is only the colour of a pixel with
//! several layers (a weighted average instead of the ordered composite).
//!
//! Design rules:
//! 1. Per-channel opacity (coloured absorption) keeps three weighted
//!    opacity sums and a per-channel revealage; the depth weight
//!    `w = α · f(z)` uses one scalar opacity α, the mean of the fragment's
//!    three channel opacities ([`scalar_opacity`]; the paper's α, for
//!    fragments whose opacity is equal in every channel).
//! 2. `z` is the fragment's view-space distance along the view axis (scene
//!    units, positive), recovered exactly from its window depth `d` by
//!    inverting the camera's projection ([`view_distance`]): both back ends
//!    key fragments by the same `d`, so they weigh them alike.
//! 3. The division is guarded: where `Σ w·a_c = 0` the channel's
//!    translucent colour is 0. A fragment with colour but no absorption
//!    (pure emission) cannot be represented by WBOIT (its weight times
//!    opacity is 0, and so is its share of the average): such pixels are
//!    counted ([`Resolved::guarded`], `RenderStats::guarded_pixels`). The
//!    shading stage never makes one (its colour is radiance times opacity).
//! 4. Half precision (`:fp16`) rounds every accumulator to IEEE binary16
//!    after every addition and every revealage multiply, as a blending unit
//!    writing an `Rgba16Float` target does (toward zero, as lavapipe's:
//!    see [`round_half_toward_zero`]). Its known failures are counted,
//!    never clamped away: [`Resolved::saturated`] (an accumulator reached
//!    infinity, or the largest finite half, or NaN: the pixel then shows
//!    the base times the revealage, its translucent colour dropped) and
//!    [`Resolved::underflow`] (fragments carried weight but every `Σ w·a_c`
//!    rounded to 0: the pixel shows the same).

use super::operators::{finish, Accum};
use crate::fragment::Fragment;
#[cfg(target_arch = "x86_64")]
use crate::shading::simd::{Avx2, Sse2};
use crate::shading::simd::{Isa, Lanes, Scalar, Wide, F8};
use crate::strategy::WboitWeight;
use glam::Vec3;

/// The lower bound of the depth weights' clamp (McGuire & Bavoil, eqs. 7-10).
pub const WEIGHT_MIN: f32 = 1e-2;
/// The upper bound of the depth weights' clamp (eqs. 7-10).
pub const WEIGHT_MAX: f32 = 3e3;

/// The largest finite IEEE half: an fp16 accumulator at or above it has
/// overflowed (a blender that rounds toward zero, as lavapipe's, stops
/// there instead of reaching infinity).
pub const HALF_MAX: f32 = 65504.0;

/// The precision of the accumulators.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Precision {
    /// IEEE single, as an `Rgba32Float` target.
    F32,
    /// IEEE half, as an `Rgba16Float` target: every result rounded to
    /// binary16 toward zero ([`round_half_toward_zero`]).
    F16,
}

/// `x` rounded to IEEE binary16 toward zero (a finite value never becomes
/// infinite: past the largest finite half it stays there), widened back.
///
/// Vulkan leaves the rounding of a blended result into a 16-bit float
/// attachment undefined (nearest or toward zero). lavapipe, this project's
/// GPU, rounds toward zero: measured on the `deep` preset's 48 layers of
/// opacity 1/256, its revealage was 0.8203125, which 48 products rounded
/// toward zero give, where rounding to nearest gives 0.82763671875 (the
/// exact value is 0.82872). The CPU emulates the device it is checked
/// against; on a device that rounds to nearest, fp16 errors are smaller.
///
/// Computed on the `f32` bits, without a conversion: in half's normal
/// range (`2^-14 <= |x| < 2^16`) toward zero is clearing the 13 low
/// significand bits; below it, truncating to a multiple of half's
/// subnormal step `2^-24` (exact in `f32`: `|x| 2^24 < 2^10`); above, the
/// largest finite half; NaN goes through the `half` crate. (The two
/// thresholds are not the only ones that work: below `2^-13` half's step
/// is `2^-24` on both sides of `2^-14`, and from 65504 to 65536 clearing
/// the bits gives 65504 too.) A test holds
/// it to [`round_half_toward_zero_by_conversion`] bit for bit (it was 3x
/// slower, most of `wboit:fp16`'s time).
#[inline]
pub fn round_half_toward_zero(x: f32) -> f32 {
    /// Half's smallest normal, `2^-14`.
    const MIN_NORMAL: f32 = 1.0 / 16_384.0;
    /// Half's subnormal step, `2^-24`, and its inverse.
    const STEP: f32 = 1.0 / 16_777_216.0;
    const PER_STEP: f32 = 16_777_216.0;
    let a = x.abs();
    let r = if a < MIN_NORMAL {
        // A whole number below 2^10: the cast truncates it exactly.
        ((a * PER_STEP) as u32) as f32 * STEP
    } else if a < 65536.0 {
        f32::from_bits(a.to_bits() & !0x1fff)
    } else if a.is_finite() {
        HALF_MAX
    } else if a.is_nan() {
        return round_half_toward_zero_by_conversion(x);
    } else {
        a
    };
    r.copysign(x)
}

/// [`round_half_toward_zero`] through the `half` crate's conversions:
/// round to nearest, then one step toward zero where that grew the
/// magnitude. The definition the fast form is tested against, and its
/// path for NaN.
#[inline]
pub fn round_half_toward_zero_by_conversion(x: f32) -> f32 {
    let h = half::f16::from_f32(x);
    let back = h.to_f32();
    if back.abs() > x.abs() {
        // One step toward zero: the bit pattern's magnitude minus one
        // (to 65504 from infinity).
        half::f16::from_bits(h.to_bits() - 1).to_f32()
    } else {
        back
    }
}

impl Precision {
    /// `x` as the target stores it.
    #[inline]
    pub fn round(self, x: f32) -> f32 {
        match self {
            Precision::F32 => x,
            Precision::F16 => round_half_toward_zero(x),
        }
    }

    #[inline]
    fn round3(self, v: Vec3) -> Vec3 {
        Vec3::new(self.round(v.x), self.round(v.y), self.round(v.z))
    }

    /// The precision of `wboit[:fp16]`.
    pub fn of(fp16: bool) -> Precision {
        if fp16 {
            Precision::F16
        } else {
            Precision::F32
        }
    }
}

/// The view-space distance along the view axis (positive, scene units) of
/// window depth `d` in [0, 1], for glam's `perspective_rh` with near and
/// far planes `znear`, `zfar` (`scene::Camera::projection`). That matrix
/// maps a distance `Z` to `d = zfar (Z - znear) / (Z (zfar - znear))`;
/// this is its inverse (`d = 0` gives `znear`, `d = 1` gives `zfar`).
#[inline]
pub fn view_distance(d: f32, znear: f32, zfar: f32) -> f32 {
    (znear * zfar) / (zfar - d * (zfar - znear))
}

/// The scalar opacity α the weight uses: the mean of the three channels.
#[inline]
pub fn scalar_opacity(f: &Fragment) -> f32 {
    scalar_opacity_of(f.opacity)
}

/// [`scalar_opacity`] of a fragment of per-channel opacity `a`.
#[inline]
pub fn scalar_opacity_of(a: [f32; 3]) -> f32 {
    (a[0] + a[1] + a[2]) / 3.0
}

/// The depth factor `f` of the weight `w = α · f`, at view distance `z`
/// and window depth `d` (McGuire & Bavoil 2013, section 3.4). Powers are
/// written as products, in the same order as the WGSL, so that both back
/// ends round alike.
///
/// The paper's text was not found by our search; the constants were
/// checked against the statement of the paper and against
/// reference implementations that quote its equation numbers (Blender's
/// EEVEE, eqs. 7 and 8; tako's TRP shader library, eqs. 7-9; a GLSL
/// renderer's "weight function 10 in the paper"). One reference writes
/// eq. 9's numerator as 10 rather than 0.03, and one eq. 8's first term as
/// `(z/5)^3`; we follow the issue and the majority.
#[inline]
pub fn depth_factor(weight: WboitWeight, z: f32, d: f32) -> f32 {
    match weight {
        // Eq. 7: clamp(10 / (1e-5 + (|z|/5)^2 + (|z|/200)^6), 1e-2, 3e3).
        WboitWeight::Eq7 => {
            let a = z / 5.0;
            let b = z / 200.0;
            let b2 = b * b;
            (10.0 / (1e-5 + a * a + b2 * b2 * b2)).clamp(WEIGHT_MIN, WEIGHT_MAX)
        }
        // Eq. 8: clamp(10 / (1e-5 + (|z|/10)^3 + (|z|/200)^6), 1e-2, 3e3).
        WboitWeight::Eq8 => {
            let a = z / 10.0;
            let b = z / 200.0;
            let b2 = b * b;
            (10.0 / (1e-5 + a * a * a + b2 * b2 * b2)).clamp(WEIGHT_MIN, WEIGHT_MAX)
        }
        // Eq. 9: clamp(0.03 / (1e-5 + (|z|/200)^4), 1e-2, 3e3).
        WboitWeight::Eq9 => {
            let b = z / 200.0;
            let b2 = b * b;
            (0.03 / (1e-5 + b2 * b2)).clamp(WEIGHT_MIN, WEIGHT_MAX)
        }
        // Eq. 10: clamp(3e3 (1 - d)^3, 1e-2, 3e3), d the window depth.
        WboitWeight::Eq10 => {
            let e = 1.0 - d;
            (3e3 * (e * e * e)).clamp(WEIGHT_MIN, WEIGHT_MAX)
        }
        // Bavoil & Myers 2008's weighted average: no depth factor.
        WboitWeight::Const => 1.0,
    }
}

/// The weight `w = α · f(z, d)` of fragment `f` (its `depth` is the window
/// depth) for a camera with planes `znear`, `zfar`.
#[inline]
pub fn fragment_weight(weight: WboitWeight, f: &Fragment, znear: f32, zfar: f32) -> f32 {
    let z = view_distance(f.depth, znear, zfar);
    scalar_opacity(f) * depth_factor(weight, z, f.depth)
}

/// [`fragment_weight`] of eight fragments at once, in the registers of
/// `isa` (the baseline where this CPU does not run it), from their window
/// depths and their scalar opacities ([`scalar_opacity`]): lane `j` is
/// `fragment_weight(weight, f, znear, zfar)` bit for bit for a fragment
/// `f` of depth `depth[j]` and scalar opacity `alpha[j]` (the same IEEE
/// operations in the same order, lane by lane; tested on every
/// implementation). The CPU's accumulation (`cpu/wboit.rs`) weighs a
/// batch at a time so that the weight's divisions run eight lanes to an
/// instruction.
pub fn fragment_weights(
    isa: Isa,
    weight: WboitWeight,
    depth: &Lanes,
    alpha: &Lanes,
    znear: f32,
    zfar: f32,
) -> Lanes {
    let lanes = WeightLanes {
        weight,
        depth,
        alpha,
        znear,
        zfar,
    };
    match isa {
        #[cfg(target_arch = "x86_64")]
        Isa::Avx2 if Avx2::new().is_some() => {
            let w = Avx2::new().expect("checked");
            // SAFETY: the token proves that the CPU runs AVX2, all that
            // `weights_avx2`'s target feature requires; it touches no
            // memory but through its safe arguments.
            unsafe { weights_avx2(w, &lanes) }
        }
        #[cfg(target_arch = "x86_64")]
        Isa::Sse2 | Isa::Avx2 if Sse2::new().is_some() => {
            weights_wide(Sse2::new().expect("checked"), &lanes)
        }
        _ => weights_wide(Scalar, &lanes),
    }
}

/// The inputs of [`fragment_weights`].
struct WeightLanes<'a> {
    weight: WboitWeight,
    depth: &'a Lanes,
    alpha: &'a Lanes,
    znear: f32,
    zfar: f32,
}

/// [`weights_wide`] compiled for AVX2.
///
/// # Safety
/// None beyond the token's: it exists only where the CPU has AVX2.
#[cfg(target_arch = "x86_64")]
#[target_feature(enable = "avx2")]
unsafe fn weights_avx2(w: Avx2, lanes: &WeightLanes) -> Lanes {
    weights_wide(w, lanes)
}

/// [`fragment_weight`] over `w`'s lanes: [`view_distance`] and
/// [`depth_factor`] expanded operation for
/// operation (the comments give the scalar expressions).
#[inline(always)]
fn weights_wide<W: Wide>(w: W, l: &WeightLanes) -> Lanes {
    // No closures here: they would not be inlined into `weights_avx2`.
    let d = F8::load(w, l.depth);
    // view_distance: (znear * zfar) / (zfar - d * (zfar - znear)).
    let z = F8::splat(w, l.znear * l.zfar)
        / (F8::splat(w, l.zfar) - d * F8::splat(w, l.zfar - l.znear));
    let factor = match l.weight {
        WboitWeight::Eq7 => {
            let a = z / F8::splat(w, 5.0);
            let b = z / F8::splat(w, 200.0);
            let b2 = b * b;
            (F8::splat(w, 10.0) / (F8::splat(w, 1e-5) + a * a + b2 * b2 * b2))
                .clamp(WEIGHT_MIN, WEIGHT_MAX)
        }
        WboitWeight::Eq8 => {
            let a = z / F8::splat(w, 10.0);
            let b = z / F8::splat(w, 200.0);
            let b2 = b * b;
            (F8::splat(w, 10.0) / (F8::splat(w, 1e-5) + a * a * a + b2 * b2 * b2))
                .clamp(WEIGHT_MIN, WEIGHT_MAX)
        }
        WboitWeight::Eq9 => {
            let b = z / F8::splat(w, 200.0);
            let b2 = b * b;
            (F8::splat(w, 0.03) / (F8::splat(w, 1e-5) + b2 * b2)).clamp(WEIGHT_MIN, WEIGHT_MAX)
        }
        WboitWeight::Eq10 => {
            let e = F8::splat(w, 1.0) - d;
            (F8::splat(w, 3e3) * (e * e * e)).clamp(WEIGHT_MIN, WEIGHT_MAX)
        }
        WboitWeight::Const => F8::splat(w, 1.0),
    };
    (F8::load(w, l.alpha) * factor).store()
}

/// A pixel's accumulators. 40 bytes: the CPU keeps one per pixel of a
/// tile (`cpu/wboit.rs`), in f32 for both precisions (the fp16 values are
/// rounded to binary16 and stored widened).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct WboitAccum {
    /// `Σ w·C_c`, the weighted premultiplied colour.
    pub color: Vec3,
    /// `Σ w·a_c`, the weighted opacity.
    pub opacity: Vec3,
    /// `Π (1 - a_c)`, the revealage.
    pub revealage: Vec3,
    /// Fragments whose weighted opacity `w·a_c` was positive in some
    /// channel before accumulation (to tell underflow from nothing).
    pub weighted: u32,
}

impl WboitAccum {
    /// Nothing accumulated.
    pub const CLEAR: WboitAccum = WboitAccum {
        color: Vec3::ZERO,
        opacity: Vec3::ZERO,
        revealage: Vec3::ONE,
        weighted: 0,
    };

    /// Adds fragment `f` with weight `w`, rounding every sum and product as
    /// a target of precision `p` stores it (the blend
    /// `dst + src` for the sums, `dst · (1 - src)` for the revealage).
    #[inline]
    pub fn add(&mut self, f: &Fragment, w: f32, p: Precision) {
        let a = Vec3::from(f.opacity);
        self.add_parts(Vec3::from(f.color), a, Vec3::ONE - a, w, p);
    }

    /// [`add`](Self::add) of a fragment of colour `c` and opacity `a`,
    /// given `keep = 1 - a` (the same value, worked out once by a caller
    /// that adds many fragments of one colour and opacity).
    #[inline(always)]
    pub fn add_parts(&mut self, c: Vec3, a: Vec3, keep: Vec3, w: f32, p: Precision) {
        let (wc, wa) = (w * c, w * a);
        self.color = p.round3(self.color + wc);
        self.opacity = p.round3(self.opacity + wa);
        self.revealage = p.round3(self.revealage * keep);
        self.weighted += u32::from(wa.max_element() > 0.0);
    }

    /// The final pixel over `base` (premultiplied RGBA), and what went
    /// wrong on the way (precision `p` decides where saturation starts).
    pub fn resolve(&self, base: [f32; 4], p: Precision) -> Resolved {
        if *self == WboitAccum::CLEAR {
            // What the rest gives a pixel nothing reached (equal under
            // `==`, so a zero of either sign): no colour, revealage 1,
            // no flag. A shortcut: pixels of the background are most of
            // many frames, and this is a tenth of the work below.
            return Resolved {
                pixel: finish(Accum::CLEAR, base),
                saturated: false,
                underflow: false,
                guarded: false,
            };
        }
        self.resolve_full(base, p)
    }

    /// [`resolve`](Self::resolve) without its shortcut for a pixel
    /// nothing reached.
    fn resolve_full(&self, base: [f32; 4], p: Precision) -> Resolved {
        let limit = match p {
            Precision::F32 => f32::INFINITY,
            Precision::F16 => HALF_MAX,
        };
        let ok = |v: Vec3| v.is_finite() && v.abs().max_element() < limit;
        let saturated = !(ok(self.color) && ok(self.opacity) && self.revealage.is_finite());
        let underflow = self.weighted > 0 && self.opacity == Vec3::ZERO;
        let mut guarded = false;
        let mut color = Vec3::ZERO;
        if !saturated {
            for c in 0..3 {
                if self.opacity[c] > 0.0 {
                    color[c] = self.color[c] / self.opacity[c] * (1.0 - self.revealage[c]);
                } else {
                    guarded |= self.color[c] != 0.0;
                }
            }
        }
        // A NaN revealage (only from NaN input) hides the base rather than
        // propagating: the pixel stays finite, and is counted as saturated.
        let revealage = Vec3::select(self.revealage.is_nan_mask(), Vec3::ZERO, self.revealage);
        Resolved {
            pixel: finish(
                Accum {
                    color,
                    transmittance: revealage,
                },
                base,
            ),
            saturated,
            underflow,
            guarded,
        }
    }
}

/// A resolved pixel and its failure flags.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Resolved {
    /// Premultiplied RGBA.
    pub pixel: [f32; 4],
    /// An accumulator was infinite, NaN or (fp16) at the largest finite
    /// half: the translucent colour is dropped, the base shows through the
    /// revealage.
    pub saturated: bool,
    /// Fragments carried weight but every `Σ w·a_c` rounded to 0: the
    /// translucent colour is lost (the pixel shows base times revealage).
    pub underflow: bool,
    /// A channel had colour but no weighted opacity (the division's guard):
    /// its translucent colour is lost.
    pub guarded: bool,
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::shading::simd::WIDTH;

    /// Each equation's depth factor against the paper's formula in f64, at
    /// distances where every term shows (the `1e-5` near z = 0.3, the
    /// `(z/200)^6` term near z = 150, within the clamp) and where the clamp
    /// bites. f32 evaluation of a few operations: 1e-6 relative; a changed
    /// term moves the value by 2e-4 or more.
    #[test]
    fn depth_factors_are_the_papers_equations() {
        let clamp = |w: f64| w.clamp(WEIGHT_MIN as f64, WEIGHT_MAX as f64);
        let eq7 = |z: f64| clamp(10.0 / (1e-5 + (z / 5.0).powi(2) + (z / 200.0).powi(6)));
        let eq8 = |z: f64| clamp(10.0 / (1e-5 + (z / 10.0).powi(3) + (z / 200.0).powi(6)));
        let eq9 = |z: f64| clamp(0.03 / (1e-5 + (z / 200.0).powi(4)));
        let eq10 = |d: f64| clamp(3e3 * (1.0 - d).powi(3));
        let mut seen_inside = 0;
        for z in [0.3f32, 0.6, 2.0, 20.0, 45.0, 150.0, 400.0, 3000.0] {
            let d = z / 3000.0;
            for (w, want) in [
                (WboitWeight::Eq7, eq7(z as f64)),
                (WboitWeight::Eq8, eq8(z as f64)),
                (WboitWeight::Eq9, eq9(z as f64)),
                (WboitWeight::Eq10, eq10(d as f64)),
                (WboitWeight::Const, 1.0),
            ] {
                let got = depth_factor(w, z, d) as f64;
                assert!(
                    (got - want).abs() <= 1e-6 * want,
                    "{w:?} at z = {z}: {got} against {want}"
                );
                if want > WEIGHT_MIN as f64 && want < WEIGHT_MAX as f64 {
                    seen_inside += 1;
                }
            }
        }
        assert!(seen_inside > 20, "{seen_inside} values inside the clamp");
    }

    #[test]
    fn scalar_opacity_is_the_channel_mean() {
        let f = frag([0.0; 3], [0.3, 0.6, 0.9], 0.5);
        assert!((scalar_opacity(&f) - 0.6).abs() < 1e-7);
    }

    /// The lane-wise weights are `fragment_weight`'s bit for bit on every
    /// implementation, for every weight function: 4,000 depths spread over
    /// [0, 1] (dense near 1, where the view distance grows fastest), the
    /// edges (0, -0, 1, just below 1, past 1, NaN, infinity) and opacities
    /// from 0 to 1, NaN and negative included, under two cameras. Compared
    /// as bits, so a NaN must be the same NaN.
    #[test]
    fn lane_weights_are_fragment_weight_bit_for_bit() {
        let mut seed = 0x2545_f491_4f6c_dd1du64;
        let mut next = || {
            seed ^= seed << 13;
            seed ^= seed >> 7;
            seed ^= seed << 17;
            (seed >> 40) as f32 / (1u64 << 24) as f32
        };
        let mut depths = vec![
            0.0,
            -0.0,
            1.0,
            0.999_999_94,
            1.5,
            -0.25,
            f32::NAN,
            f32::INFINITY,
            1e-30,
        ];
        for _ in 0..2000 {
            depths.push(next());
            depths.push(1.0 - next() * next() * 1e-3);
        }
        let mut alphas = vec![0.0, 1.0, -0.5, f32::NAN, 1e-30];
        while alphas.len() < depths.len() {
            alphas.push(next());
        }
        let mut compared = 0;
        for isa in Isa::ALL.into_iter().filter(|i| i.available()) {
            for (znear, zfar) in [(0.1f32, 100.0f32), (0.01, 3000.0)] {
                for weight in WboitWeight::ALL {
                    for (d, a) in depths.chunks(WIDTH).zip(alphas.chunks(WIDTH)) {
                        let (mut dl, mut al) = ([0.0; WIDTH], [0.0; WIDTH]);
                        dl[..d.len()].copy_from_slice(d);
                        al[..a.len()].copy_from_slice(a);
                        let got = fragment_weights(isa, weight, &dl, &al, znear, zfar);
                        for j in 0..d.len() {
                            // A fragment whose scalar opacity is `al[j]`.
                            let f = frag([0.0; 3], [al[j]; 3], dl[j]);
                            let want = view_distance(f.depth, znear, zfar);
                            let want = al[j] * depth_factor(weight, want, f.depth);
                            assert_eq!(
                                got[j].to_bits(),
                                want.to_bits(),
                                "{} {weight:?} depth {} alpha {} ({znear}, {zfar}): {} against {}",
                                isa.name(),
                                dl[j],
                                al[j],
                                got[j],
                                want
                            );
                            compared += 1;
                        }
                    }
                }
            }
        }
        assert!(compared >= 2 * 5 * 4000, "compared {compared}");
    }

    fn frag(color: [f32; 3], opacity: [f32; 3], depth: f32) -> Fragment {
        Fragment {
            color,
            opacity,
            depth,
            prim: 0,
        }
    }

    #[test]
    fn the_weights_are_the_papers_at_hand_computed_points() {
        // Eq. 7 at z = 5: 10 / (1e-5 + 1 + 40^-6) = 9.99990...
        let w7 = depth_factor(WboitWeight::Eq7, 5.0, 0.5);
        assert!((w7 - 10.0 / (1.0 + 1e-5)).abs() < 1e-5, "{w7}");
        // Eq. 8 at z = 10: 10 / (1e-5 + 1 + 20^-6) = 9.99990...
        let w8 = depth_factor(WboitWeight::Eq8, 10.0, 0.5);
        assert!((w8 - 10.0 / (1.0 + 1e-5)).abs() < 1e-5, "{w8}");
        // Eq. 9 at z = 200: 0.03 / (1 + 1e-5), above the lower clamp.
        let w9 = depth_factor(WboitWeight::Eq9, 200.0, 0.5);
        assert!((w9 - 0.03 / (1.0 + 1e-5)).abs() < 1e-7, "{w9}");
        // Eq. 10 at d = 0.5: 3e3 / 8 = 375.
        assert_eq!(depth_factor(WboitWeight::Eq10, 1.0, 0.5), 375.0);
        // Both clamps: near the eye every weight but eq. 10 and const is 3e3,
        // far away every one is 1e-2.
        for w in [WboitWeight::Eq7, WboitWeight::Eq8, WboitWeight::Eq9] {
            assert_eq!(depth_factor(w, 1e-3, 0.0), WEIGHT_MAX, "{w:?}");
            assert_eq!(depth_factor(w, 1e4, 1.0), WEIGHT_MIN, "{w:?}");
        }
        assert_eq!(depth_factor(WboitWeight::Eq10, 0.0, 0.0), WEIGHT_MAX);
        assert_eq!(depth_factor(WboitWeight::Eq10, 0.0, 1.0), WEIGHT_MIN);
        assert_eq!(depth_factor(WboitWeight::Const, 3.0, 0.2), 1.0);
        // Eqs. 7-9 decrease with distance.
        for w in [WboitWeight::Eq7, WboitWeight::Eq8, WboitWeight::Eq9] {
            let f: Vec<f32> = [0.5, 2.0, 8.0, 50.0, 300.0]
                .iter()
                .map(|&z| depth_factor(w, z, 0.0))
                .collect();
            assert!(f.windows(2).all(|p| p[1] <= p[0]), "{w:?}: {f:?}");
        }
    }

    #[test]
    fn view_distance_inverts_the_cameras_projection() {
        let (n, f) = (0.1f32, 100.0f32);
        let proj = glam::Mat4::perspective_rh(1.0, 1.0, n, f);
        for z in [0.1f32, 0.5, 1.0, 3.7, 20.0, 99.0] {
            let clip = proj * glam::Vec4::new(0.0, 0.0, -z, 1.0);
            let d = clip.z / clip.w;
            let back = view_distance(d, n, f);
            // f32 depth near the far plane has ~1e-7 of 1 resolution, which
            // is 1e-7 * f / n relative in Z there: 1e-4 covers it (measured
            // worst 2.6e-6 at z = 99).
            assert!((back - z).abs() <= 1e-4 * z, "{z}: {back}");
        }
        assert_eq!(view_distance(0.0, n, f), n);
        // At d = 1, `zfar - (zfar - znear)` cancels: 100.0015 measured.
        assert!((view_distance(1.0, n, f) - f).abs() <= 1e-4 * f);
    }

    #[test]
    fn one_fragment_is_exact_per_channel_and_the_weight_cancels() {
        let f = frag([0.3, 0.1, 0.05], [0.6, 0.2, 0.1], 0.4);
        let base = [0.2, 0.4, 0.6, 1.0];
        let exact = finish(super::super::under(Accum::CLEAR, &f), base);
        for w in [1e-2f32, 1.0, 2999.0] {
            let mut a = WboitAccum::CLEAR;
            a.add(&f, w, Precision::F32);
            let r = a.resolve(base, Precision::F32);
            for (c, (got, want)) in r.pixel.iter().zip(exact).enumerate() {
                // a few f32 roundings of values below 1: 4 ulps of 1.
                assert!((got - want).abs() <= 4.0 * f32::EPSILON, "{w} {c}: {r:?}");
            }
            assert!(!r.saturated && !r.underflow && !r.guarded);
        }
    }

    /// The shortcut for a pixel nothing reached gives what the full
    /// resolve gives, bit for bit and flag for flag: for the clear
    /// accumulator and ones equal to it under `==` (negative zeros), over
    /// bases with negative zeros, NaN and infinities; and accumulators
    /// one step away from clear take the full path.
    #[test]
    fn the_shortcut_for_untouched_pixels_is_the_full_resolve() {
        let z = -0.0f32;
        let near = [
            WboitAccum::CLEAR,
            WboitAccum {
                color: Vec3::new(z, 0.0, z),
                opacity: Vec3::new(0.0, z, z),
                ..WboitAccum::CLEAR
            },
            WboitAccum {
                color: Vec3::new(f32::from_bits(1), 0.0, 0.0),
                ..WboitAccum::CLEAR
            },
            WboitAccum {
                revealage: Vec3::new(1.0, 1.0f32.next_down(), 1.0),
                ..WboitAccum::CLEAR
            },
            WboitAccum {
                weighted: 1,
                ..WboitAccum::CLEAR
            },
        ];
        let bases = [
            [0.25, 0.5, 0.75, 1.0],
            [z, z, z, z],
            [f32::NAN, 0.0, f32::INFINITY, 0.5],
            [-1.0, f32::NEG_INFINITY, 3.0, f32::NAN],
        ];
        let bits = |r: Resolved| {
            (
                r.pixel.map(f32::to_bits),
                r.saturated,
                r.underflow,
                r.guarded,
            )
        };
        for a in &near {
            for base in bases {
                for p in [Precision::F32, Precision::F16] {
                    assert_eq!(
                        bits(a.resolve(base, p)),
                        bits(a.resolve_full(base, p)),
                        "{a:?} over {base:?}"
                    );
                }
            }
        }
        // The last three are not clear: they differ from the base or in a flag.
        let base = [0.25, 0.5, 0.75, 1.0];
        assert!(near[2].resolve(base, Precision::F32).guarded);
        assert_ne!(near[3].resolve(base, Precision::F32).pixel, base);
        assert!(near[4].resolve(base, Precision::F32).underflow);
    }

    #[test]
    fn nothing_accumulated_is_the_base_bit_for_bit() {
        let base = [0.25, 0.5, 0.75, 1.0];
        for p in [Precision::F32, Precision::F16] {
            let r = WboitAccum::CLEAR.resolve(base, p);
            assert_eq!(r.pixel, finish(Accum::CLEAR, base));
            assert!(!r.saturated && !r.underflow && !r.guarded);
        }
    }

    #[test]
    fn pure_emission_cannot_be_represented_and_is_counted() {
        // Colour with no absorption in red: WBOIT's average weighs colour
        // by opacity, so red's emission has no weight and is lost; the
        // guard keeps the pixel finite and says so.
        let f = frag([0.5, 0.2, 0.0], [0.0, 0.4, 0.4], 0.3);
        let mut a = WboitAccum::CLEAR;
        a.add(&f, 1.0, Precision::F32);
        let r = a.resolve([0.0, 0.0, 0.0, 0.0], Precision::F32);
        assert!(r.guarded);
        assert_eq!(r.pixel[0], 0.0, "the red emission is lost: {r:?}");
        assert!((r.pixel[1] - 0.2).abs() < 1e-6, "{r:?}");
        assert!(r.pixel.iter().all(|v| v.is_finite()));
    }

    #[test]
    fn half_precision_rounds_after_every_operation_and_reports_overflow() {
        let f = frag([0.9, 0.9, 0.9], [0.9, 0.9, 0.9], 0.01);
        let mut a = WboitAccum::CLEAR;
        // 3e3 * 0.9 = 2700 per fragment: the 25th addition passes 65504.
        for i in 0..30 {
            a.add(&f, 2700.0, Precision::F16);
            for v in [a.color, a.opacity, a.revealage] {
                for x in v.to_array() {
                    assert_eq!(Precision::F16.round(x).to_bits(), x.to_bits(), "{i}");
                }
            }
        }
        // Rounded toward zero, the sum stops at the largest finite half.
        assert_eq!(a.opacity.x, HALF_MAX);
        let base = [0.2, 0.3, 0.4, 1.0];
        let r = a.resolve(base, Precision::F16);
        assert!(r.saturated);
        // The base through the revealage (0.1^30 underflows to 0 in half).
        assert_eq!(r.pixel, [0.0, 0.0, 0.0, 1.0]);
        // The same in f32 does not overflow.
        let mut b = WboitAccum::CLEAR;
        for _ in 0..30 {
            b.add(&f, 2700.0, Precision::F32);
        }
        assert!(!b.resolve(base, Precision::F32).saturated);
    }

    /// The bit form is the conversion form bit for bit: every 4,099th
    /// `f32` bit pattern (a million, both signs, NaN payloads included),
    /// and 64 patterns either side of every half (its `f32` image: where
    /// rounding changes) and of the limits 2^-24, 2^-14, 65504, 65520,
    /// 65536 and infinity.
    #[test]
    fn half_rounding_on_the_bits_is_the_conversion() {
        let check = |bits: u32| {
            let x = f32::from_bits(bits);
            let (got, want) = (
                round_half_toward_zero(x),
                round_half_toward_zero_by_conversion(x),
            );
            assert_eq!(
                got.to_bits(),
                want.to_bits(),
                "{x:e} ({bits:#010x}): {got:e} against {want:e}"
            );
        };
        let mut n = 0u64;
        for bits in (0..=u32::MAX).step_by(4099) {
            check(bits);
            n += 1;
        }
        let mut centres: Vec<u32> = (0..=u16::MAX)
            .map(|h| half::f16::from_bits(h).to_f32().to_bits())
            .collect();
        for x in [
            2f32.powi(-24),
            2f32.powi(-14),
            65504.0,
            65520.0,
            65536.0,
            f32::INFINITY,
        ] {
            centres.push(x.to_bits());
            centres.push((-x).to_bits());
        }
        for c in centres {
            for d in 0..=128u32 {
                check(c.wrapping_add(d).wrapping_sub(64));
                n += 1;
            }
        }
        assert!(n > 9_000_000, "{n}");
    }

    #[test]
    fn half_rounding_is_toward_zero() {
        let one_plus = 1.0 + 2f32.powi(-10); // the half after 1
        assert_eq!(round_half_toward_zero(1.0 + 0.9 * 2f32.powi(-10)), 1.0);
        assert_eq!(round_half_toward_zero(one_plus), one_plus);
        assert_eq!(round_half_toward_zero(-(1.0 + 0.9 * 2f32.powi(-10))), -1.0);
        assert_eq!(round_half_toward_zero(1e6), HALF_MAX);
        assert_eq!(round_half_toward_zero(f32::INFINITY), f32::INFINITY);
        assert!(round_half_toward_zero(f32::NAN).is_nan());
        assert_eq!(round_half_toward_zero(1e-8), 0.0);
        // The deep preset's measured revealage (see the doc).
        let mut r = 1.0f32;
        for _ in 0..48 {
            r = round_half_toward_zero(r * (1.0 - 0.003_906_25));
        }
        assert_eq!(r, 0.820_312_5);
    }

    #[test]
    fn half_precision_underflow_is_reported() {
        // w = 1e-2 * 1e-3, times a = 1e-3: 1e-8, below half's smallest
        // subnormal (6e-8): rounds to 0.
        let f = frag([1e-3, 1e-3, 1e-3], [1e-3, 1e-3, 1e-3], 0.99);
        let mut a = WboitAccum::CLEAR;
        a.add(&f, 1e-5, Precision::F16);
        let r = a.resolve([0.0, 0.0, 1.0, 1.0], Precision::F16);
        assert!(r.underflow && !r.saturated, "{r:?}");
        let mut b = WboitAccum::CLEAR;
        b.add(&f, 1e-5, Precision::F32);
        assert!(!b.resolve([0.0, 0.0, 1.0, 1.0], Precision::F32).underflow);
    }

    #[test]
    fn a_fragment_of_no_opacity_carries_no_weight_and_is_no_underflow() {
        let mut a = WboitAccum::CLEAR;
        a.add(&frag([0.0; 3], [0.0; 3], 0.5), 0.0, Precision::F16);
        let r = a.resolve([0.1, 0.2, 0.3, 1.0], Precision::F16);
        assert!(!r.underflow && !r.saturated && !r.guarded);
        assert_eq!(r.pixel, [0.1, 0.2, 0.3, 1.0]);
    }

    #[test]
    fn the_accumulator_is_the_forty_bytes_the_storage_formula_counts() {
        assert_eq!(std::mem::size_of::<WboitAccum>(), 40);
    }
}
