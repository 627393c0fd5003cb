//! The `oit` command line: argument parsing, progress and files only; every
//! algorithm lives in the library.

mod compare;
mod progress;
mod suite;
mod sweep;

use anyhow::{Context, Result};
use clap::{Parser, Subcommand};
use oit::scene::{presets, ShadingMode};
use oit::{Backend, OpacityModel, RenderOptions, Scene, Strategy};
use std::path::PathBuf;

#[derive(Parser)]
#[command(
    name = "oit",
    version,
    about = "Order-independent transparency: render, compare and measure compositing strategies"
)]
struct Cli {
    #[command(subcommand)]
    command: Command,
}

#[derive(Subcommand)]
enum Command {
    /// Render a scene with one strategy to a PNG (sRGB) or EXR (linear) file.
    Render(RenderArgs),
    /// List the built-in scenes and their parameters.
    Scenes,
    /// List the strategies (the strategy table): syntax, when each is
    /// exact, and which back ends have it.
    Strategies,
    /// Render a scene with several strategies and measure each against the
    /// CPU A-buffer: images, error maps, report.json and a table.
    Compare(compare::Args),
    /// Measure A-buffer throughput (fragments per second per core) against
    /// the memory bandwidth, in one run.
    Throughput(ThroughputArgs),
    /// Time every strategy and cost knob on each back end against its error:
    /// sweep.json, sweep.csv, an error-against-time plot; or, with --scale,
    /// how each strategy's time grows with the fragments.
    Sweep(sweep::Args),
    /// Run a suite of comparisons (scenes x sizes x views x strategies x
    /// back ends) with a leaderboard; `--shard I/N` runs a share of it,
    /// `oit suite merge` combines the shares.
    Suite(suite::Args),
    /// Run the extreme suite (stiff, deep, coplanar, far) against closed forms.
    Stability(StabilityArgs),
    /// Report what a scene and view need: primitive counts, depth complexity,
    /// shading in use, whether painter's order is exact, each strategy's cost.
    Analyze(AnalyzeArgs),
}

#[derive(clap::Args)]
struct ThroughputArgs {
    /// A built-in scene or a .gltf/.glb file.
    #[arg(long, default_value = "spheres")]
    scene: String,
    /// Image size WxH.
    #[arg(long, default_value = "1024x1024", value_parser = parse_size)]
    size: (u32, u32),
    /// Timed repetitions (best is kept).
    #[arg(long, default_value = "3")]
    repeat: usize,
    /// Worker threads (default: one per core).
    #[arg(long)]
    threads: Option<usize>,
}

#[derive(clap::Args)]
struct StabilityArgs {
    /// Back ends, comma separated.
    #[arg(long, default_value = "cpu", value_delimiter = ',')]
    backends: Vec<Backend>,
    /// Image size WxH (every case is uniform: small is enough).
    #[arg(long, default_value = "8x8", value_parser = parse_size)]
    size: (u32, u32),
    /// Cases to run, separated by `;` (a case's parameters use commas;
    /// default: the whole suite, `oit::stability::CASES`), e.g.
    /// `deep:layers=512;stiff:tau=1,coloured=1`.
    #[arg(long, value_delimiter = ';')]
    cases: Vec<String>,
    /// Run every planned run, however long: without it, GPU peels over
    /// `oit::stability::GPU_PEEL_DRAW_BUDGET` layer draws (the `deep` case,
    /// about 15 minutes a run on lavapipe) are skipped, said up front.
    #[arg(long)]
    full: bool,
    /// Directory for stability.json.
    #[arg(long)]
    out_dir: PathBuf,
}

#[derive(clap::Args)]
struct AnalyzeArgs {
    /// A built-in scene or a .gltf/.glb file.
    #[arg(long)]
    scene: String,
    /// Image size WxH.
    #[arg(long, default_value = "512x512", value_parser = parse_size)]
    size: (u32, u32),
    /// Make every material translucent with this opacity.
    #[arg(long)]
    force_alpha: Option<f32>,
    /// Print JSON instead of text.
    #[arg(long)]
    json: bool,
}

