//! Motion: a comparison along a camera orbit, and how much each strategy
//! pops as the camera moves.
//!
//! The most common complaint about sorted transparency is popping: as the
//! camera moves, a sort key changes and a whole region flips from one wrong
//! order to another (three.js #26221; Godot #106593 and #109388 ask for
//! deterministic sort keys). A per-frame error does not show it: a strategy
//! can be equally wrong in every frame and still flicker. So, over the
//! frames `0..N` of an orbit (see [`Orbit::cameras`]), with `S_t` a
//! strategy's frame and `R_t` the reference's, and the signed error
//! `E_t = S_t - R_t` per channel value:
//!
//! 1. **Temporal score**: the mean over consecutive pairs of the mean
//!    absolute difference between the strategy's frame-to-frame change and
//!    the reference's, `|(S_{t+1} - S_t) - (R_{t+1} - R_t)| = |E_{t+1} -
//!    E_t|`, over every channel value (linear, premultiplied RGBA, as the
//!    other metrics). 0 for a strategy whose every frame equals the
//!    reference's, and also for one that is wrong by the same amount in
//!    every frame: it measures change of error, not error. A non-finite
//!    value in either frame of a pair counts as a change of 1 there, as the
//!    metrics count it as an error of 1.
//! 2. **Pop pixels**: over every consecutive pair, the pixels whose error
//!    (largest channel error, [`pixel_error`]) changes by more than
//!    [`POP_THRESHOLD`] (1/16) from one frame to the next, summed over the
//!    pairs; also the most in any one pair.
//!
//! Both need only the previous frame's errors of each run ([`Temporal`]).

use super::metrics::{pixel_error, value_error};
use crate::error::{Error, Result};
use crate::frame::Frame;
use crate::scene::Camera;
use glam::{Quat, Vec3};
use serde::{Deserialize, Serialize};

/// A pixel pops between two frames when its error changes by more than this.
pub const POP_THRESHOLD: f64 = 1.0 / 16.0;

/// The most frames an orbit may have.
pub const MAX_FRAMES: u32 = 1024;

/// A camera orbit: `frames` views, the first the scene's own camera, each
/// next one turned by `degrees / (frames - 1)` about the camera's up axis
/// through its target (the last turned by `degrees`).
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
pub struct Orbit {
    /// Total turn from the first frame to the last, degrees.
    pub degrees: f32,
    /// Number of frames (at least 2).
    pub frames: u32,
}

impl Orbit {
    /// Checks the orbit: a finite turn of at most 360 degrees either way,
    /// and 2 to [`MAX_FRAMES`] frames.
    pub fn validate(&self) -> Result<()> {
        if !(self.degrees.is_finite() && self.degrees.abs() <= 360.0) {
            return Err(Error::option(
                "orbit",
                format!("{} degrees is not a turn in [-360, 360]", self.degrees),
            ));
        }
        if !(2..=MAX_FRAMES).contains(&self.frames) {
            return Err(Error::option(
                "frames",
                format!(
                    "{} frames: an orbit needs 2 to {MAX_FRAMES} (two to see a change)",
                    self.frames
                ),
            ));
        }
        Ok(())
    }

    /// The cameras of the orbit around `base`: the eye turned about
    /// `base.up` through `base.target`; distance to the target, field of
    /// view and clip planes kept.
    pub fn cameras(&self, base: &Camera) -> Vec<Camera> {
        (0..self.frames)
            .map(|i| turned(base, self.degrees * i as f32 / (self.frames - 1) as f32))
            .collect()
    }
}

/// `base` with its eye turned by `degrees` about `base.up` through
/// `base.target` (the orbit's step, and a suite's camera variant); distance
/// to the target, field of view and clip planes kept.
pub fn turned(base: &Camera, degrees: f32) -> Camera {
    let axis = base.up.normalize_or(Vec3::Y);
    let turn = Quat::from_axis_angle(axis, degrees.to_radians());
    Camera {
        eye: base.target + turn * (base.eye - base.target),
        ..*base
    }
}

