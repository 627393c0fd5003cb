//! Eight `f32` lanes in SIMD registers, for the lane-wise fragment stage
//! ([`super::lanes`], `cpu::shade::shade_lanes`), with one implementation
//! per instruction set and the choice made at run time ([`Isa`]).
//!
//! The lane-wise code is written once, generic over [`Wide`], and
//! compiled once per implementation: [`Scalar`] (plain loops over
//! `[f32; 8]`, any target), [`Sse2`] (two 4-lane registers: every x86-64
//! CPU) and [`Avx2`] (one 8-lane register, where the CPU has AVX2). The
//! compiler does not vectorise the loops of the scalar form reliably once
//! they are inlined into a large function (its arrays become separate
//! scalars), which is why the registers are named here explicitly.
//!
//! Every operation is the IEEE operation the scalar fragment stage
//! performs, correctly rounded the same way on every implementation (add,
//! subtract, multiply, divide, square root), or a comparison or a bitwise
//! selection; [`Wide::max`] and [`Wide::clamp`] reproduce Rust's
//! `f32::max` and `f32::clamp` as compiled for x86-64, signed zeros and
//! NaN included. Rust never fuses a multiply and an add on its own, so
//! enabling AVX2 cannot change a rounding. The results are therefore the
//! same bit for bit on every implementation, and the same as the scalar
//! fragment stage's (`tests/shading.rs`, and the unit tests below, which
//! hold each implementation to [`Scalar`] on edge values).
//!
//! The [`Avx2`] token can only be made where the CPU has AVX2
//! ([`Avx2::new`] detects it), so its safe methods never run an AVX2
//! instruction on a CPU without one: that is the soundness argument of
//! every `unsafe` block in this file.

/// Lanes per value.
pub const WIDTH: usize = 8;

/// One `f32` per lane, in memory.
pub type Lanes = [f32; WIDTH];

/// The instruction set the lane-wise code runs on, chosen at run time.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash)]
pub enum Isa {
    /// Plain loops over arrays (any target; what the compiler makes of
    /// them).
    Scalar,
    /// Two SSE2 registers of four lanes (every x86-64 CPU).
    Sse2,
    /// One AVX2 register of eight lanes (x86-64 with AVX2, detected).
    Avx2,
}

impl Isa {
    /// Every choice, narrowest first.
    pub const ALL: [Isa; 3] = [Isa::Scalar, Isa::Sse2, Isa::Avx2];

    /// The widest choice this CPU runs, detected once per process.
    /// `OIT_SIMD=scalar`, `sse2` or `avx2` in the environment caps it (to
    /// compare them, or to rule the wider ones out); a name that is not
    /// one of these is ignored.
    pub fn detected() -> Isa {
        static DETECTED: std::sync::OnceLock<Isa> = std::sync::OnceLock::new();
        *DETECTED.get_or_init(|| {
            let cap = match std::env::var("OIT_SIMD").as_deref() {
                Ok("scalar") => Isa::Scalar,
                Ok("sse2") => Isa::Sse2,
                _ => Isa::Avx2,
            };
            Isa::ALL
                .into_iter()
                .rev()
                .find(|isa| isa.available() && *isa as u8 <= cap as u8)
                .unwrap_or(Isa::Scalar)
        })
    }

    /// Whether this CPU runs code compiled for `self` (std caches the
    /// detection: an atomic load).
    #[inline]
    pub fn available(self) -> bool {
        match self {
            Isa::Scalar => true,
            Isa::Sse2 => cfg!(target_arch = "x86_64"),
            Isa::Avx2 => Avx2::new().is_some(),
        }
    }

    /// Its name in reports.
    pub fn name(self) -> &'static str {
        match self {
            Isa::Scalar => "scalar",
            Isa::Sse2 => "sse2",
            Isa::Avx2 => "avx2",
        }
    }

    /// Whether [`Isa::detected`] is AVX2 and the CPU runs it: where a
    /// function compiled with `#[target_feature(enable = "avx2")]` may be
    /// called. Such a twin of plain loops (`cpu::spans`) computes the
    /// same values: Rust neither fuses nor reassociates floating-point
    /// operations, so enabling AVX2 changes only which instructions carry
    /// out the same operations.
    #[inline]
    pub fn avx2() -> bool {
        Isa::detected() == Isa::Avx2 && Isa::Avx2.available()
    }
}