#[derive(clap::Args)]
struct RenderArgs {
    /// A built-in scene (`oit scenes`), with optional parameters (`spheres:count=512`), or a .gltf/.glb file.
    #[arg(long)]
    scene: String,
    /// Back end: cpu, gpu or auto.
    #[arg(long, default_value = "cpu")]
    backend: Backend,
    /// Compositing strategy, one of `oit strategies` (abuffer, peel:K, dualpeel,
    /// hybrid:K, mlab:K, fixed:L[:drop|:tail], wboit[:WEIGHT][:fp16],
    /// mboit[:MOMENTS], painter-object, painter-triangle, zbuffer, auto).
    #[arg(long, default_value = "abuffer")]
    strategy: Strategy,
    /// Opacity model: exact or linear.
    #[arg(long, default_value = "exact")]
    opacity: OpacityModel,
    /// Override every material's shading mode: flat, gouraud or phong.
    #[arg(long)]
    shading: Option<ShadingMode>,
    /// Image size WxH.
    #[arg(long, default_value = "512x512", value_parser = parse_size)]
    size: (u32, u32),
    /// Make every material translucent with this opacity.
    #[arg(long)]
    force_alpha: Option<f32>,
    /// Budget for per-frame storage (e.g. 512M, 4G): the A-buffer fails
    /// with a clear error rather than exceed it or drop fragments.
    #[arg(long, default_value = "4G", value_parser = parse_bytes)]
    max_memory: u64,
    /// Output file (.png or .exr).
    #[arg(long)]
    out: PathBuf,
    /// Time N frames after a warm-up frame in this process and print their
    /// median (0: one frame, timed as it comes). A single frame in a fresh
    /// process pays for first touching its memory; a renderer drawing
    /// frame after frame, and a peer timed the same way (`Render()` after a
    /// warm-up), does not.
    #[arg(long, default_value_t = 0)]
    repeat: usize,
}

fn parse_bytes(s: &str) -> std::result::Result<u64, String> {
    oit::options::parse_bytes(s).map_err(|e| e.to_string())
}

fn parse_size(s: &str) -> std::result::Result<(u32, u32), String> {
    oit::options::parse_size(s).map_err(|e| e.to_string())
}

/// The line a study prints up front when the build leaves FLIP out.
pub const NO_FLIP_NOTE: &str =
    "built without the `flip` feature: FLIP is not measured (absent from the JSON, empty in the CSV, `-` in tables)";

/// Loads a preset or a glTF file.
pub fn load_scene(spec: &str, force_alpha: Option<f32>) -> Result<Scene> {
    Ok(oit::scene::load_with_alpha(spec, force_alpha)?)
}

fn render(a: RenderArgs) -> Result<()> {
    let scene = load_scene(&a.scene, a.force_alpha)?;
    let opts = RenderOptions {
        backend: a.backend,
        strategy: a.strategy,
        opacity: a.opacity,
        shading: a.shading,
        width: a.size.0,
        height: a.size.1,
        max_memory: a.max_memory,
        ..RenderOptions::default()
    };
    let mut frame = oit::render(&scene, &opts)?;
    let first_ms = frame.timing.wall_ms;
    let mut times = Vec::with_capacity(a.repeat);
    for _ in 0..a.repeat {
        frame = oit::render(&scene, &opts)?;
        times.push(frame.timing.wall_ms);
    }
    let ms = if times.is_empty() {
        first_ms
    } else {
        times.sort_by(f64::total_cmp);
        times[times.len() / 2]
    };
    let timed = if times.is_empty() {
        String::new()
    } else {
        format!(
            " (median of {} frames after a warm-up frame of {first_ms:.1} ms; {:.1} to {:.1})",
            times.len(),
            times[0],
            times[times.len() - 1]
        )
    };
    if let Some(c) = &frame.auto {
        println!("auto chose {}: {}", c.chosen, c.explain);
    }
    if let Some(how) = frame.emulated {
        println!("emulated on this back end: {how} (time and storage are that mechanism's)");
    }
    frame
        .save(&a.out)
        .with_context(|| format!("writing {}", a.out.display()))?;
    let s = &frame.stats;
    println!(
        "{}: {} {} {} {}x{} in {ms:.1} ms{timed}; {} translucent fragments ({} opaque), {} layers, {} bytes of compositing storage{} -> {}",
        scene.name,
        opts.backend.name(),
        opts.strategy,
        opts.opacity.name(),
        opts.width,
        opts.height,
        s.fragments,
        s.opaque_fragments,
        s.layers,
        s.peak_bytes,
        if s.left_out > 0 { format!(", {} fragments left out", s.left_out) } else { String::new() },
        a.out.display()
    );
    Ok(())
}

