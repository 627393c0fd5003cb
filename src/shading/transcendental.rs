//! `log2`, `exp2`, `pow` and `exp` for the fragment stage, written in
//! `f32` additions, multiplications, divisions, comparisons and bit
//! operations alone, twice: once for one value (the reference fragment
//! stage, the lights of Gouraud vertices) and once over eight lanes of any
//! [`Wide`] implementation (the lane-wise stage, [`super::lanes`]). The two
//! forms perform the same operations in the same order, so they agree bit
//! for bit on every input and every instruction set (tested below); that
//! is what keeps the lane-wise fragment stage equal to the reference. The
//! C library's `powf` and `expf` cannot be called eight lanes at a time,
//! and calling them lane by lane (with the lobes around them) was a fifth
//! of a lit frame's instructions.
//!
//! # Accuracy (tested below against `f64`)
//! - [`log2`]: `x = 2^e m` with `m` in `[sqrt(1/2), sqrt(2))`;
//!   `log2 m = 2/ln 2 atanh(t)`, `t = (m - 1)/(m + 1)`, `|t| <= 0.1716`,
//!   summed to `t^9` (the first term left out is below `2^-27` of the
//!   sum). Absolute error at most `2^-23 max(1, |log2 x|)`.
//! - [`exp2`]: `2^t = 2^r 2^f`, `r` the nearest integer, `|f| <= 1/2`;
//!   `2^f` is its Taylor series in `f ln 2` to degree 7 (the remainder is
//!   below `2^-27`). Relative error at most `2^-22`. Results below
//!   `2^-126` (`t < -126`) are 0: an absolute error below `2^-126`;
//!   `t >= 128` gives infinity.
//! - [`pow`]`(x, y) = exp2(y log2 x)`: the error of `log2` is multiplied
//!   by `y`, so the relative error is at most `2^-22 + 2^-22 |y log2 x|`
//!   (the size of the exponent: 2^-22 where the result is near 1,
//!   `3 * 10^-5` where it is near the smallest normal `f32`). Against
//!   the C library's correctly rounded `powf` this is the difference the
//!   rendered pixels see (each BRDF is held to its formula in `f64` with
//!   the C library's functions by `illumination`'s
//!   `every_model_is_its_formula_in_f64`; the README gives the largest
//!   pixel difference measured on the presets).
//! - [`exp`]`(x) = exp2(x log2 e)`: relative error at most
//!   `2^-22 + 2^-24 |x log2 e|`.
//!
//! Special values: `pow(x, 0) = pow(1, y) = 1` (NaN included, as C's
//! `powf`); `pow(0, y)` is 0 for `y > 0` and infinity for `y < 0`;
//! `pow(x, y)` is NaN for `x < 0` (C's `powf` gives `±|x|^y` where `y`
//! is a whole number: the fragment stage takes powers of clamped cosines
//! only). Subnormal `x` are scaled into the normal range first, so
//! `log2` is accurate there too.

use super::simd::{Wide, F8};

/// `2 / (k ln 2)` for `k = 1, 3, 5, 7, 9`: `log2 m = sum t^k 2/(k ln 2)`.
const LOG2_SERIES: [f32; 5] = {
    let c = 2.0 / std::f64::consts::LN_2;
    [
        c as f32,
        (c / 3.0) as f32,
        (c / 5.0) as f32,
        (c / 7.0) as f32,
        (c / 9.0) as f32,
    ]
};

/// `ln(2)^k / k!` for `k = 1..=7`: `2^f = sum (f ln 2)^k / k!`.
const EXP2_SERIES: [f32; 7] = {
    let l = std::f64::consts::LN_2;
    let l2 = l * l;
    let l3 = l2 * l;
    let l4 = l3 * l;
    let l5 = l4 * l;
    let l6 = l5 * l;
    let l7 = l6 * l;
    [
        l as f32,
        (l2 / 2.0) as f32,
        (l3 / 6.0) as f32,
        (l4 / 24.0) as f32,
        (l5 / 120.0) as f32,
        (l6 / 720.0) as f32,
        (l7 / 5040.0) as f32,
    ]
};

/// `1.5 * 2^23`: `(t + MAGIC) - MAGIC` is `t` rounded to the nearest
/// integer (ties to even) for `|t| < 2^22`.
const MAGIC: f32 = 12_582_912.0;

