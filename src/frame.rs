//! A rendered frame: linear, premultiplied RGBA f32, with what it cost.

use crate::error::{Error, Result};
use crate::strategy::Strategy;
use std::path::Path;

/// How long a render took.
#[derive(Clone, Copy, Debug, Default, PartialEq, serde::Serialize)]
pub struct Timing {
    /// Wall-clock time of the whole render, milliseconds.
    pub wall_ms: f64,
    /// GPU time from timestamp queries, milliseconds, where the back end has them.
    pub gpu_ms: Option<f64>,
    /// Where the CPU back end's time went, stage by stage (`None` on the
    /// GPU, whose passes `gpu_ms` times).
    #[serde(skip_serializing_if = "Option::is_none")]
    pub stages: Option<Stages>,
}

/// Where a CPU frame's time went, milliseconds. The frame stages
/// (`vertex_ms`, parallel over triangles; `binning_ms`, `gather_ms`) and
/// `tiles_ms` are wall time on the calling thread; the per-tile stages (`opaque_ms`, `translucent_ms`
/// and the A-buffer's parts) are summed over the worker threads: thread
/// time, which adds up to about the workers times `tiles_ms` when every
/// worker is busy. Each tile's parts are nested intervals of one thread, so
/// the A-buffer's `count + fill + sort + shade` never exceeds
/// `translucent_ms`.
#[derive(Clone, Copy, Debug, Default, PartialEq, serde::Serialize)]
pub struct Stages {
    /// Vertex stage: transforming, clipping and setting up every triangle
    /// (`cpu::setup::Prepared`).
    pub vertex_ms: f64,
    /// Binning the opaque and translucent triangles into screen tiles.
    pub binning_ms: f64,
    /// The parallel loop over the tiles, wall time.
    pub tiles_ms: f64,
    /// Thread time of the opaque pass (depth test and shading of the
    /// nearest opaque surface per pixel).
    pub opaque_ms: f64,
    /// Thread time of the strategy's translucent work per tile (all of it:
    /// rasterization, storage, sorting, shading, compositing).
    pub translucent_ms: f64,
    /// For the A-buffer: `translucent_ms` split into its passes.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub abuffer: Option<AbufferStages>,
    /// Summing the tiles' counters (and placing an overflow map). Each
    /// band of tiles copies its pixels into the frame as it finishes,
    /// within `tiles_ms`.
    pub gather_ms: f64,
}

/// The CPU A-buffer's translucent work per tile, thread time, ms.
#[derive(Clone, Copy, Debug, Default, PartialEq, serde::Serialize)]
pub struct AbufferStages {
    /// The rasterization pass: each fragment in front of the opaque
    /// surface, its depth and key, into the worker's scratch.
    pub raster_ms: f64,
    /// Placing the keys per pixel (counting sort: counts, prefix sum,
    /// scatter).
    pub place_ms: f64,
    /// Sorting every pixel's keys.
    pub sort_ms: f64,
    /// Shading each fragment (in raster order).
    pub shade_ms: f64,
    /// Compositing each pixel's fragments front to back.
    pub composite_ms: f64,
}

impl AbufferStages {
    /// Adds `other` to `self`.
    pub fn add(&mut self, other: &AbufferStages) {
        self.raster_ms += other.raster_ms;
        self.place_ms += other.place_ms;
        self.sort_ms += other.sort_ms;
        self.shade_ms += other.shade_ms;
        self.composite_ms += other.composite_ms;
    }
}

/// Counters of the work a render did.
#[derive(Clone, Copy, Debug, Default, PartialEq, serde::Serialize)]
pub struct RenderStats {
    /// Translucent fragments that reached the compositor (after the opaque depth test).
    pub fragments: u64,
    /// Opaque fragments that were depth tested.
    pub opaque_fragments: u64,
    /// Bytes of per-frame compositing storage (fragment lists, peel targets), at peak.
    pub peak_bytes: u64,
    /// Layers composited (peeling passes that produced a fragment).
    pub layers: u32,
    /// Translucent fragments that the strategy left out (`peel:K` stopping
    /// early, `fixed:L:drop` dropping what does not fit).
    pub left_out: u64,
    /// Rasterization passes over the translucent geometry the strategy ran
    /// (0 where a strategy does not count them).
    pub passes: u32,
    /// Fragments not kept as layers of their own: merged (`mlab:K`), blended
    /// into a tail (`hybrid:K`, `fixed:L:tail`) or dropped (`fixed:L:drop`,
    /// also in `left_out`). `Frame::overflow_map` has them per pixel.
    pub overflow: u64,
    /// Pixels with at least one such fragment.
    pub overflow_pixels: u64,
    /// Pixels whose accumulators reached infinity or NaN (`wboit:fp16`'s
    /// half-precision overflow).
    pub saturated_pixels: u64,
    /// Pixels with translucent fragments whose accumulated weight rounded
    /// to zero (`wboit:fp16`'s underflow): their translucent colour is lost.
    pub underflow_pixels: u64,
    /// Pixels where a reconstruction met a singular or ill-conditioned system
    /// and took its guarded branch (`mboit`).
    pub guarded_pixels: u64,
}

