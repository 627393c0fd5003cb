//! # oit — order-independent transparency, measured
//!
//! Renders scenes of shaded, translucent triangles and composites them with
//! several strategies (painter's sorts, depth peeling, the A-buffer ground
//! truth) under two opacity models (exact emission-absorption and its
//! linearisation), and measures how far each is from the ground truth.
//!
//! The pipeline, as in `DESIGN.md`: [`scene`] → vertex stage and
//! [`cpu::raster`] → the shared fragment stage [`shading`] → [`Fragment`] →
//! [`composite`] → [`Frame`] → [`compare`].
//!
//! ```
//! use oit::{render, RenderOptions, Strategy, scene::presets};
//! let scene = presets::build("stack").unwrap();
//! let opts = RenderOptions { width: 64, height: 48, strategy: Strategy::ABuffer, ..Default::default() };
//! let frame = render(&scene, &opts).unwrap();
//! assert_eq!(frame.pixels.len(), 64 * 48);
//! assert!(frame.stats.fragments > 0);
//! assert_eq!(frame.count_invalid(), 0);
//! ```

pub mod compare;
pub mod composite;
pub mod cpu;
pub mod error;
pub mod fragment;
pub mod frame;
pub mod options;
pub mod scene;
pub mod shading;
pub mod stability;

pub use error::{Error, Result};

/// The README's code blocks run as doctests.
#[doc = include_str!("../README.md")]
#[cfg(doctest)]
pub struct ReadmeDoctests;
pub use fragment::Fragment;
pub use frame::{Frame, RenderStats, Timing};
pub use options::{Backend, RenderOptions, Strategy};
pub use scene::Scene;
pub use shading::opacity::OpacityModel;

/// Renders `scene` with `opts` on the back end `opts.backend` names.
///
/// The CPU back end builds a thread pool per call; keep a
/// [`cpu::CpuRenderer`] to reuse one across frames.
pub fn render(scene: &Scene, opts: &RenderOptions) -> Result<Frame> {
    match opts.backend {
        Backend::Cpu => cpu::CpuRenderer::new(opts.threads)?.render(scene, opts),
        Backend::Gpu | Backend::Auto => Err(Error::Unsupported {
            backend: "gpu",
            what: "rendering (the GPU back end is not built yet)".into(),
        }),
    }
}
