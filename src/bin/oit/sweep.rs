//! `oit sweep`: time every strategy and cost knob on each back end, measure
//! each against the CPU A-buffer, and write `sweep.json`, `sweep.csv` and
//! the error-against-time plot (`sweep.svg`, `sweep.png`); with
//! `--scale PARAM=V1,V2,...`, a scaling study instead (`scale.*`).

use super::progress::Progress;
use anyhow::{Context, Result};
use oit::compare::scale::{self, SIZE_PARAM};
use oit::compare::study::{Step, DRAWS_PLOTS};
use oit::compare::sweep;
use oit::{Backend, RenderOptions};
use std::path::PathBuf;

/// Arguments of `oit sweep`.
#[derive(clap::Args, Debug, Clone)]
pub struct Args {
    /// A preset (`spheres`, `stack:layers=64`...) or a `.gltf` / `.glb` file
    /// (files only with `--scale size=...`).
    #[arg(long)]
    pub scene: String,
    /// Back ends, comma separated; one that cannot run is reported as skipped.
    #[arg(long, default_value = "cpu", value_delimiter = ',')]
    pub backends: Vec<Backend>,
    /// Frame size, WxH.
    #[arg(long, default_value = "512x512")]
    pub size: String,
    /// Timed renders per run, after one warm-up (the median is reported).
    #[arg(long, default_value_t = 3)]
    pub repeat: usize,
    /// Make every material translucent with this opacity in [0, 1].
    #[arg(long)]
    pub force_alpha: Option<f32>,
    /// Scaling study: vary a preset parameter, or `size` (square frames),
    /// e.g. `count=8,27,64` for spheres or `layers=4,16,64` for stack.
    #[arg(long)]
    pub scale: Option<String>,
    /// Folder for the files (created if missing).
    #[arg(long)]
    pub out_dir: PathBuf,
    /// Also write report.html (a sweep only, not with --scale): the plot
    /// and a sortable table of every run, readable offline.
    #[arg(long, conflicts_with = "scale")]
    pub html: bool,
}

/// Feeds library progress to the bar or the lines.
fn on_step(pb: &Progress) -> impl FnMut(Step<'_>) + '_ {
    move |s| pb.step(s.done, s.total, s.message)
}

/// Says up front what the run leaves out: plots and FLIP, when the build
/// lacks their features.
fn plot_note(pb: &Progress, stem: &str) {
    if !oit::compare::metrics::MEASURES_FLIP && stem == "sweep" {
        pb.note(super::NO_FLIP_NOTE);
    }
    if !DRAWS_PLOTS {
        pb.note(&format!(
            "built without the `plots` feature: no {stem}.svg or {stem}.png"
        ));
    }
}

/// Runs `oit sweep`.
pub fn run(args: Args) -> Result<()> {
    let (width, height) = oit::options::parse_size(&args.size)?;
    let base = RenderOptions {
        width,
        height,
        ..RenderOptions::default()
    };
    // A bar on a terminal, a line per run otherwise.
    let pb = Progress::new();
    if let Some(spec) = &args.scale {
        let (param, values) = scale::parse_scale(spec)?;
        plot_note(&pb, "scale");
        let force_alpha = args.force_alpha;
        let study = scale::run_scale(
            &args.scene,
            &param,
            &values,
            &base,
            &args.backends,
            args.repeat,
            |s| {
                super::load_scene(s, force_alpha).map_err(|e| oit::Error::InvalidOption {
                    option: "scene",
                    message: format!("{e:#}"),
                })
            },
            on_step(&pb),
        )
        .with_context(|| format!("scaling '{}' by {param}", args.scene));
        pb.finish();
        let study = study?;
        let files = study.write(&args.out_dir)?;
        let size_note = if param == SIZE_PARAM {
            String::new()
        } else {
            format!(" at {width}x{height}")
        };
        println!(
            "scene {} scaled by {param}{size_note}, median of {} renders (ms):",
            args.scene, args.repeat
        );
        print!("{}", scale::format_scale_table(&study));
        for f in files {
            println!("wrote {}", f.display());
        }
        return Ok(());
    }
    let scene = super::load_scene(&args.scene, args.force_alpha)?;
    plot_note(&pb, "sweep");
    let result = sweep::run_sweep(
        &scene,
        &args.scene,
        &base,
        &args.backends,
        args.repeat,
        on_step(&pb),
    )
    .with_context(|| format!("sweeping strategies on '{}'", args.scene));
    pb.finish();
    let result = result?;
    let mut files = result.write(&args.out_dir)?;
    if args.html {
        files.push(
            oit::compare::html::write_sweep(&result, &args.out_dir)
                .context("writing report.html")?,
        );
    }
    println!(
        "scene {} at {width}x{height}, depth complexity {}, median of {} renders; reference: cpu abuffer exact; * = Pareto front",
        args.scene, result.depth_complexity, args.repeat
    );
    print!("{}", sweep::format_sweep_table(&result));
    for f in files {
        println!("wrote {}", f.display());
    }
    Ok(())
}