/// Eight lanes of `f32` and of conditions in one instruction set's
/// registers: the operations the lane-wise fragment stage uses. `Self` is
/// a token (a zero-sized value) that proves the instruction set runs.
pub trait Wide: Copy + std::fmt::Debug {
    /// Eight `f32`.
    type F: Copy + std::fmt::Debug;
    /// Eight conditions: every bit of a lane set where true.
    type M: Copy + std::fmt::Debug;
    /// `x` in every lane.
    fn splat(self, x: f32) -> Self::F;
    /// From memory.
    fn load(self, a: &Lanes) -> Self::F;
    /// To memory.
    fn store(self, v: Self::F) -> Lanes;
    /// `a + b`.
    fn add(self, a: Self::F, b: Self::F) -> Self::F;
    /// `a - b`.
    fn sub(self, a: Self::F, b: Self::F) -> Self::F;
    /// `a * b`.
    fn mul(self, a: Self::F, b: Self::F) -> Self::F;
    /// `a / b`.
    fn div(self, a: Self::F, b: Self::F) -> Self::F;
    /// `a.sqrt()`.
    fn sqrt(self, a: Self::F) -> Self::F;
    /// `a.max(b)` as Rust compiles it for x86-64: `b` where `a` is NaN,
    /// else `b` where `b > a`, else `a` (so `a` when they are equal,
    /// whatever the signs of zero).
    fn max(self, a: Self::F, b: Self::F) -> Self::F;
    /// `a < b` (false where either is NaN).
    fn lt(self, a: Self::F, b: Self::F) -> Self::M;
    /// `a <= b` (false where either is NaN).
    fn le(self, a: Self::F, b: Self::F) -> Self::M;
    /// `a > b` (false where either is NaN).
    fn gt(self, a: Self::F, b: Self::F) -> Self::M;
    /// `a >= b` (false where either is NaN).
    fn ge(self, a: Self::F, b: Self::F) -> Self::M;
    /// Both.
    fn and(self, a: Self::M, b: Self::M) -> Self::M;
    /// Either.
    fn or(self, a: Self::M, b: Self::M) -> Self::M;
    /// Not.
    fn not(self, a: Self::M) -> Self::M;
    /// Per lane `if m { a } else { b }`, bit for bit.
    fn select(self, m: Self::M, a: Self::F, b: Self::F) -> Self::F;
    /// Bit `i` set where lane `i` is true.
    fn bits(self, m: Self::M) -> u32;
    /// The first `n` lanes true.
    fn first(self, n: usize) -> Self::M;
    /// The bits of `a` shifted right by 23, as `f32`: the biased exponent
    /// field (0 to 255) where `a`'s sign bit is clear (256 more where it
    /// is set). Exact: the value is an integer below 2^9.
    fn exponent(self, a: Self::F) -> Self::F;
    /// `a`'s significand field under the exponent of 1.0: in `[1, 2)`.
    fn mantissa(self, a: Self::F) -> Self::F;
    /// `2^n` for a whole `n` in `[-126, 127]`, built from its bits (the
    /// biased exponent `n + 127` shifted into place): exact. Other `n`
    /// give bits that are unspecified but the same on every
    /// implementation for whole `n` in `[-2^31, 2^31)`.
    fn pow2i(self, n: Self::F) -> Self::F;
    /// `(e as f64 * s) as f32` per lane: an `i32` converted to `f64`
    /// (exactly), multiplied by `s` (rounded to `f64`), then rounded to
    /// `f32` (nearest, ties to even; NaN scales are not used): `ScreenTri::weights`' arithmetic
    /// on an edge value that fits in `i32`.
    fn scale_i32(self, e: &[i32; WIDTH], s: f64) -> Self::F;

    /// `a.min(b)` as Rust compiles it for x86-64 (the mirror of
    /// [`Wide::max`]): `b` where `a` is NaN, else `b` where `b < a`, else
    /// `a`.
    #[inline(always)]
    fn min(self, a: Self::F, b: Self::F) -> Self::F {
        // `!(a <= a)` is `a` is NaN.
        let pick_b = self.or(self.not(self.le(a, a)), self.lt(b, a));
        self.select(pick_b, b, a)
    }

    /// `x.clamp(lo, hi)` as `f32::clamp` computes it (`lo` where `x < lo`,
    /// then `hi` where `x > hi`; NaN stays NaN).
    #[inline(always)]
    fn clamp(self, x: Self::F, lo: f32, hi: f32) -> Self::F {
        let (lo, hi) = (self.splat(lo), self.splat(hi));
        let x = self.select(self.lt(x, lo), lo, x);
        self.select(self.gt(x, hi), hi, x)
    }
}

/// Plain loops over `[f32; 8]`: any target.
#[derive(Clone, Copy, Debug, Default)]
pub struct Scalar;

/// Per lane `f(i)`.
#[inline(always)]
fn each<T: Copy + Default>(mut f: impl FnMut(usize) -> T) -> [T; WIDTH] {
    let mut out = [T::default(); WIDTH];
    for (i, o) in out.iter_mut().enumerate() {
        *o = f(i);
    }
    out
}

/// A condition as a lane mask.
#[inline(always)]
fn mask(c: bool) -> u32 {
    0u32.wrapping_sub(c as u32)
}