/// What a run scored over an orbit (in `report.json` as the run's `orbit`).
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct OrbitMeasures {
    /// RMSE of each frame against the reference's frame.
    pub frame_rmse: Vec<f64>,
    /// The temporal score (module docs, 1).
    pub temporal: f64,
    /// Pop pixels summed over every consecutive pair (module docs, 2).
    pub pop_pixels: u64,
    /// The most pop pixels of any one pair.
    pub pop_pixels_max: u64,
    /// File name of the animated render (GIF), in the report's folder.
    pub animation: String,
    /// File name of the animated error map (GIF), in the report's folder.
    pub error_animation: String,
}

/// The running temporal measures of one run: feed it each frame's pair in
/// orbit order.
#[derive(Clone, Debug, Default)]
pub struct Temporal {
    /// Signed errors of the previous frame per channel value (NaN where a
    /// value was not finite), and its per-pixel errors.
    previous: Option<(Vec<f32>, Vec<f64>)>,
    sum_change: f64,
    pairs: u32,
    pop_pixels: u64,
    pop_pixels_max: u64,
}

impl Temporal {
    /// Adds frame `test` of the run and the reference's frame `reference`
    /// of the same view (same size, checked by the caller's metrics).
    pub fn add(&mut self, test: &Frame, reference: &Frame) {
        let signed: Vec<f32> = test
            .pixels
            .iter()
            .zip(&reference.pixels)
            .flat_map(|(t, r)| {
                (0..4).map(move |c| {
                    if t[c].is_finite() && r[c].is_finite() {
                        t[c] - r[c]
                    } else {
                        f32::NAN
                    }
                })
            })
            .collect();
        let per_pixel: Vec<f64> = test
            .pixels
            .iter()
            .zip(&reference.pixels)
            .map(|(t, r)| pixel_error(*t, *r))
            .collect();
        if let Some((prev_signed, prev_pixel)) = &self.previous {
            let change: f64 = signed
                .iter()
                .zip(prev_signed)
                .map(|(&e, &p)| {
                    if e.is_nan() || p.is_nan() {
                        1.0
                    } else {
                        value_error(e, p)
                    }
                })
                .sum();
            self.sum_change += change / signed.len().max(1) as f64;
            let pops = per_pixel
                .iter()
                .zip(prev_pixel)
                .filter(|(e, p)| (*e - *p).abs() > POP_THRESHOLD)
                .count() as u64;
            self.pop_pixels += pops;
            self.pop_pixels_max = self.pop_pixels_max.max(pops);
            self.pairs += 1;
        }
        self.previous = Some((signed, per_pixel));
    }

    /// The temporal score so far (0 before two frames).
    pub fn score(&self) -> f64 {
        if self.pairs == 0 {
            0.0
        } else {
            self.sum_change / f64::from(self.pairs)
        }
    }

    /// Pop pixels so far: summed over the pairs, and the most in one pair.
    pub fn pops(&self) -> (u64, u64) {
        (self.pop_pixels, self.pop_pixels_max)
    }
}

/// Delay between the frames of an orbit's animations, milliseconds.
pub const FRAME_DELAY_MS: u32 = 125;

/// An animated GIF written frame by frame (an orbit's animation: one per
/// run, so that no run's frames need to be kept). Colours are quantised
/// per frame (NeuQuant at speed 20 of 30: a palette of 256 colours, enough
/// for the viridis maps and for telling a pop from its neighbours).
pub struct GifWriter {
    path: std::path::PathBuf,
    encoder: image::codecs::gif::GifEncoder<std::io::BufWriter<std::fs::File>>,
}

impl GifWriter {
    /// Creates `path` (an error names it when it cannot).
    pub fn create(path: &std::path::Path) -> Result<GifWriter> {
        let file = std::fs::File::create(path).map_err(|source| Error::Io {
            path: path.to_owned(),
            source,
        })?;
        let mut encoder =
            image::codecs::gif::GifEncoder::new_with_speed(std::io::BufWriter::new(file), 20);
        encoder
            .set_repeat(image::codecs::gif::Repeat::Infinite)
            .map_err(|e| gif_error(path, e))?;
        Ok(GifWriter {
            path: path.to_owned(),
            encoder,
        })
    }

    /// Appends a frame.
    pub fn add(&mut self, image: image::RgbaImage) -> Result<()> {
        let delay = image::Delay::from_numer_denom_ms(FRAME_DELAY_MS, 1);
        self.encoder
            .encode_frame(image::Frame::from_parts(image, 0, 0, delay))
            .map_err(|e| gif_error(&self.path, e))
    }
}