/// `2^23`, which lifts a subnormal into the normal range.
const SUBNORMAL_SCALE: f32 = 8_388_608.0;

/// `log2(x)` (accuracy: the module's documentation).
#[inline]
pub fn log2(x: f32) -> f32 {
    let sub = x < f32::MIN_POSITIVE;
    let xs = if sub { x * SUBNORMAL_SCALE } else { x };
    let bias = if sub { 150.0 } else { 127.0 };
    let mut e = (xs.to_bits() >> 23) as f32 - bias;
    let mut m = f32::from_bits(xs.to_bits() & 0x007f_ffff | 0x3f80_0000);
    let big = m > std::f32::consts::SQRT_2;
    m = if big { m * 0.5 } else { m };
    e = if big { e + 1.0 } else { e };
    let t = (m - 1.0) / (m + 1.0);
    let t2 = t * t;
    let [c1, c3, c5, c7, c9] = LOG2_SERIES;
    let p = t * (c1 + t2 * (c3 + t2 * (c5 + t2 * (c7 + t2 * c9))));
    let l = e + p;
    // Special values, in this order: 0, then infinity, then NaN and
    // negative numbers.
    let l = if x == 0.0 { f32::NEG_INFINITY } else { l };
    let l = if x == f32::INFINITY { f32::INFINITY } else { l };
    if x.is_nan() || x < 0.0 {
        f32::NAN
    } else {
        l
    }
}

/// `2^t` (accuracy: the module's documentation).
#[inline]
pub fn exp2(t: f32) -> f32 {
    let tc = t.clamp(-127.0, 128.0);
    let r = (tc + MAGIC) - MAGIC;
    let f = tc - r;
    let [c1, c2, c3, c4, c5, c6, c7] = EXP2_SERIES;
    let p = 1.0 + f * (c1 + f * (c2 + f * (c3 + f * (c4 + f * (c5 + f * (c6 + f * c7))))));
    // r is in [-127, 128]: 2^127 at most, and a factor 2 for r = 128.
    let n = r.min(127.0);
    let scale = f32::from_bits(((n as i32).wrapping_add(127) as u32) << 23);
    let extra = if r > 127.0 { 2.0 } else { 1.0 };
    let v = p * scale * extra;
    let v = if t < -126.0 { 0.0 } else { v };
    if t >= 128.0 {
        f32::INFINITY
    } else {
        v
    }
}

/// `x^y` (accuracy and special values: the module's documentation).
#[inline]
pub fn pow(x: f32, y: f32) -> f32 {
    let v = exp2(y * log2(x));
    if y == 0.0 || x == 1.0 {
        1.0
    } else {
        v
    }
}

/// `e^x` (accuracy: the module's documentation).
#[inline]
pub fn exp(x: f32) -> f32 {
    exp2(x * std::f32::consts::LOG2_E)
}

/// Each constant in every lane (a loop, not a closure: a closure is not
/// always inlined, and out of line it is not compiled for the caller's
/// instruction set).
#[inline(always)]
fn splat_all<W: Wide, const N: usize>(w: W, c: [f32; N]) -> [F8<W>; N] {
    let mut out = [F8::splat(w, 0.0); N];
    for (o, &c) in out.iter_mut().zip(&c) {
        *o = F8::splat(w, c);
    }
    out
}

/// [`log2`] per lane: the same operations in the same order.
#[inline(always)]
pub fn log2_wide<W: Wide>(x: F8<W>) -> F8<W> {
    let w = x.token();
    let sub = x.lt(F8::splat(w, f32::MIN_POSITIVE));
    let xs = sub.select(x * F8::splat(w, SUBNORMAL_SCALE), x);
    let bias = sub.select(F8::splat(w, 150.0), F8::splat(w, 127.0));
    let e = xs.exponent() - bias;
    let m = xs.mantissa();
    let big = m.gt(F8::splat(w, std::f32::consts::SQRT_2));
    let m = big.select(m * F8::splat(w, 0.5), m);
    let e = big.select(e + F8::splat(w, 1.0), e);
    let t = (m - F8::splat(w, 1.0)) / (m + F8::splat(w, 1.0));
    let t2 = t * t;
    let [c1, c3, c5, c7, c9] = splat_all(w, LOG2_SERIES);
    let p = t * (c1 + t2 * (c3 + t2 * (c5 + t2 * (c7 + t2 * c9))));
    let l = e + p;
    let zero = x.le(F8::splat(w, 0.0)) & x.ge(F8::splat(w, 0.0));
    let l = zero.select(F8::splat(w, f32::NEG_INFINITY), l);
    let inf = x.ge(F8::splat(w, f32::INFINITY));
    let l = inf.select(F8::splat(w, f32::INFINITY), l);
    // NaN (`!(x <= x)`) or negative.
    let bad = !x.le(x) | x.lt(F8::splat(w, 0.0));
    bad.select(F8::splat(w, f32::NAN), l)
}