impl Wide for Scalar {
    type F = Lanes;
    type M = [u32; WIDTH];
    #[inline(always)]
    fn splat(self, x: f32) -> Lanes {
        [x; WIDTH]
    }
    #[inline(always)]
    fn load(self, a: &Lanes) -> Lanes {
        *a
    }
    #[inline(always)]
    fn store(self, v: Lanes) -> Lanes {
        v
    }
    #[inline(always)]
    fn add(self, a: Lanes, b: Lanes) -> Lanes {
        each(|i| a[i] + b[i])
    }
    #[inline(always)]
    fn sub(self, a: Lanes, b: Lanes) -> Lanes {
        each(|i| a[i] - b[i])
    }
    #[inline(always)]
    fn mul(self, a: Lanes, b: Lanes) -> Lanes {
        each(|i| a[i] * b[i])
    }
    #[inline(always)]
    fn div(self, a: Lanes, b: Lanes) -> Lanes {
        each(|i| a[i] / b[i])
    }
    #[inline(always)]
    fn sqrt(self, a: Lanes) -> Lanes {
        each(|i| a[i].sqrt())
    }
    #[inline(always)]
    fn max(self, a: Lanes, b: Lanes) -> Lanes {
        each(|i| {
            if a[i].is_nan() || b[i] > a[i] {
                b[i]
            } else {
                a[i]
            }
        })
    }
    #[inline(always)]
    fn lt(self, a: Lanes, b: Lanes) -> [u32; WIDTH] {
        each(|i| mask(a[i] < b[i]))
    }
    #[inline(always)]
    fn le(self, a: Lanes, b: Lanes) -> [u32; WIDTH] {
        each(|i| mask(a[i] <= b[i]))
    }
    #[inline(always)]
    fn gt(self, a: Lanes, b: Lanes) -> [u32; WIDTH] {
        each(|i| mask(a[i] > b[i]))
    }
    #[inline(always)]
    fn ge(self, a: Lanes, b: Lanes) -> [u32; WIDTH] {
        each(|i| mask(a[i] >= b[i]))
    }
    #[inline(always)]
    fn and(self, a: [u32; WIDTH], b: [u32; WIDTH]) -> [u32; WIDTH] {
        each(|i| a[i] & b[i])
    }
    #[inline(always)]
    fn or(self, a: [u32; WIDTH], b: [u32; WIDTH]) -> [u32; WIDTH] {
        each(|i| a[i] | b[i])
    }
    #[inline(always)]
    fn not(self, a: [u32; WIDTH]) -> [u32; WIDTH] {
        each(|i| !a[i])
    }
    #[inline(always)]
    fn select(self, m: [u32; WIDTH], a: Lanes, b: Lanes) -> Lanes {
        each(|i| f32::from_bits((a[i].to_bits() & m[i]) | (b[i].to_bits() & !m[i])))
    }
    #[inline(always)]
    fn bits(self, m: [u32; WIDTH]) -> u32 {
        (0..WIDTH).fold(0, |b, i| b | ((m[i] & 1) << i))
    }
    #[inline(always)]
    fn first(self, n: usize) -> [u32; WIDTH] {
        each(|i| mask(i < n))
    }
    #[inline(always)]
    fn exponent(self, a: Lanes) -> Lanes {
        each(|i| (a[i].to_bits() >> 23) as f32)
    }
    #[inline(always)]
    fn mantissa(self, a: Lanes) -> Lanes {
        each(|i| f32::from_bits(a[i].to_bits() & 0x007f_ffff | 0x3f80_0000))
    }
    #[inline(always)]
    fn pow2i(self, n: Lanes) -> Lanes {
        // `as i32` truncates as `cvttps2dq` does for whole n in range
        // (outside it both give unspecified but finite-width bits; the
        // callers never pass such n).
        each(|i| f32::from_bits(((n[i] as i32).wrapping_add(127) as u32) << 23))
    }
    #[inline(always)]
    fn scale_i32(self, e: &[i32; WIDTH], s: f64) -> Lanes {
        each(|i| (f64::from(e[i]) * s) as f32)
    }
}

#[cfg(target_arch = "x86_64")]
pub use x86::{Avx2, Sse2};

/// Stand-ins where there is no x86-64: never made ([`Isa::available`]
/// says so), so their methods never run.
#[cfg(not(target_arch = "x86_64"))]
mod elsewhere {
    /// No SSE2 off x86-64.
    #[derive(Clone, Copy, Debug)]
    pub enum Sse2 {}
    /// No AVX2 off x86-64.
    #[derive(Clone, Copy, Debug)]
    pub enum Avx2 {}
    impl Sse2 {
        /// Never: this target has no SSE2.
        pub fn new() -> Option<Sse2> {
            None
        }
    }
    impl Avx2 {
        /// Never: this target has no AVX2.
        pub fn new() -> Option<Avx2> {
            None
        }
    }
}
#[cfg(not(target_arch = "x86_64"))]
pub use elsewhere::{Avx2, Sse2};

#[cfg(target_arch = "x86_64")]
mod x86 {
    use super::{Lanes, Wide, WIDTH};
    use std::arch::x86_64::*;

    /// Two SSE2 registers (lanes 0-3, 4-7): every x86-64 CPU has SSE2, so
    /// these intrinsics always run.
    #[derive(Clone, Copy, Debug, Default)]
    pub struct Sse2(());

    impl Sse2 {
        /// The token (every x86-64 CPU runs SSE2).
        pub fn new() -> Option<Sse2> {
            Some(Sse2(()))
        }
    }

    /// Applies an SSE2 intrinsic to both halves.
    macro_rules! halves {
        ($f:ident, $a:expr, $b:expr) => {{
            let (a, b) = ($a, $b);
            // SAFETY: SSE2 is part of the x86-64 baseline.
            unsafe { [$f(a[0], b[0]), $f(a[1], b[1])] }
        }};
    }

