//! Error metrics of a test frame against a reference frame: RMSE, largest
//! and mean absolute error, PSNR, a bad-pixel count, and NVIDIA's FLIP as
//! the perceptual metric.
//!
//! 1. **Over what.** The pixel-wise metrics are taken over the frames as
//!    rendered: linear, premultiplied RGBA, all four channels, in f64. RMSE
//!    and the mean absolute error average over `4 * width * height` channel
//!    values; PSNR is `10 log10(1 / mse)` with peak 1 (the largest value of a
//!    premultiplied channel), and `None` when the frames are identical.
//! 2. **Non-finite values.** A channel value that is NaN or infinite in either
//!    frame counts as an error of exactly 1 for that value (the full range of
//!    a channel), so one NaN shows as one bad pixel and never turns the
//!    statistics into NaN. [`ErrorStats::non_finite`] counts such values of
//!    the test frame, so that a caller can report them by name.
//! 3. **Bad pixels** are those whose largest channel error exceeds
//!    [`BAD_PIXEL_THRESHOLD`] (1/255: one step of an 8-bit channel).
//! 4. **Perceptual metric: FLIP** (Andersson et al., "FLIP: A Difference
//!    Evaluator for Alternating Images", HPG 2020), through the `nv-flip`
//!    crate (gfx-rs' binding of NVIDIA's reference C++ code, built with the
//!    system C++ compiler). It was chosen over SSIM because it models what a
//!    viewer flipping between the two images notices, colour included, which
//!    is exactly the use here (strategies differ in colour and ordering, not
//!    in structure); it built here without trouble. FLIP compares
//!    8-bit sRGB images without alpha: the input is the premultiplied colour
//!    (the frame as seen over black) encoded to sRGB. A non-finite test value
//!    enters it as the complement of the reference value, so that it shows as
//!    an error. The value reported is the mean of FLIP's error map, in
//!    [0, 1], 0 for identical images, at `FLIP_PIXELS_PER_DEGREE`, and
//!    beside it the 99th percentile of the map (nearest rank over every
//!    pixel's value, no histogram buckets: the value below which 99% of the
//!    pixels' errors lie), which is what wgpu's image tests bound: a mean
//!    hides a small region that is badly wrong, the 99th percentile does
//!    not. FLIP is
//!    the `flip` cargo feature (on by default): built without it,
//!    [`ErrorStats::flip`] is `None` and the files leave it out, never a
//!    made-up number.
//!
//! Rejected alternative: `image-compare`'s SSIM on luminance, which is blind
//! to a hue error of equal luminance (red behind blue against blue behind
//! red), the most common error of a wrong compositing order.

use crate::error::{Error, Result};
#[cfg(feature = "flip")]
use crate::frame::linear_to_srgb;
use crate::frame::Frame;

/// A pixel is bad when its largest channel error exceeds this: one step of an
/// 8-bit channel.
pub const BAD_PIXEL_THRESHOLD: f64 = 1.0 / 255.0;

#[cfg(feature = "flip")]
/// Observer resolution for FLIP: FLIP's default, a 0.7 m viewing distance
/// from a 0.7 m wide 4K monitor (67 pixels per degree).
pub const FLIP_PIXELS_PER_DEGREE: f32 = nv_flip::DEFAULT_PIXELS_PER_DEGREE;

/// How far a test frame is from the reference (see the module docs for the
/// exact definitions).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct ErrorStats {
    /// Root mean square error over all channel values.
    pub rmse: f64,
    /// Largest absolute error of any channel value.
    pub max_abs: f64,
    /// Peak signal-to-noise ratio in dB with peak 1; `None` when identical.
    pub psnr_db: Option<f64>,
    /// Pixels whose largest channel error exceeds [`BAD_PIXEL_THRESHOLD`].
    pub bad_pixels: u64,
    /// Mean FLIP error in [0, 1] (0: indistinguishable); `None` when the
    /// crate is built without the `flip` feature.
    pub flip: Option<f64>,
    /// 99th percentile of the FLIP error map (nearest rank); `None` without
    /// the `flip` feature.
    pub flip_p99: Option<f64>,
    /// Mean absolute error over all channel values.
    pub mean_abs: f64,
    /// Channel values of the test frame that are NaN or infinite.
    pub non_finite: u64,
}

/// Error of one channel value: `|test - reference|`, or 1 when either is
/// NaN or infinite.
#[inline]
pub fn value_error(test: f32, reference: f32) -> f64 {
    if test.is_finite() && reference.is_finite() {
        (f64::from(test) - f64::from(reference)).abs()
    } else {
        1.0
    }
}

