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
//!    [0, 1], 0 for identical images, at `FLIP_PIXELS_PER_DEGREE`. FLIP is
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
    check_same_size(test, reference)?;
    let mut sum_sq = 0.0f64;
    let mut sum_abs = 0.0f64;
    let mut max_abs = 0.0f64;
    let mut bad_pixels = 0u64;
    let mut non_finite = 0u64;
    for (t, r) in test.pixels.iter().zip(&reference.pixels) {
        let mut worst = 0.0f64;
        for c in 0..4 {
            let e = value_error(t[c], r[c]);
            sum_sq += e * e;
            sum_abs += e;
            worst = worst.max(e);
            non_finite += u64::from(!t[c].is_finite());
        }
        max_abs = max_abs.max(worst);
        bad_pixels += u64::from(worst > BAD_PIXEL_THRESHOLD);
    }
    let n = (test.pixels.len() * 4) as f64;
    let mse = sum_sq / n;
    Ok(ErrorStats {
        rmse: mse.sqrt(),
        max_abs,
        psnr_db: (mse > 0.0).then(|| 10.0 * (1.0 / mse).log10()),
        bad_pixels,
        flip: flip_mean(test, reference),
        mean_abs: sum_abs / n,
        non_finite,
    })
}

/// Whether this build measures FLIP (the `flip` feature).
pub const MEASURES_FLIP: bool = cfg!(feature = "flip");

/// Without the `flip` feature there is no FLIP to measure.
#[cfg(not(feature = "flip"))]
fn flip_mean(_test: &Frame, _reference: &Frame) -> Option<f64> {
    None
}

/// Mean FLIP error of two frames already checked to have the same size.
#[cfg(feature = "flip")]
fn flip_mean(test: &Frame, reference: &Frame) -> Option<f64> {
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
    let values = map.to_vec();
    let sum: f64 = values
        .iter()
        .map(|&v| if v.is_finite() { f64::from(v) } else { 1.0 })
        .sum();
    Some(sum / values.len() as f64)
}

#[cfg(all(test, not(feature = "flip")))]
mod tests {
    #[test]
    fn without_the_flip_feature_flip_is_absent_not_zero() {
        let reference = crate::Frame::filled(2, 2, [0.5; 4]);
        let mut test = reference.clone();
        test.pixels[0] = [1.0, 0.0, 0.0, 1.0];
        assert_eq!(super::compare(&test, &reference).unwrap().flip, None);
    }
}