    impl Wide for Sse2 {
        type F = [__m128; 2];
        type M = [__m128; 2];
        #[inline(always)]
        fn splat(self, x: f32) -> Self::F {
            // SAFETY: SSE2 is part of the x86-64 baseline.
            unsafe { [_mm_set1_ps(x); 2] }
        }
        #[inline(always)]
        fn load(self, a: &Lanes) -> Self::F {
            // SAFETY: SSE2 is baseline; the unaligned loads read 4 + 4 of
            // the array's 8 floats.
            unsafe { [_mm_loadu_ps(a.as_ptr()), _mm_loadu_ps(a.as_ptr().add(4))] }
        }
        #[inline(always)]
        fn store(self, v: Self::F) -> Lanes {
            let mut out = [0.0; WIDTH];
            // SAFETY: SSE2 is baseline; the unaligned stores write 4 + 4
            // of the array's 8 floats.
            unsafe {
                _mm_storeu_ps(out.as_mut_ptr(), v[0]);
                _mm_storeu_ps(out.as_mut_ptr().add(4), v[1]);
            }
            out
        }
        #[inline(always)]
        fn add(self, a: Self::F, b: Self::F) -> Self::F {
            halves!(_mm_add_ps, a, b)
        }
        #[inline(always)]
        fn sub(self, a: Self::F, b: Self::F) -> Self::F {
            halves!(_mm_sub_ps, a, b)
        }
        #[inline(always)]
        fn mul(self, a: Self::F, b: Self::F) -> Self::F {
            halves!(_mm_mul_ps, a, b)
        }
        #[inline(always)]
        fn div(self, a: Self::F, b: Self::F) -> Self::F {
            halves!(_mm_div_ps, a, b)
        }
        #[inline(always)]
        fn sqrt(self, a: Self::F) -> Self::F {
            // SAFETY: SSE2 is part of the x86-64 baseline.
            unsafe { [_mm_sqrt_ps(a[0]), _mm_sqrt_ps(a[1])] }
        }
        #[inline(always)]
        fn max(self, a: Self::F, b: Self::F) -> Self::F {
            // maxps(b, a) is `b > a ? b : a` (its second operand where
            // they are equal or either is NaN); then b where a is NaN.
            let m = halves!(_mm_max_ps, b, a);
            let nan = halves!(_mm_cmpunord_ps, a, a);
            self.select(nan, b, m)
        }
        #[inline(always)]
        fn lt(self, a: Self::F, b: Self::F) -> Self::M {
            halves!(_mm_cmplt_ps, a, b)
        }
        #[inline(always)]
        fn le(self, a: Self::F, b: Self::F) -> Self::M {
            halves!(_mm_cmple_ps, a, b)
        }
        #[inline(always)]
        fn gt(self, a: Self::F, b: Self::F) -> Self::M {
            halves!(_mm_cmpgt_ps, a, b)
        }
        #[inline(always)]
        fn ge(self, a: Self::F, b: Self::F) -> Self::M {
            halves!(_mm_cmpge_ps, a, b)
        }
        #[inline(always)]
        fn and(self, a: Self::M, b: Self::M) -> Self::M {
            halves!(_mm_and_ps, a, b)
        }
        #[inline(always)]
        fn or(self, a: Self::M, b: Self::M) -> Self::M {
            halves!(_mm_or_ps, a, b)
        }
        #[inline(always)]
        fn not(self, a: Self::M) -> Self::M {
            // SAFETY: SSE2 is part of the x86-64 baseline.
            let ones = unsafe { _mm_castsi128_ps(_mm_set1_epi32(-1)) };
            halves!(_mm_xor_ps, a, [ones; 2])
        }
        #[inline(always)]
        fn select(self, m: Self::M, a: Self::F, b: Self::F) -> Self::F {
            // (a & m) | (b & !m): `andnot(m, b)` is `!m & b`.
            let on = halves!(_mm_and_ps, m, a);
            let off = halves!(_mm_andnot_ps, m, b);
            halves!(_mm_or_ps, on, off)
        }
        #[inline(always)]
        fn bits(self, m: Self::M) -> u32 {
            // SAFETY: SSE2 is part of the x86-64 baseline.
            unsafe { (_mm_movemask_ps(m[0]) | (_mm_movemask_ps(m[1]) << 4)) as u32 }
        }
        #[inline(always)]
        fn first(self, n: usize) -> Self::M {
            let idx = self.load(&[0.0, 1.0, 2.0, 3.0, 4.0, 5.0, 6.0, 7.0]);
            self.lt(idx, self.splat(n.min(WIDTH) as f32))
        }
        #[inline(always)]
        fn exponent(self, a: Self::F) -> Self::F {
            // SAFETY: SSE2 is part of the x86-64 baseline.
            a.map(|h| unsafe { _mm_cvtepi32_ps(_mm_srli_epi32::<23>(_mm_castps_si128(h))) })
        }
        #[inline(always)]
        fn mantissa(self, a: Self::F) -> Self::F {
            // SAFETY: SSE2 is part of the x86-64 baseline.
            a.map(|h| unsafe {
                let bits = _mm_and_si128(_mm_castps_si128(h), _mm_set1_epi32(0x007f_ffff));
                _mm_castsi128_ps(_mm_or_si128(bits, _mm_set1_epi32(0x3f80_0000)))
            })
        }
        #[inline(always)]
        fn pow2i(self, n: Self::F) -> Self::F {
            // SAFETY: SSE2 is part of the x86-64 baseline.
            n.map(|h| unsafe {
                let e = _mm_add_epi32(_mm_cvttps_epi32(h), _mm_set1_epi32(127));
                _mm_castsi128_ps(_mm_slli_epi32::<23>(e))
            })
        }
        #[inline(always)]
        fn scale_i32(self, e: &[i32; WIDTH], s: f64) -> Self::F {
            // SAFETY: SSE2 is baseline; the unaligned loads read 4 + 4 of
            // the array's 8 integers. `cvtpd2ps` rounds as MXCSR says,
            // which Rust leaves at its default, nearest even (`as f32`).
            unsafe {
                let s = _mm_set1_pd(s);
                let p = e.as_ptr().cast::<__m128i>();
                [_mm_loadu_si128(p), _mm_loadu_si128(p.add(1))].map(|v| {
                    let lo = _mm_cvtpd_ps(_mm_mul_pd(_mm_cvtepi32_pd(v), s));
                    let hi = _mm_cvtepi32_pd(_mm_shuffle_epi32::<0b1110>(v));
                    _mm_movelh_ps(lo, _mm_cvtpd_ps(_mm_mul_pd(hi, s)))
                })
            }
        }
    }