/// Largest channel error of one pixel (see [`value_error`]).
#[inline]
pub fn pixel_error(test: [f32; 4], reference: [f32; 4]) -> f64 {
    (0..4)
        .map(|c| value_error(test[c], reference[c]))
        .fold(0.0, f64::max)
}

/// Checks that two frames can be compared: same, non-zero size and as many
/// pixels as the size says. The error names both sizes.
pub fn check_same_size(test: &Frame, reference: &Frame) -> Result<()> {
    if (test.width, test.height) != (reference.width, reference.height) {
        return Err(Error::InvalidOption {
            option: "frame size",
            message: format!(
                "the test frame is {}x{} but the reference is {}x{}",
                test.width, test.height, reference.width, reference.height
            ),
        });
    }
    if test.width == 0 || test.height == 0 {
        return Err(Error::InvalidOption {
            option: "frame size",
            message: format!(
                "{}x{} frames have no pixels to compare",
                test.width, test.height
            ),
        });
    }
    let expected = test.width as usize * test.height as usize;
    for (which, f) in [("test", test), ("reference", reference)] {
        if f.pixels.len() != expected {
            return Err(Error::InvalidOption {
                option: "frame size",
                message: format!(
                    "the {which} frame is {}x{} but holds {} pixels",
                    f.width,
                    f.height,
                    f.pixels.len()
                ),
            });
        }
    }
    Ok(())
}

/// Compares `test` against `reference`.
///
/// Errors when the sizes differ (the message names both) or a frame is
/// empty or malformed.
///
/// ```
/// use oit::{compare::metrics::compare, Frame};
/// let reference = Frame::filled(4, 4, [0.25, 0.25, 0.25, 1.0]);
/// let mut test = reference.clone();
/// test.pixels[5][0] = 0.75;
/// let s = compare(&test, &reference).unwrap();
/// assert_eq!(s.max_abs, 0.5);
/// assert_eq!(s.bad_pixels, 1);
/// assert_eq!(compare(&reference, &reference).unwrap().psnr_db, None);
/// ```
pub fn compare(test: &Frame, reference: &Frame) -> Result<ErrorStats> {
    let mut acc = ErrorAccum::default();
    acc.add(test, reference)?;
    Ok(acc.finish())
}

/// The errors of several frame pairs pooled as if they were one image (an
/// orbit's frames): RMSE and the mean absolute error over every channel
/// value of every pair, the largest error of any, bad pixels and
/// non-finite values summed, FLIP's mean and 99th percentile over every
/// pixel of every pair's map. One pair gives exactly [`compare`].
#[derive(Clone, Debug, Default)]
pub struct ErrorAccum {
    sum_sq: f64,
    sum_abs: f64,
    max_abs: f64,
    bad_pixels: u64,
    non_finite: u64,
    values: u64,
    flip_values: Vec<f32>,
}

impl ErrorAccum {
    /// Adds the pair (`test`, `reference`) and returns the pair's own RMSE;
    /// errors as [`compare`] does, and then adds nothing.
    pub fn add(&mut self, test: &Frame, reference: &Frame) -> Result<f64> {
        check_same_size(test, reference)?;
        let before = self.sum_sq;
        for (t, r) in test.pixels.iter().zip(&reference.pixels) {
            let mut worst = 0.0f64;
            for c in 0..4 {
                let e = value_error(t[c], r[c]);
                self.sum_sq += e * e;
                self.sum_abs += e;
                worst = worst.max(e);
                self.non_finite += u64::from(!t[c].is_finite());
            }
            self.max_abs = self.max_abs.max(worst);
            self.bad_pixels += u64::from(worst > BAD_PIXEL_THRESHOLD);
        }
        let n = test.pixels.len() as u64 * 4;
        self.values += n;
        flip_map(test, reference, &mut self.flip_values);
        Ok(((self.sum_sq - before) / n as f64).sqrt())
    }

    /// The pooled statistics (all zero, PSNR `None`, for no pair).
    pub fn finish(mut self) -> ErrorStats {
        let mse = if self.values == 0 {
            0.0
        } else {
            self.sum_sq / self.values as f64
        };
        let (flip, flip_p99) = if MEASURES_FLIP {
            (
                Some(mean(&self.flip_values)),
                Some(percentile(&mut self.flip_values, 0.99)),
            )
        } else {
            (None, None)
        };
        ErrorStats {
            rmse: mse.sqrt(),
            max_abs: self.max_abs,
            psnr_db: (mse > 0.0).then(|| 10.0 * (1.0 / mse).log10()),
            bad_pixels: self.bad_pixels,
            flip,
            flip_p99,
            mean_abs: if self.values == 0 {
                0.0
            } else {
                self.sum_abs / self.values as f64
            },
            non_finite: self.non_finite,
        }
    }
}

