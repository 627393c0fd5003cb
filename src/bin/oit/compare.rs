//! `oit compare`: render a scene with several strategies, measure each
//! against the CPU A-buffer reference, and write images, error maps and
//! `report.json` into a folder; print the table.

use anyhow::{Context, Result};
use oit::compare::{self, OpacityChoice};
use oit::{Backend, RenderOptions, Strategy};
use std::path::PathBuf;

/// Arguments of `oit compare`.
#[derive(clap::Args, Debug, Clone)]
pub struct Args {
    /// A preset (`spheres`, `stack`, `cyclic`, with parameters as in
    /// `spheres:count=512`) or a `.gltf` / `.glb` file.
    #[arg(long)]
    pub scene: String,
    /// Back end of the compared runs (the reference is always the CPU).
    #[arg(long, default_value = "cpu")]
    pub backend: Backend,
    /// Strategies, comma separated (`abuffer,peel:4,wboit:fp16`); default:
    /// every entry's `compare` list of the strategy table (`oit strategies`).
    #[arg(long, value_delimiter = ',')]
    pub strategies: Option<Vec<Strategy>>,
    /// Opacity models: exact, linear or both; default: exact, plus the
    /// A-buffer with linear opacity when no strategies are given.
    #[arg(long)]
    pub opacity: Option<OpacityChoice>,
    /// Frame size, WxH.
    #[arg(long, default_value = "512x512")]
    pub size: String,
    /// Make every material translucent with this opacity in [0, 1].
    #[arg(long)]
    pub force_alpha: Option<f32>,
    /// Folder for the images and report.json (created if missing).
    #[arg(long)]
    pub out_dir: PathBuf,
    /// Render along a camera orbit turning this many degrees about the
    /// camera's up axis (first frame: the scene's own view); each run gets a
    /// temporal score, pop pixels and animations (GIF).
    #[arg(long, requires = "frames")]
    pub orbit: Option<f32>,
    /// Frames of the orbit (at least 2).
    #[arg(long, requires = "orbit")]
    pub frames: Option<u32>,
    /// Also write report.html: every run beside the reference with its error
    /// map, a sortable table, readable offline.
    #[arg(long)]
    pub html: bool,
}

/// Runs `oit compare`.
pub fn run(args: Args) -> Result<()> {
    let scene = super::load_scene(&args.scene, args.force_alpha)?;
    let (width, height) = oit::options::parse_size(&args.size)?;
    let base = RenderOptions {
        width,
        height,
        ..RenderOptions::default()
    };
    if !compare::metrics::MEASURES_FLIP {
        eprintln!("{}", super::NO_FLIP_NOTE);
    }
    let runs = compare::run_set(args.backend, args.strategies.as_deref(), args.opacity);
    let progress = |line: &str| eprintln!("{line}");
    let report = match (args.orbit, args.frames) {
        (Some(degrees), Some(frames)) => compare::run_orbit_comparison(
            &scene,
            &args.scene,
            &base,
            &runs,
            compare::orbit::Orbit { degrees, frames },
            &args.out_dir,
            progress,
        ),
        _ => compare::run_comparison(&scene, &args.scene, &base, &runs, &args.out_dir, progress),
    }
    .with_context(|| format!("comparing strategies on '{}'", args.scene))?;
    if args.html {
        let page =
            compare::html::write_compare(&report, &args.out_dir).context("writing report.html")?;
        eprintln!("wrote {}", page.display());
    }
    println!(
        "scene {} at {width}x{height}, reference: cpu abuffer exact",
        args.scene
    );
    print!("{}", compare::format_table(&report));
    println!("wrote {}", args.out_dir.display());
    Ok(())
}