    /// One AVX2 register. Made only by [`Avx2::new`], where the CPU has
    /// AVX2: its methods' intrinsics therefore always run. They are
    /// inlined into functions compiled with `#[target_feature(enable =
    /// "avx2")]` (`cpu::shade`), where they become single instructions.
    #[derive(Clone, Copy, Debug)]
    pub struct Avx2(());

    impl Avx2 {
        /// The token, where this CPU has AVX2 (std's run-time detection).
        #[inline]
        pub fn new() -> Option<Avx2> {
            std::arch::is_x86_feature_detected!("avx2").then_some(Avx2(()))
        }
    }

    /// Applies an AVX intrinsic.
    macro_rules! avx {
        ($e:expr) => {
            // SAFETY: an `Avx2` token exists only where the CPU has AVX2
            // (`Avx2::new`), which includes AVX.
            unsafe { $e }
        };
    }

    impl Wide for Avx2 {
        type F = __m256;
        type M = __m256;
        #[inline(always)]
        fn splat(self, x: f32) -> __m256 {
            avx!(_mm256_set1_ps(x))
        }
        #[inline(always)]
        fn load(self, a: &Lanes) -> __m256 {
            // (The unaligned load reads the array's 8 floats.)
            avx!(_mm256_loadu_ps(a.as_ptr()))
        }
        #[inline(always)]
        fn store(self, v: __m256) -> Lanes {
            let mut out = [0.0; WIDTH];
            // (The unaligned store writes the array's 8 floats.)
            avx!(_mm256_storeu_ps(out.as_mut_ptr(), v));
            out
        }
        #[inline(always)]
        fn add(self, a: __m256, b: __m256) -> __m256 {
            avx!(_mm256_add_ps(a, b))
        }
        #[inline(always)]
        fn sub(self, a: __m256, b: __m256) -> __m256 {
            avx!(_mm256_sub_ps(a, b))
        }
        #[inline(always)]
        fn mul(self, a: __m256, b: __m256) -> __m256 {
            avx!(_mm256_mul_ps(a, b))
        }
        #[inline(always)]
        fn div(self, a: __m256, b: __m256) -> __m256 {
            avx!(_mm256_div_ps(a, b))
        }
        #[inline(always)]
        fn sqrt(self, a: __m256) -> __m256 {
            avx!(_mm256_sqrt_ps(a))
        }
        #[inline(always)]
        fn max(self, a: __m256, b: __m256) -> __m256 {
            // As `Sse2::max`.
            let m = avx!(_mm256_max_ps(b, a));
            let nan = avx!(_mm256_cmp_ps::<_CMP_UNORD_Q>(a, a));
            self.select(nan, b, m)
        }
        #[inline(always)]
        fn lt(self, a: __m256, b: __m256) -> __m256 {
            avx!(_mm256_cmp_ps::<_CMP_LT_OQ>(a, b))
        }
        #[inline(always)]
        fn le(self, a: __m256, b: __m256) -> __m256 {
            avx!(_mm256_cmp_ps::<_CMP_LE_OQ>(a, b))
        }
        #[inline(always)]
        fn gt(self, a: __m256, b: __m256) -> __m256 {
            avx!(_mm256_cmp_ps::<_CMP_GT_OQ>(a, b))
        }
        #[inline(always)]
        fn ge(self, a: __m256, b: __m256) -> __m256 {
            avx!(_mm256_cmp_ps::<_CMP_GE_OQ>(a, b))
        }
        #[inline(always)]
        fn and(self, a: __m256, b: __m256) -> __m256 {
            avx!(_mm256_and_ps(a, b))
        }
        #[inline(always)]
        fn or(self, a: __m256, b: __m256) -> __m256 {
            avx!(_mm256_or_ps(a, b))
        }
        #[inline(always)]
        fn not(self, a: __m256) -> __m256 {
            let ones = avx!(_mm256_castsi256_ps(_mm256_set1_epi32(-1)));
            avx!(_mm256_xor_ps(a, ones))
        }
        #[inline(always)]
        fn select(self, m: __m256, a: __m256, b: __m256) -> __m256 {
            // blendv takes its second operand where the mask's sign bit is
            // set; masks here are all ones or all zeros per lane.
            avx!(_mm256_blendv_ps(b, a, m))
        }
        #[inline(always)]
        fn bits(self, m: __m256) -> u32 {
            avx!(_mm256_movemask_ps(m)) as u32
        }
        #[inline(always)]
        fn first(self, n: usize) -> __m256 {
            let idx = self.load(&[0.0, 1.0, 2.0, 3.0, 4.0, 5.0, 6.0, 7.0]);
            self.lt(idx, self.splat(n.min(WIDTH) as f32))
        }
        #[inline(always)]
        fn exponent(self, a: __m256) -> __m256 {
            avx!(_mm256_cvtepi32_ps(_mm256_srli_epi32::<23>(
                _mm256_castps_si256(a)
            )))
        }
        #[inline(always)]
        fn mantissa(self, a: __m256) -> __m256 {
            let bits = avx!(_mm256_and_si256(
                _mm256_castps_si256(a),
                _mm256_set1_epi32(0x007f_ffff)
            ));
            avx!(_mm256_castsi256_ps(_mm256_or_si256(
                bits,
                _mm256_set1_epi32(0x3f80_0000)
            )))
        }
        #[inline(always)]
        fn pow2i(self, n: __m256) -> __m256 {
            let e = avx!(_mm256_add_epi32(
                _mm256_cvttps_epi32(n),
                _mm256_set1_epi32(127)
            ));
            avx!(_mm256_castsi256_ps(_mm256_slli_epi32::<23>(e)))
        }
        #[inline(always)]
        fn scale_i32(self, e: &[i32; WIDTH], s: f64) -> __m256 {
            // (The unaligned loads read 4 + 4 of the array's 8 integers;
            // the rounding is `Sse2::scale_i32`'s.)
            let p = e.as_ptr().cast::<__m128i>();
            let (lo, hi) = avx!((_mm_loadu_si128(p), _mm_loadu_si128(p.add(1))));
            let s = avx!(_mm256_set1_pd(s));
            let half = |v| avx!(_mm256_cvtpd_ps(_mm256_mul_pd(_mm256_cvtepi32_pd(v), s)));
            avx!(_mm256_set_m128(half(hi), half(lo)))
        }
    }
}

