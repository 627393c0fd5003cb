//! # oit — order-independent transparency, measured
//!
//! Renders scenes of shaded, translucent triangles and composites them with
//! several strategies (painter's sorts, depth peeling, the A-buffer ground
//! truth) under two opacity models (exact emission-absorption and its
//! linearisation), and measures how far each is from the ground truth.
//!
//! The pipeline, as in `DESIGN.md`: [`scene`] → [`vertex`] stage →
//! rasterizer ([`cpu::raster`] or the GPU's) → the shared fragment stage
//! [`shading`] → [`Fragment`] → [`composite`] → [`Frame`] → [`compare`].
//! Every render goes through one driver, [`pipeline::render_on`], over a
//! [`pipeline::BackEnd`]; every strategy is one entry of [`strategy::TABLE`].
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

pub mod backend;
pub mod compare;
pub mod composite;
pub mod cpu;
pub mod error;
pub mod fragment;
pub mod frame;
#[cfg(feature = "gpu")]
pub mod gpu;
pub mod options;
pub mod pipeline;
pub mod scene;
pub mod shading;
pub mod strategy;
pub mod vertex;
/// The extreme suite, kept at the crate root for the CLI and the tests (it
/// lives with the other studies, in [`compare::stability`]).
pub use compare::stability;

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
/// `Backend::Gpu` fails with [`Error::GpuUnavailable`] when there is no
/// adapter (or the crate is built without the `gpu` feature);
/// `Backend::Auto` renders on the GPU when an adapter exists and on the CPU
/// otherwise ([`resolve_backend`] says which it will be).
///
/// Calls share one thread pool per thread count and one GPU renderer
/// (device and compiled shader variants) per process.
pub fn render(scene: &Scene, opts: &RenderOptions) -> Result<Frame> {
    match resolve_backend(opts.backend) {
        Backend::Gpu => render_gpu(scene, opts),
        _ => cpu::CpuRenderer::new(opts.threads)?.render(scene, opts),
    }
}

#[cfg(feature = "gpu")]
fn render_gpu(scene: &Scene, opts: &RenderOptions) -> Result<Frame> {
    shared_gpu()?.render(scene, opts)
}

/// The process's GPU renderer, created on first use and kept: every
/// [`render`] on the GPU shares one device and its compiled shader variants
/// (creating a renderer per frame would pay for the device and the
/// compilation each time). `Err(GpuUnavailable)` where it could not be
/// created (the reason is kept).
#[cfg(feature = "gpu")]
pub fn shared_gpu() -> Result<&'static gpu::GpuRenderer> {
    static GPU: std::sync::OnceLock<std::result::Result<gpu::GpuRenderer, String>> =
        std::sync::OnceLock::new();
    GPU.get_or_init(|| {
        gpu::GpuRenderer::new().map_err(|e| match e {
            Error::GpuUnavailable(why) => why,
            other => other.to_string(),
        })
    })
    .as_ref()
    .map_err(|e| Error::GpuUnavailable(e.clone()))
}

#[cfg(not(feature = "gpu"))]
fn render_gpu(_scene: &Scene, _opts: &RenderOptions) -> Result<Frame> {
    Err(Error::GpuUnavailable(
        "no adapter: built without the `gpu` feature".into(),
    ))
}

/// The back end a render with `backend` runs on: `Auto` becomes `Gpu`
/// when an adapter exists and `Cpu` otherwise; `Cpu` and `Gpu` stay as
/// they are (a `Gpu` render without an adapter is an error, not a fallback).
pub fn resolve_backend(backend: Backend) -> Backend {
    match backend {
        Backend::Auto => resolve_backend_with(backend, gpu_available()),
        b => b,
    }
}

/// [`resolve_backend`] given whether an adapter exists.
pub fn resolve_backend_with(backend: Backend, gpu_available: bool) -> Backend {
    match backend {
        Backend::Auto if gpu_available => Backend::Gpu,
        Backend::Auto => Backend::Cpu,
        b => b,
    }
}

/// Whether a GPU adapter exists (always false without the `gpu` feature).
pub fn gpu_available() -> bool {
    #[cfg(feature = "gpu")]
    {
        gpu::adapter_available()
    }
    #[cfg(not(feature = "gpu"))]
    {
        false
    }
}