/// The strategy `auto` picked and why.
#[derive(Clone, Debug, PartialEq, Eq, serde::Serialize)]
pub struct AutoChoice {
    /// The strategy run.
    pub chosen: Strategy,
    /// The reason, in a sentence.
    pub explain: String,
}

/// A frame: `width * height` pixels, row-major, top row first, linear
/// premultiplied RGBA.
#[derive(Clone, Debug, PartialEq)]
pub struct Frame {
    /// Width in pixels.
    pub width: u32,
    /// Height in pixels.
    pub height: u32,
    /// Pixels.
    pub pixels: Vec<[f32; 4]>,
    /// Time taken.
    pub timing: Timing,
    /// Work done.
    pub stats: RenderStats,
    /// For `Strategy::Auto`: what it chose and why.
    pub auto: Option<AutoChoice>,
    /// Where the back end ran the strategy through another mechanism with
    /// the same image (`strategy::Support::Emulated`): how. Its time and
    /// storage are then that mechanism's, not the strategy's own.
    pub emulated: Option<&'static str>,
    /// Per pixel, the fragments merged, tailed or dropped
    /// (`RenderStats::overflow`), for strategies with bounded layers.
    pub overflow_map: Option<Vec<u32>>,
}

/// Linear to sRGB transfer function, input clamped to [0, 1].
pub fn linear_to_srgb(x: f32) -> f32 {
    let x = if x.is_nan() { 0.0 } else { x.clamp(0.0, 1.0) };
    if x <= 0.003_130_8 {
        12.92 * x
    } else {
        1.055 * x.powf(1.0 / 2.4) - 0.055
    }
}

/// sRGB to linear transfer function.
pub fn srgb_to_linear(x: f32) -> f32 {
    if x <= 0.040_45 {
        x / 12.92
    } else {
        ((x + 0.055) / 1.055).powf(2.4)
    }
}

impl Frame {
    /// A frame filled with one colour.
    pub fn filled(width: u32, height: u32, rgba: [f32; 4]) -> Frame {
        Frame {
            width,
            height,
            pixels: vec![rgba; width as usize * height as usize],
            timing: Timing::default(),
            stats: RenderStats::default(),
            auto: None,
            emulated: None,
            overflow_map: None,
        }
    }

    /// The pixel at (x, y).
    pub fn pixel(&self, x: u32, y: u32) -> [f32; 4] {
        self.pixels[y as usize * self.width as usize + x as usize]
    }

    /// Number of values (over all channels) that are NaN, infinite or negative.
    pub fn count_invalid(&self) -> usize {
        self.pixels
            .iter()
            .flatten()
            .filter(|v| !v.is_finite() || **v < 0.0)
            .count()
    }

    /// 8-bit sRGB image: colour un-premultiplied, encoded, alpha kept linear.
    pub fn to_rgba8(&self) -> image::RgbaImage {
        let mut img = image::RgbaImage::new(self.width, self.height);
        for (dst, p) in img.pixels_mut().zip(&self.pixels) {
            let a = p[3].clamp(0.0, 1.0);
            let un = |c: f32| if a > 0.0 { c / a } else { 0.0 };
            let q = |v: f32| (v * 255.0 + 0.5) as u8;
            dst.0 = [
                q(linear_to_srgb(un(p[0]))),
                q(linear_to_srgb(un(p[1]))),
                q(linear_to_srgb(un(p[2]))),
                q(a),
            ];
        }
        img
    }

    /// Writes the frame: `.png` as 8-bit sRGB, `.exr` as linear f32 RGBA
    /// (premultiplied, as OpenEXR expects).
    pub fn save(&self, path: &Path) -> Result<()> {
        let ext = path
            .extension()
            .and_then(|e| e.to_str())
            .map(str::to_ascii_lowercase);
        let err = |e: image::ImageError| Error::Image {
            path: path.to_owned(),
            message: e.to_string(),
        };
        match ext.as_deref() {
            Some("png") => self.to_rgba8().save(path).map_err(err),
            Some("exr") => {
                let data: Vec<f32> = self.pixels.iter().flatten().copied().collect();
                let img = image::Rgba32FImage::from_raw(self.width, self.height, data)
                    .expect("size matches");
                image::DynamicImage::ImageRgba32F(img)
                    .save(path)
                    .map_err(err)
            }
            _ => Err(Error::Image {
                path: path.to_owned(),
                message: "unknown extension: use .png or .exr".into(),
            }),
        }
    }
}