/// Eight `f32` lanes of one implementation, with the arithmetic
/// operators (each lane the `f32` operation).
#[derive(Clone, Copy, Debug)]
pub struct F8<W: Wide> {
    w: W,
    v: W::F,
}

/// Eight conditions of one implementation.
#[derive(Clone, Copy, Debug)]
pub struct M8<W: Wide> {
    w: W,
    v: W::M,
}

impl<W: Wide> F8<W> {
    /// `x` in every lane.
    #[inline(always)]
    pub fn splat(w: W, x: f32) -> Self {
        F8 { w, v: w.splat(x) }
    }
    /// From memory.
    #[inline(always)]
    pub fn load(w: W, a: &Lanes) -> Self {
        F8 { w, v: w.load(a) }
    }
    /// To memory.
    #[inline(always)]
    pub fn store(self) -> Lanes {
        self.w.store(self.v)
    }
    /// Per lane [`Wide::scale_i32`].
    #[inline(always)]
    pub fn scale_i32(w: W, e: &[i32; WIDTH], s: f64) -> Self {
        F8 {
            w,
            v: w.scale_i32(e, s),
        }
    }
    /// The implementation's token.
    #[inline(always)]
    pub fn token(self) -> W {
        self.w
    }
    /// Per lane `f32::sqrt`.
    #[inline(always)]
    pub fn sqrt(self) -> Self {
        F8 {
            w: self.w,
            v: self.w.sqrt(self.v),
        }
    }
    /// Per lane `f32::max` ([`Wide::max`]).
    #[inline(always)]
    pub fn max(self, o: Self) -> Self {
        F8 {
            w: self.w,
            v: self.w.max(self.v, o.v),
        }
    }
    /// Per lane `f32::min` ([`Wide::min`]).
    #[inline(always)]
    pub fn min(self, o: Self) -> Self {
        F8 {
            w: self.w,
            v: self.w.min(self.v, o.v),
        }
    }
    /// Per lane [`Wide::exponent`].
    #[inline(always)]
    pub fn exponent(self) -> Self {
        F8 {
            w: self.w,
            v: self.w.exponent(self.v),
        }
    }
    /// Per lane [`Wide::mantissa`].
    #[inline(always)]
    pub fn mantissa(self) -> Self {
        F8 {
            w: self.w,
            v: self.w.mantissa(self.v),
        }
    }
    /// Per lane [`Wide::pow2i`].
    #[inline(always)]
    pub fn pow2i(self) -> Self {
        F8 {
            w: self.w,
            v: self.w.pow2i(self.v),
        }
    }
    /// Per lane `f32::clamp(lo, hi)`.
    #[inline(always)]
    pub fn clamp(self, lo: f32, hi: f32) -> Self {
        F8 {
            w: self.w,
            v: self.w.clamp(self.v, lo, hi),
        }
    }
    /// Per lane `<`.
    #[inline(always)]
    pub fn lt(self, o: Self) -> M8<W> {
        M8 {
            w: self.w,
            v: self.w.lt(self.v, o.v),
        }
    }
    /// Per lane `<=`.
    #[inline(always)]
    pub fn le(self, o: Self) -> M8<W> {
        M8 {
            w: self.w,
            v: self.w.le(self.v, o.v),
        }
    }
    /// Per lane `>`.
    #[inline(always)]
    pub fn gt(self, o: Self) -> M8<W> {
        M8 {
            w: self.w,
            v: self.w.gt(self.v, o.v),
        }
    }
    /// Per lane `>=`.
    #[inline(always)]
    pub fn ge(self, o: Self) -> M8<W> {
        M8 {
            w: self.w,
            v: self.w.ge(self.v, o.v),
        }
    }
}

/// The four arithmetic operators, lane by lane.
macro_rules! operator {
    ($trait:ident, $f:ident) => {
        impl<W: Wide> std::ops::$trait for F8<W> {
            type Output = F8<W>;
            #[inline(always)]
            fn $f(self, o: F8<W>) -> F8<W> {
                F8 {
                    w: self.w,
                    v: self.w.$f(self.v, o.v),
                }
            }
        }
    };
}
operator!(Add, add);
operator!(Sub, sub);
operator!(Mul, mul);
operator!(Div, div);

impl<W: Wide> M8<W> {
    /// The first `n` lanes true.
    #[inline(always)]
    pub fn first(w: W, n: usize) -> Self {
        M8 { w, v: w.first(n) }
    }
    /// Whether any lane is true.
    #[inline(always)]
    pub fn any(self) -> bool {
        self.w.bits(self.v) != 0
    }
    /// Bit `i` set where lane `i` is true.
    #[inline(always)]
    pub fn bits(self) -> u32 {
        self.w.bits(self.v)
    }
    /// Per lane `if self { a } else { b }`, bit for bit.
    #[inline(always)]
    pub fn select(self, a: F8<W>, b: F8<W>) -> F8<W> {
        F8 {
            w: self.w,
            v: self.w.select(self.v, a.v, b.v),
        }
    }
}