/// Mean of `v` in f64 (0 for none).
fn mean(v: &[f32]) -> f64 {
    if v.is_empty() {
        return 0.0;
    }
    v.iter().map(|&x| f64::from(x)).sum::<f64>() / v.len() as f64
}

/// The nearest-rank `q`-quantile of `v` (`q` in (0, 1]): the smallest
/// value at or above which lies no more than `1 - q` of the values, i.e.
/// the `ceil(q n)`-th smallest. 0 for no values. NaN sorts above every
/// number (`total_cmp`), so it can only raise a percentile.
pub fn percentile(v: &mut [f32], q: f64) -> f64 {
    if v.is_empty() {
        return 0.0;
    }
    let rank = ((q * v.len() as f64).ceil() as usize).clamp(1, v.len());
    let (_, x, _) = v.select_nth_unstable_by(rank - 1, f32::total_cmp);
    f64::from(*x)
}

/// Whether this build measures FLIP (the `flip` feature).
pub const MEASURES_FLIP: bool = cfg!(feature = "flip");

/// Without the `flip` feature there is no FLIP to measure.
#[cfg(not(feature = "flip"))]
fn flip_map(_test: &Frame, _reference: &Frame, _out: &mut Vec<f32>) {}

/// Appends FLIP's error map of two frames already checked to have the same
/// size to `out`, one value per pixel (a non-finite value of the map as 1).
#[cfg(feature = "flip")]
fn flip_map(test: &Frame, reference: &Frame, out: &mut Vec<f32>) {
    let encode = |v: f32| (linear_to_srgb(v) * 255.0 + 0.5) as u8;
    let mut ref_rgb = Vec::with_capacity(reference.pixels.len() * 3);
    let mut test_rgb = Vec::with_capacity(test.pixels.len() * 3);
    for (t, r) in test.pixels.iter().zip(&reference.pixels) {
        for c in 0..3 {
            let rv = if r[c].is_finite() { r[c] } else { 0.0 };
            let tv = if t[c].is_finite() {
                t[c]
            } else {
                1.0 - rv.clamp(0.0, 1.0)
            };
            ref_rgb.push(encode(rv));
            test_rgb.push(encode(tv));
        }
    }
    let (w, h) = (reference.width, reference.height);
    let map = nv_flip::flip(
        nv_flip::FlipImageRgb8::with_data(w, h, &ref_rgb),
        nv_flip::FlipImageRgb8::with_data(w, h, &test_rgb),
        FLIP_PIXELS_PER_DEGREE,
    );
    out.extend(
        map.to_vec()
            .into_iter()
            .map(|v| if v.is_finite() { v } else { 1.0 }),
    );
}

#[cfg(all(test, not(feature = "flip")))]
mod tests {
    #[test]
    fn without_the_flip_feature_flip_is_absent_not_zero() {
        let reference = crate::Frame::filled(2, 2, [0.5; 4]);
        let mut test = reference.clone();
        test.pixels[0] = [1.0, 0.0, 0.0, 1.0];
        let s = super::compare(&test, &reference).unwrap();
        assert_eq!((s.flip, s.flip_p99), (None, None));
    }
}

#[cfg(test)]
mod percentile_tests {
    use super::percentile;

    #[test]
    fn nearest_rank_percentiles() {
        // 1..=100: the 99th percentile is the 99th value, the median the 50th.
        let mut v: Vec<f32> = (1..=100).map(|i| i as f32).collect();
        v.reverse();
        assert_eq!(percentile(&mut v, 0.99), 99.0);
        assert_eq!(percentile(&mut v, 0.5), 50.0);
        assert_eq!(percentile(&mut v, 1.0), 100.0);
        // Fewer than 100 values: ceil(0.99 n) is n, the largest.
        let mut w = vec![0.0, 0.0, 0.7];
        assert_eq!(percentile(&mut w, 0.99), 0.7f32 as f64);
        assert_eq!(percentile(&mut [], 0.99), 0.0);
        // One bad pixel in 200 (0.5%) lies above the 99th percentile.
        let mut x = vec![0.0f32; 200];
        x[17] = 1.0;
        assert_eq!(percentile(&mut x, 0.99), 0.0);
        x[18] = 1.0;
        x[19] = 1.0;
        assert_eq!(percentile(&mut x, 0.99), 1.0);
    }
}