/// [`exp2`] per lane: the same operations in the same order.
#[inline(always)]
pub fn exp2_wide<W: Wide>(t: F8<W>) -> F8<W> {
    let w = t.token();
    let tc = t.clamp(-127.0, 128.0);
    let r = (tc + F8::splat(w, MAGIC)) - F8::splat(w, MAGIC);
    let f = tc - r;
    let [c1, c2, c3, c4, c5, c6, c7] = splat_all(w, EXP2_SERIES);
    let p = F8::splat(w, 1.0)
        + f * (c1 + f * (c2 + f * (c3 + f * (c4 + f * (c5 + f * (c6 + f * c7))))));
    let n = r.min(F8::splat(w, 127.0));
    let scale = n.pow2i();
    let extra = r
        .gt(F8::splat(w, 127.0))
        .select(F8::splat(w, 2.0), F8::splat(w, 1.0));
    let v = p * scale * extra;
    let v = t.lt(F8::splat(w, -126.0)).select(F8::splat(w, 0.0), v);
    t.ge(F8::splat(w, 128.0))
        .select(F8::splat(w, f32::INFINITY), v)
}

/// [`pow`] per lane: the same operations in the same order.
#[inline(always)]
pub fn pow_wide<W: Wide>(x: F8<W>, y: F8<W>) -> F8<W> {
    let w = x.token();
    let v = exp2_wide(y * log2_wide(x));
    let y0 = y.le(F8::splat(w, 0.0)) & y.ge(F8::splat(w, 0.0));
    let x1 = x.le(F8::splat(w, 1.0)) & x.ge(F8::splat(w, 1.0));
    (y0 | x1).select(F8::splat(w, 1.0), v)
}