fn gif_error(path: &std::path::Path, e: image::ImageError) -> Error {
    Error::Image {
        path: path.to_owned(),
        message: e.to_string(),
    }
}

/// A frame as the animations show it: the premultiplied colour over black
/// (the frame as FLIP sees it), 8-bit sRGB, opaque.
pub fn over_black(frame: &Frame) -> image::RgbaImage {
    let mut img = image::RgbaImage::new(frame.width, frame.height);
    for (dst, p) in img.pixels_mut().zip(&frame.pixels) {
        let q = |v: f32| {
            let v = if v.is_finite() {
                v.clamp(0.0, 1.0)
            } else {
                1.0
            };
            (crate::frame::linear_to_srgb(v) * 255.0 + 0.5) as u8
        };
        dst.0 = [q(p[0]), q(p[1]), q(p[2]), 255];
    }
    img
}

#[cfg(test)]
mod tests {
    use super::*;

    fn frame(values: &[f32]) -> Frame {
        let mut f = Frame::filled(values.len() as u32, 1, [0.0; 4]);
        for (p, &v) in f.pixels.iter_mut().zip(values) {
            *p = [v, v, v, 1.0];
        }
        f
    }

    #[test]
    fn a_constant_error_does_not_pop_a_changing_one_does() {
        // Values and errors exact in binary, so that differences are exact.
        let refs = [frame(&[0.0, 0.5]), frame(&[0.25, 0.5]), frame(&[0.5, 0.5])];
        // Wrong by 0.125 in pixel 0 in every frame: no change of error.
        let mut steady = Temporal::default();
        for r in &refs {
            let mut t = r.clone();
            t.pixels[0][0] += 0.125;
            steady.add(&t, r);
        }
        assert_eq!(steady.score(), 0.0);
        assert_eq!(steady.pops(), (0, 0));
        // Right in frames 0 and 2, pixel 1 off by 0.5 in RGB in frame 1:
        // each pair changes 3 of 8 values by 0.5 (score 3 * 0.5 / 8), and
        // pixel 1 pops in both pairs.
        let mut popping = Temporal::default();
        for (i, r) in refs.iter().enumerate() {
            let mut t = r.clone();
            if i == 1 {
                for c in 0..3 {
                    t.pixels[1][c] = 1.0;
                }
            }
            popping.add(&t, r);
        }
        assert_eq!(popping.score(), 3.0 * 0.5 / 8.0);
        assert_eq!(popping.pops(), (2, 1));
        // A NaN counts as a change of 1 in its value.
        let mut nan = Temporal::default();
        let mut t = refs[1].clone();
        t.pixels[0][3] = f32::NAN;
        nan.add(&refs[0], &refs[0]);
        nan.add(&t, &refs[1]);
        assert_eq!(nan.score(), 1.0 / 8.0);
        assert_eq!(nan.pops(), (1, 1));
    }

    #[test]
    fn orbit_cameras_turn_about_the_target_and_keep_the_distance() {
        let base = Camera {
            eye: glam::Vec3::new(0.0, 1.0, 4.0),
            target: glam::Vec3::new(0.0, 1.0, 0.0),
            up: glam::Vec3::Y,
            yfov: 0.7,
            znear: 0.1,
            zfar: 10.0,
        };
        let cams = Orbit {
            degrees: 90.0,
            frames: 3,
        }
        .cameras(&base);
        assert_eq!(cams.len(), 3);
        assert_eq!(cams[0], base);
        // A quarter turn about +Y takes +Z to +X.
        assert!((cams[2].eye - glam::Vec3::new(4.0, 1.0, 0.0)).length() < 1e-5);
        for c in &cams {
            assert!(((c.eye - c.target).length() - 4.0).abs() < 1e-5);
        }
        for bad in [
            Orbit {
                degrees: f32::NAN,
                frames: 4,
            },
            Orbit {
                degrees: 400.0,
                frames: 4,
            },
            Orbit {
                degrees: 30.0,
                frames: 1,
            },
        ] {
            assert!(bad.validate().is_err(), "{bad:?}");
        }
    }
}