fn stability(a: StabilityArgs) -> Result<()> {
    use oit::stability;
    std::fs::create_dir_all(&a.out_dir)
        .with_context(|| format!("creating {}", a.out_dir.display()))?;
    let cases: Vec<&str> = if a.cases.is_empty() {
        stability::CASES.to_vec()
    } else {
        a.cases.iter().map(String::as_str).collect()
    };
    let planned = stability::plan(&cases, &a.backends, a.full)?;
    let pb = progress::Progress::new();
    let skipped: Vec<&stability::Planned> = planned.iter().filter(|p| p.skip.is_some()).collect();
    pb.note(&format!(
        "{} runs planned ({} cases x {} back ends x {} strategies x 2 opacity models), {} skipped{}",
        planned.len(),
        cases.len(),
        a.backends.len(),
        stability::strategies().len(),
        skipped.len(),
        if skipped.is_empty() { "" } else { ":" }
    ));
    for p in &skipped {
        pb.note(&format!(
            "  skipping {} {} {} {}: {}",
            p.case,
            p.backend.name(),
            p.strategy,
            p.model.name(),
            p.skip.as_deref().unwrap_or_default()
        ));
    }
    let rows = stability::run_suite(&planned, a.size, |s| pb.step(s.done, s.total, s.message));
    pb.finish();
    let rows = rows?;
    let path = a.out_dir.join("stability.json");
    std::fs::write(&path, serde_json::to_string_pretty(&rows)?)
        .with_context(|| format!("writing {}", path.display()))?;
    println!(
        "{:<28} {:<24} {:<4} {:<7} {:>12} {:>10} {:>9}",
        "case", "strategy", "back", "opacity", "max abs err", "non-finite", "time ms"
    );
    let mut bad = 0;
    for r in &rows {
        let err = r
            .max_abs_error
            .map_or("-".to_string(), |e| format!("{e:.3e}"));
        let note = r
            .error
            .as_deref()
            .map(|e| format!("  ({e})"))
            .unwrap_or_default();
        println!(
            "{:<28} {:<24} {:<4} {:<7} {:>12} {:>10} {:>9.2}{note}",
            r.case, r.strategy, r.backend, r.opacity, err, r.non_finite, r.time_ms
        );
        bad += (r.non_finite + r.negative + r.above_one_alpha > 0) as usize;
    }
    println!(
        "{} runs, {bad} with non-finite, negative or out-of-range values -> {}",
        rows.len(),
        path.display()
    );
    if bad > 0 {
        anyhow::bail!("{bad} runs produced non-finite, negative or out-of-range values");
    }
    Ok(())
}

fn analyze(a: AnalyzeArgs) -> Result<()> {
    let scene = load_scene(&a.scene, a.force_alpha)?;
    let opts = RenderOptions {
        width: a.size.0,
        height: a.size.1,
        ..RenderOptions::default()
    };
    let an = oit::pipeline::analysis::analyze(&scene, &opts)?;
    if a.json {
        println!("{}", serde_json::to_string_pretty(&an)?);
        return Ok(());
    }
    let p = &an.primitives;
    let d = &an.depth_complexity;
    println!("{} at {}x{}", an.scene, an.width, an.height);
    println!(
        "primitives: {} opaque, {} masked, {} blended",
        p.opaque, p.masked, p.blended
    );
    println!("translucent fragments: {}", an.fragments);
    println!(
        "depth complexity: max {}, mean {:.2}, p99 {}",
        d.max, d.mean, d.p99
    );
    let hist: Vec<String> = d
        .histogram
        .iter()
        .enumerate()
        .filter(|(_, v)| **v > 0)
        .map(|(k, v)| format!("{k}:{v}"))
        .collect();
    println!("histogram (layers:pixels): {}", hist.join(" "));
    let list = |v: &[String]| {
        if v.is_empty() {
            "none".to_string()
        } else {
            v.join(", ")
        }
    };
    println!(
        "shading modes: {}; illumination: {}; unlit: {}; tangents needed: {}",
        list(&an.shading_modes),
        list(&an.illumination_models),
        an.unlit,
        an.needs_tangents
    );
    println!(
        "painter-object exact: {} ({})",
        an.painter_object.exact, an.painter_object.reason
    );
    println!(
        "painter-triangle exact: {} ({})",
        an.painter_triangle.exact, an.painter_triangle.reason
    );
    println!(
        "  {:<18} {:>14} {:>14}  passes",
        "storage", "cpu bytes", "gpu bytes"
    );
    for c in &an.costs {
        println!(
            "  {:<18} {:>14} {:>14}  {}",
            c.strategy, c.cpu_bytes, c.gpu_bytes, c.passes
        );
    }
    let choice = oit::pipeline::analysis::choose(&an, &oit::cpu::CpuRenderer::new(opts.threads)?);
    println!("auto (cpu) would run {}: {}", choice.chosen, choice.explain);
    Ok(())
}

/// Errors are printed as one line with their causes (no backtrace) and
/// the process exits with status 1.
fn main() -> std::process::ExitCode {
    match run(Cli::parse()) {
        Ok(()) => std::process::ExitCode::SUCCESS,
        Err(e) => {
            eprintln!("error: {e:#}");
            std::process::ExitCode::FAILURE
        }
    }
}