/// [`exp`] per lane: the same operations in the same order.
#[inline(always)]
pub fn exp_wide<W: Wide>(x: F8<W>) -> F8<W> {
    let w = x.token();
    exp2_wide(x * F8::splat(w, std::f32::consts::LOG2_E))
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::shading::simd::{Isa, Lanes, Scalar, WIDTH};

    /// Runs `f` on `xs` (and `ys`) eight at a time on every instruction
    /// set this CPU has, and each time checks that every lane is the
    /// one-value form's result bit for bit.
    fn same_as_scalar(
        name: &str,
        xs: &[f32],
        ys: &[f32],
        one: fn(f32, f32) -> f32,
        lanes: &dyn Fn(Isa, Lanes, Lanes) -> Lanes,
    ) -> usize {
        let mut checked = 0;
        for isa in Isa::ALL.into_iter().filter(|i| i.available()) {
            for (cx, cy) in xs.chunks(WIDTH).zip(ys.chunks(WIDTH)) {
                let (mut a, mut b) = ([1.0; WIDTH], [1.0; WIDTH]);
                a[..cx.len()].copy_from_slice(cx);
                b[..cy.len()].copy_from_slice(cy);
                let got = lanes(isa, a, b);
                for i in 0..cx.len() {
                    let want = one(a[i], b[i]);
                    assert_eq!(
                        got[i].to_bits(),
                        want.to_bits(),
                        "{name} on {}: {:e}, {:e}: {:e} against {:e}",
                        isa.name(),
                        a[i],
                        b[i],
                        got[i],
                        want
                    );
                    checked += 1;
                }
            }
        }
        checked
    }

    fn lanes_of(op: &'static str) -> impl Fn(Isa, Lanes, Lanes) -> Lanes {
        fn go<W: Wide>(w: W, op: &str, a: Lanes, b: Lanes) -> Lanes {
            let (x, y) = (F8::load(w, &a), F8::load(w, &b));
            match op {
                "log2" => log2_wide(x),
                "exp2" => exp2_wide(x),
                "pow" => pow_wide(x, y),
                "exp" => exp_wide(x),
                _ => unreachable!("no such operation {op}"),
            }
            .store()
        }
        move |isa, a, b| match isa {
            #[cfg(target_arch = "x86_64")]
            Isa::Avx2 => go(
                crate::shading::simd::Avx2::new().expect("available"),
                op,
                a,
                b,
            ),
            #[cfg(target_arch = "x86_64")]
            Isa::Sse2 => go(
                crate::shading::simd::Sse2::new().expect("available"),
                op,
                a,
                b,
            ),
            _ => go(Scalar, op, a, b),
        }
    }

    /// A deterministic spread of inputs: edge values, then `n` values
    /// from `lo` to `hi` with a random part (xorshift).
    fn spread(lo: f64, hi: f64, n: usize, seed: u64, log: bool) -> Vec<f32> {
        let mut s = seed;
        let mut v: Vec<f32> = Vec::with_capacity(n);
        for i in 0..n {
            s ^= s << 13;
            s ^= s >> 7;
            s ^= s << 17;
            let u = (i as f64 + (s >> 11) as f64 / (1u64 << 53) as f64) / n as f64;
            v.push(if log {
                (lo.ln() + u * (hi.ln() - lo.ln())).exp() as f32
            } else {
                (lo + u * (hi - lo)) as f32
            });
        }
        v
    }

    const EDGE: [f32; 16] = [
        0.0,
        -0.0,
        1.0,
        -1.0,
        0.5,
        2.0,
        f32::NAN,
        f32::INFINITY,
        f32::NEG_INFINITY,
        f32::MIN_POSITIVE,
        1e-40,
        f32::MAX,
        0.999_999_9,
        1.000_000_1,
        127.9,
        -126.1,
    ];

    /// Both forms agree bit for bit on every instruction set: edge values
    /// crossed with edge values, and 40,000 ordinary inputs per function.
    #[test]
    fn the_lanes_are_the_one_value_form_bit_for_bit() {
        let mut xs: Vec<f32> = EDGE.iter().flat_map(|&a| EDGE.map(|_| a)).collect();
        let mut ys: Vec<f32> = EDGE.iter().flat_map(|_| EDGE).collect();
        xs.extend(spread(1e-45, 1e30, 40_000, 1, true));
        ys.extend(spread(-300.0, 300.0, 40_000, 2, false));
        let mut checked = 0;
        checked += same_as_scalar("log2", &xs, &ys, |x, _| log2(x), &lanes_of("log2"));
        checked += same_as_scalar("pow", &xs, &ys, pow, &lanes_of("pow"));
        checked += same_as_scalar("exp2", &ys, &xs, |t, _| exp2(t), &lanes_of("exp2"));
        checked += same_as_scalar("exp", &ys, &xs, |t, _| exp(t), &lanes_of("exp"));
        assert!(checked >= 4 * 40_256, "{checked}");
    }

    /// Relative error of `got` against `want`, or the absolute error
    /// where `want` is below the smallest normal `f32`.
    fn error(got: f32, want: f64) -> f64 {
        let (g, w) = (got as f64, want);
        if w.abs() < f32::MIN_POSITIVE as f64 {
            (g - w).abs()
        } else {
            ((g - w) / w).abs()
        }
    }

    #[test]
    fn log2_is_within_its_bound() {
        let mut worst = 0.0f64;
        for x in spread(1e-45, 3e38, 200_000, 3, true)
            .into_iter()
            .chain(spread(0.5, 2.0, 100_000, 4, false))
        {
            let want = (x as f64).log2();
            let err = (log2(x) as f64 - want).abs() / want.abs().max(1.0);
            // The bound of the module's documentation: 2^-23.
            assert!(
                err <= 2f64.powi(-23),
                "log2({x:e}) = {} against {want}",
                log2(x)
            );
            worst = worst.max(err);
        }
        // The bound is not loose by more than a factor of 8 (an
        // approximation far better than stated would mean the test does
        // not measure what it says).
        assert!(worst > 2f64.powi(-26), "{worst:e}");
    }

    #[test]
    fn exp2_and_exp_are_within_their_bounds() {
        for t in spread(-140.0, 130.0, 300_000, 5, false)
            .into_iter()
            .chain(spread(-1.0, 1.0, 100_000, 6, false))
        {
            let want = (t as f64).exp2();
            let got = exp2(t);
            if t < -126.0 {
                assert_eq!(got, 0.0, "exp2({t}) flushes to 0");
            } else if want >= f32::MAX as f64 {
                assert_eq!(got, f32::INFINITY, "exp2({t})");
            } else {
                // 2^-22 relative (the module's documentation).
                assert!(
                    error(got, want) <= 2f64.powi(-22),
                    "exp2({t}) = {got:e} against {want:e}"
                );
            }
            let x = t * 0.69;
            let want = (x as f64).exp();
            let bound =
                2f64.powi(-22) + 2f64.powi(-24) * (x as f64 * std::f64::consts::LOG2_E).abs();
            if (x * std::f32::consts::LOG2_E) >= -126.0 && want < f32::MAX as f64 {
                assert!(
                    error(exp(x), want) <= bound,
                    "exp({x}) = {:e} against {want:e}",
                    exp(x)
                );
            }
        }
    }

    /// `pow` over the cosines and exponents the BRDFs take (and beyond):
    /// within `2^-22 (1 + |y log2 x|)` of the exact power.
    #[test]
    fn pow_is_within_its_bound() {
        let mut worst_near_one = 0.0f64;
        let xs = spread(1e-40, 4.0, 20_000, 7, true);
        for y in [
            0.25f32, 0.5, 1.0, 2.0, 5.0, 8.0, 32.0, 100.0, 1000.0, 1e4, -1.0, -3.5,
        ] {
            for &x in &xs {
                let want = (x as f64).powf(y as f64);
                let t = y as f64 * (x as f64).log2();
                let got = pow(x, y);
                if t < -126.0 {
                    assert_eq!(got, 0.0, "pow({x:e}, {y}) flushes to 0");
                    continue;
                }
                if want >= f32::MAX as f64 {
                    continue;
                }
                let bound = 2f64.powi(-22) * (1.0 + t.abs());
                let err = error(got, want);
                assert!(
                    err <= bound,
                    "pow({x:e}, {y}) = {got:e} against {want:e}: {err:e} > {bound:e}"
                );
                if t.abs() < 1.0 {
                    worst_near_one = worst_near_one.max(err);
                }
            }
        }
        // Near 1 the error is a few units in the last place.
        assert!(worst_near_one <= 2f64.powi(-22), "{worst_near_one:e}");
    }

    #[test]
    fn special_values_are_the_c_librarys() {
        for y in [0.0f32, -0.0] {
            for x in [0.0f32, 1.0, 5.0, f32::INFINITY, f32::NAN, -2.0] {
                assert_eq!(pow(x, y), 1.0, "pow({x}, {y})");
            }
        }
        for y in [f32::NAN, f32::INFINITY, 3.0, -3.0] {
            assert_eq!(pow(1.0, y), 1.0, "pow(1, {y})");
        }
        assert_eq!(pow(0.0, 2.5), 0.0);
        assert_eq!(pow(0.0, -2.5), f32::INFINITY);
        assert_eq!(pow(f32::INFINITY, 2.0), f32::INFINITY);
        assert_eq!(pow(f32::INFINITY, -2.0), 0.0);
        assert!(pow(-0.5, 2.0).is_nan() && pow(f32::NAN, 2.0).is_nan());
        assert_eq!(
            pow(2.0, 3.0),
            8.0,
            "exact where the power is a small power of 2"
        );
        assert_eq!(pow(0.25, 0.5), 0.5);
        assert_eq!(log2(1.0), 0.0);
        assert_eq!(log2(0.0), f32::NEG_INFINITY);
        assert_eq!(log2(f32::INFINITY), f32::INFINITY);
        assert!(log2(-1.0).is_nan() && log2(f32::NAN).is_nan());
        assert_eq!(exp2(0.0), 1.0);
        assert_eq!(exp2(10.0), 1024.0);
        assert_eq!(exp2(-126.0), f32::MIN_POSITIVE);
        assert_eq!(exp2(f32::NEG_INFINITY), 0.0);
        assert_eq!(exp2(f32::INFINITY), f32::INFINITY);
        assert!(exp2(f32::NAN).is_nan() && exp(f32::NAN).is_nan());
        assert_eq!(exp(0.0), 1.0);
        assert_eq!(exp(f32::NEG_INFINITY), 0.0);
    }
}