impl<W: Wide> std::ops::BitAnd for M8<W> {
    type Output = M8<W>;
    #[inline(always)]
    fn bitand(self, o: M8<W>) -> M8<W> {
        M8 {
            w: self.w,
            v: self.w.and(self.v, o.v),
        }
    }
}

impl<W: Wide> std::ops::BitOr for M8<W> {
    type Output = M8<W>;
    #[inline(always)]
    fn bitor(self, o: M8<W>) -> M8<W> {
        M8 {
            w: self.w,
            v: self.w.or(self.v, o.v),
        }
    }
}

impl<W: Wide> std::ops::Not for M8<W> {
    type Output = M8<W>;
    #[inline(always)]
    fn not(self) -> M8<W> {
        M8 {
            w: self.w,
            v: self.w.not(self.v),
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Edge values: signed zeros, NaN, infinities, subnormals, ordinary
    /// numbers of both signs.
    const EDGE: [f32; 12] = [
        0.0,
        -0.0,
        f32::NAN,
        f32::INFINITY,
        f32::NEG_INFINITY,
        1e-40,
        -1e-40,
        1.0,
        -1.0,
        0.3,
        -2.5,
        3.4e38,
    ];

    /// Every pair of edge values, eight at a time.
    fn pairs() -> Vec<(Lanes, Lanes)> {
        let all: Vec<(f32, f32)> = EDGE
            .iter()
            .flat_map(|&a| EDGE.iter().map(move |&b| (a, b)))
            .collect();
        all.chunks(WIDTH)
            .map(|c| {
                let mut a = [0.0; WIDTH];
                let mut b = [0.0; WIDTH];
                for (i, &(x, y)) in c.iter().enumerate() {
                    a[i] = x;
                    b[i] = y;
                }
                (a, b)
            })
            .collect()
    }

    fn bits(v: Lanes) -> [u32; WIDTH] {
        v.map(f32::to_bits)
    }

    /// What each operation must give, from `f32`'s own operations.
    fn reference(a: Lanes, b: Lanes) -> Vec<(String, [u32; WIDTH])> {
        let f = |name: &str, op: &dyn Fn(f32, f32) -> f32| {
            (
                name.to_string(),
                bits(std::array::from_fn(|i| op(a[i], b[i]))),
            )
        };
        let c = |name: &str, op: &dyn Fn(f32, f32) -> bool| {
            (
                name.to_string(),
                std::array::from_fn(|i| 0u32.wrapping_sub(op(a[i], b[i]) as u32)),
            )
        };
        vec![
            f("add", &|x, y| x + y),
            f("sub", &|x, y| x - y),
            f("mul", &|x, y| x * y),
            f("div", &|x, y| x / y),
            f("sqrt", &|x, _| x.sqrt()),
            f("max", &|x, y| {
                std::hint::black_box(x).max(std::hint::black_box(y))
            }),
            f("clamp", &|x, _| x.clamp(0.0, 1.0)),
            f("min", &|x, y| {
                std::hint::black_box(x).min(std::hint::black_box(y))
            }),
            f("exponent", &|x, _| (x.to_bits() >> 23) as f32),
            f("mantissa", &|x, _| {
                f32::from_bits(x.to_bits() & 0x007f_ffff | 0x3f80_0000)
            }),
            c("lt", &|x, y| x < y),
            c("le", &|x, y| x <= y),
            c("gt", &|x, y| x > y),
            c("ge", &|x, y| x >= y),
        ]
    }

    fn run<W: Wide>(w: W, a: Lanes, b: Lanes) -> Vec<(String, [u32; WIDTH])> {
        let (x, y) = (w.load(&a), w.load(&b));
        let one = w.splat(f32::from_bits(u32::MAX));
        let zero = w.splat(0.0);
        // A mask as lanes of all ones or zeros, for comparison.
        let m = |m: W::M| bits(w.store(w.select(m, one, zero)));
        vec![
            ("add".into(), bits(w.store(w.add(x, y)))),
            ("sub".into(), bits(w.store(w.sub(x, y)))),
            ("mul".into(), bits(w.store(w.mul(x, y)))),
            ("div".into(), bits(w.store(w.div(x, y)))),
            ("sqrt".into(), bits(w.store(w.sqrt(x)))),
            ("max".into(), bits(w.store(w.max(x, y)))),
            ("clamp".into(), bits(w.store(w.clamp(x, 0.0, 1.0)))),
            ("min".into(), bits(w.store(w.min(x, y)))),
            ("exponent".into(), bits(w.store(w.exponent(x)))),
            ("mantissa".into(), bits(w.store(w.mantissa(x)))),
            ("lt".into(), m(w.lt(x, y))),
            ("le".into(), m(w.le(x, y))),
            ("gt".into(), m(w.gt(x, y))),
            ("ge".into(), m(w.ge(x, y))),
        ]
    }

    /// Each implementation gives `f32`'s own results bit for bit, on every
    /// pair of edge values (NaN's bits included: the operations propagate
    /// the same NaN on this CPU); `max` as Rust compiles `f32::max`.
    #[test]
    fn every_implementation_is_f32_bit_for_bit() {
        let mut checked = 0;
        for (a, b) in pairs() {
            let want = reference(a, b);
            let mut got = vec![("scalar", run(Scalar, a, b))];
            #[cfg(target_arch = "x86_64")]
            {
                if let Some(w) = Sse2::new() {
                    got.push(("sse2", run(w, a, b)));
                }
                if let Some(w) = Avx2::new() {
                    got.push(("avx2", run(w, a, b)));
                }
            }
            for (isa, g) in &got {
                for (w, g) in want.iter().zip(g) {
                    assert_eq!(w, g, "{isa} {} on {a:?}, {b:?}", w.0);
                    checked += 1;
                }
            }
        }
        assert!(checked >= 18 * 14, "{checked}");
    }

    /// `pow2i` is `2^n` exactly for every whole `n` in `[-126, 127]`, on
    /// every implementation, and the implementations agree on whole `n`
    /// outside that range too.
    #[test]
    fn pow2i_is_the_power_of_two() {
        fn all<W: Wide>(w: W, ns: &[f32]) -> Vec<u32> {
            ns.chunks(WIDTH)
                .flat_map(|c| {
                    let mut a = [0.0; WIDTH];
                    a[..c.len()].copy_from_slice(c);
                    w.store(w.pow2i(w.load(&a)))[..c.len()].to_vec()
                })
                .map(f32::to_bits)
                .collect()
        }
        let inside: Vec<f32> = (-126..=127).map(|n| n as f32).collect();
        let want: Vec<u32> = (-126..=127).map(|n| 2f32.powi(n).to_bits()).collect();
        assert_eq!(all(Scalar, &inside), want);
        let outside = [-127.0, -150.0, 128.0, 255.0, -1e9, 2e9];
        #[cfg(target_arch = "x86_64")]
        {
            if let Some(w) = Sse2::new() {
                assert_eq!(all(w, &inside), want, "sse2");
                assert_eq!(all(w, &outside), all(Scalar, &outside), "sse2");
            }
            if let Some(w) = Avx2::new() {
                assert_eq!(all(w, &inside), want, "avx2");
                assert_eq!(all(w, &outside), all(Scalar, &outside), "avx2");
            }
        }
    }

    /// Masks: `and`, `or`, `not`, `bits`, `first` and `select` agree
    /// across implementations.
    #[test]
    fn masks_combine_and_select_alike() {
        fn masks<W: Wide>(w: W) -> Vec<u32> {
            let a = w.load(&[1.0, -1.0, 2.0, f32::NAN, 0.0, 5.0, -3.0, 7.0]);
            let z = w.splat(0.0);
            let (p, q) = (w.gt(a, z), w.ge(a, z));
            let mut out = vec![
                w.bits(p),
                w.bits(q),
                w.bits(w.and(p, w.not(q))),
                w.bits(w.or(w.not(p), q)),
            ];
            out.extend((0..=9).map(|n| w.bits(w.first(n))));
            let s = w.store(w.select(p, a, w.splat(-9.0)));
            out.extend(s.map(f32::to_bits));
            out
        }
        let want = masks(Scalar);
        assert_eq!(want[0], 0b1010_0101);
        assert_eq!(want[1], 0b1011_0101);
        assert_eq!(want[2], 0);
        assert_eq!(want[4..14], [0, 1, 3, 7, 15, 31, 63, 127, 255, 255]);
        #[cfg(target_arch = "x86_64")]
        {
            if let Some(w) = Sse2::new() {
                assert_eq!(masks(w), want, "sse2");
            }
            if let Some(w) = Avx2::new() {
                assert_eq!(masks(w), want, "avx2");
            }
        }
    }

    /// `scale_i32` is `(e as f64 * s) as f32` on every implementation,
    /// bit for bit: integers at the ends of `i32` and near the powers of
    /// two, scales whose products round, overflow `f32`, fall below its
    /// normal range or are signed zeros.
    #[test]
    fn scale_i32_is_the_scalar_conversion() {
        let ints = [
            0,
            1,
            -1,
            2,
            3,
            7,
            -7,
            1 << 24,
            (1 << 24) + 1,
            -(1 << 24) - 1,
            (1 << 29) + (1 << 24),
            i32::MAX,
            i32::MIN,
            i32::MIN + 1,
            123_456_789,
            -987_654_321,
        ];
        let scales = [
            1.0,
            1.0 / 3.0,
            -1.0 / 7.0,
            1e-12,
            3.7e-9,
            1e300,
            1e-300,
            1e-45,
            0.0,
            -0.0,
        ];
        fn all<W: Wide>(w: W, ints: &[i32], s: f64) -> Vec<u32> {
            ints.chunks(WIDTH)
                .flat_map(|c| {
                    let mut e = [0; WIDTH];
                    e.copy_from_slice(c);
                    w.store(w.scale_i32(&e, s)).map(f32::to_bits)
                })
                .collect()
        }
        let mut checked = 0;
        for &s in &scales {
            let want: Vec<u32> = ints
                .iter()
                .map(|&e| ((e as f64) * s) as f32)
                .map(f32::to_bits)
                .collect();
            assert_eq!(all(Scalar, &ints, s), want, "scalar, scale {s:e}");
            #[cfg(target_arch = "x86_64")]
            {
                if let Some(w) = Sse2::new() {
                    assert_eq!(all(w, &ints, s), want, "sse2, scale {s:e}");
                    checked += 1;
                }
                if let Some(w) = Avx2::new() {
                    assert_eq!(all(w, &ints, s), want, "avx2, scale {s:e}");
                    checked += 1;
                }
            }
        }
        // Every wide implementation this CPU runs was held to it.
        #[cfg(target_arch = "x86_64")]
        assert_eq!(
            checked,
            (1 + usize::from(Avx2::new().is_some())) * scales.len()
        );
    }
}