fn run(cli: Cli) -> Result<()> {
    match cli.command {
        Command::Render(a) => render(a),
        Command::Analyze(a) => analyze(a),
        Command::Compare(a) => compare::run(a),
        Command::Sweep(a) => sweep::run(a),
        Command::Stability(a) => stability(a),
        Command::Suite(a) => suite::run(a),
        Command::Throughput(a) => {
            let scene = load_scene(&a.scene, None)?;
            let opts = RenderOptions {
                width: a.size.0,
                height: a.size.1,
                threads: a.threads,
                ..RenderOptions::default()
            };
            eprintln!(
                "timing the CPU A-buffer on {} at {}x{} ({} renders, the best kept), then a copy of 256 MiB per thread",
                a.scene,
                a.size.0,
                a.size.1,
                a.repeat.max(1) + 1
            );
            let t = oit::compare::throughput::measure(&scene, &opts, a.repeat)?;
            println!("{}", serde_json::to_string_pretty(&t)?);
            println!(
                "A-buffer: {:.2e} fragments/s/core; bandwidth {:.1} GB/s over {} threads bounds it at {:.2e} fragments/s/core ({} bytes moved per fragment): {:.1}% of the bound",
                t.fragments_per_s_per_core,
                t.bandwidth_bytes_per_s / 1e9,
                t.threads,
                t.bound_fragments_per_s_per_core,
                oit::compare::throughput::BYTES_MOVED_PER_FRAGMENT,
                t.fraction_of_bound * 100.0
            );
            let s = &t.stages;
            let a = s.abuffer.unwrap_or_default();
            let thread = s.opaque_ms + s.translucent_ms;
            println!("where the best frame's {:.1} ms went (frame stages: wall ms; tile stages: thread ms summed over {} workers; lane-wise shading on {}, OIT_SIMD=scalar|sse2 to cap it):", t.abuffer_ms, t.threads, t.simd);
            let pct = |v: f64, of: f64| if of > 0.0 { 100.0 * v / of } else { 0.0 };
            println!(
                "  vertex stage  {:>9.2} ms  ({:.0} ns per triangle, {} triangles)",
                s.vertex_ms, t.ns_per_triangle, t.triangles
            );
            println!("  binning       {:>9.2} ms", s.binning_ms);
            println!("  tiles (wall)  {:>9.2} ms", s.tiles_ms);
            println!(
                "    opaque      {:>9.2} ms  {:>5.1}% of tile thread time",
                s.opaque_ms,
                pct(s.opaque_ms, thread)
            );
            println!(
                "    raster pass {:>9.2} ms  {:>5.1}%",
                a.raster_ms,
                pct(a.raster_ms, thread)
            );
            println!(
                "    place keys  {:>9.2} ms  {:>5.1}%",
                a.place_ms,
                pct(a.place_ms, thread)
            );
            println!(
                "    sort        {:>9.2} ms  {:>5.1}%",
                a.sort_ms,
                pct(a.sort_ms, thread)
            );
            println!(
                "    shade       {:>9.2} ms  {:>5.1}%",
                a.shade_ms,
                pct(a.shade_ms, thread)
            );
            println!(
                "    composite   {:>9.2} ms  {:>5.1}%",
                a.composite_ms,
                pct(a.composite_ms, thread)
            );
            println!("  gather        {:>9.2} ms", s.gather_ms);
            println!(
                "  {:.0} ns of thread time per translucent fragment ({} fragments)",
                t.ns_per_fragment, t.fragments
            );
            Ok(())
        }
        Command::Strategies => {
            use oit::strategy::{ExactWhen, Support, TABLE};
            let support = |s: Support| match s {
                Support::Native => "native".to_string(),
                Support::Emulated { how } => format!("emulated ({how})"),
                Support::Missing { why } => format!("missing ({why})"),
            };
            for e in &TABLE {
                let exact = match e.exact {
                    ExactWhen::Always => "exact",
                    ExactWhen::WithinBudget(_) => "exact within its budget",
                    ExactWhen::WhenOrdered(_) => "exact when its order is the depth order",
                    ExactWhen::NothingTranslucent => "only without translucency",
                    ExactWhen::SingleLayer => "approximate (exact for single layers)",
                };
                println!(
                    "{:<18} {}\n{:<18} {exact}; cpu {}, gpu {}",
                    e.syntax,
                    e.summary,
                    "",
                    support(e.cpu),
                    support(e.gpu)
                );
            }
            Ok(())
        }
        Command::Scenes => {
            for p in presets::PRESETS {
                let params: Vec<String> =
                    p.params.iter().map(|(k, v)| format!("{k}={v}")).collect();
                println!("{:<10} {}  [{}]", p.name, p.description, params.join(","));
            }
            Ok(())
        }
    }
}
