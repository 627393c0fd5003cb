//! A-buffer throughput against the machine's memory bandwidth, measured in
//! the same run: how close the CPU A-buffer comes to the bound that moving
//! its fragment storage through memory sets.
//!
//! The bandwidth is a STREAM-style copy of a buffer far larger than the
//! caches, on every worker thread at once (best of several passes, counting
//! read and write bytes). The A-buffer's unavoidable traffic is
//! [`BYTES_MOVED_PER_FRAGMENT`]: each 8-byte key is written once by the
//! fill pass and read once by the resolve. The bound is then
//! `bandwidth / 16` fragments per second, and the report gives the fraction
//! of it reached (shading, sorting and rasterization are what keep it low).
//!
//! With it, where the best frame's time went ([`Stages`]: the vertex stage,
//! binning, the opaque pass, and the A-buffer's count and fill passes,
//! sort and shading), and the nanoseconds per fragment and per triangle.

use crate::composite::abuffer::BYTES_PER_FRAGMENT;
use crate::error::Result;
use crate::frame::Stages;
use crate::options::{Backend, RenderOptions, Strategy};
use crate::scene::Scene;
use rayon::prelude::*;
use std::time::Instant;

/// Bytes of memory traffic per fragment the A-buffer cannot avoid.
pub const BYTES_MOVED_PER_FRAGMENT: u64 = 2 * BYTES_PER_FRAGMENT;

/// What [`measure`] found.
#[derive(Clone, Debug, serde::Serialize)]
pub struct Throughput {
    /// Worker threads used for both measurements.
    pub threads: usize,
    /// Copy bandwidth, bytes per second (read + write), all threads.
    pub bandwidth_bytes_per_s: f64,
    /// A-buffer frame time, best of the repetitions, ms.
    pub abuffer_ms: f64,
    /// Translucent fragments in the frame.
    pub fragments: u64,
    /// Fragments per second per core.
    pub fragments_per_s_per_core: f64,
    /// Bound from the bandwidth: fragments per second per core.
    pub bound_fragments_per_s_per_core: f64,
    /// Achieved over bound.
    pub fraction_of_bound: f64,
    /// Where the best frame's time went ([`Stages`]).
    pub stages: Stages,
    /// Triangles of the scene (every mesh, before clipping).
    pub triangles: u64,
    /// Thread time of the translucent work per translucent fragment, ns.
    pub ns_per_fragment: f64,
    /// Vertex stage per triangle, ns.
    pub ns_per_triangle: f64,
    /// The instruction set the lane-wise fragment stage ran on
    /// (`shading::simd::Isa`: `avx2`, `sse2` or `scalar`).
    pub simd: String,
}

/// Copy bandwidth with `threads` workers over `bytes` per worker, best of `passes`.
pub fn copy_bandwidth(threads: usize, bytes: usize, passes: usize) -> f64 {
    let n = bytes / 8;
    let mut bufs: Vec<(Vec<u64>, Vec<u64>)> = (0..threads)
        .map(|t| (vec![t as u64; n], vec![0u64; n]))
        .collect();
    let mut best = f64::INFINITY;
    for _ in 0..passes {
        let start = Instant::now();
        bufs.par_iter_mut()
            .for_each(|(src, dst)| dst.copy_from_slice(src));
        best = best.min(start.elapsed().as_secs_f64());
        std::hint::black_box(&bufs);
    }
    (2 * n * 8 * threads) as f64 / best
}

/// Measures the CPU A-buffer on `scene` with `opts` (back end forced to the
/// CPU, strategy to the A-buffer, opacity as given) and the bandwidth, both
/// on `threads` workers (`None`: one per core).
pub fn measure(scene: &Scene, opts: &RenderOptions, repeat: usize) -> Result<Throughput> {
    let threads = opts.threads.unwrap_or_else(rayon::current_num_threads);
    let o = RenderOptions {
        backend: Backend::Cpu,
        strategy: Strategy::ABuffer,
        ..opts.clone()
    };
    let mut best = f64::INFINITY;
    let mut fragments = 0;
    let mut stages = Stages::default();
    for _ in 0..repeat.max(1) + 1 {
        let f = crate::render(scene, &o)?;
        if f.timing.wall_ms < best {
            best = f.timing.wall_ms;
            stages = f.timing.stages.unwrap_or_default();
        }
        fragments = f.stats.fragments;
    }
    let triangles = scene.triangle_count() as u64;
    let pool = rayon::ThreadPoolBuilder::new()
        .num_threads(threads)
        .build()
        .map_err(|e| crate::Error::option("threads", e.to_string()))?;
    let bandwidth = pool.install(|| copy_bandwidth(threads, 256 << 20, 5));
    let per_core = fragments as f64 / (best / 1e3) / threads as f64;
    let bound = bandwidth / BYTES_MOVED_PER_FRAGMENT as f64 / threads as f64;
    Ok(Throughput {
        threads,
        bandwidth_bytes_per_s: bandwidth,
        abuffer_ms: best,
        fragments,
        fragments_per_s_per_core: per_core,
        bound_fragments_per_s_per_core: bound,
        fraction_of_bound: per_core / bound,
        stages,
        triangles,
        ns_per_fragment: stages.translucent_ms * 1e6 / fragments.max(1) as f64,
        ns_per_triangle: stages.vertex_ms * 1e6 / triangles.max(1) as f64,
        simd: crate::shading::simd::Isa::detected().name().to_string(),
    })
}
