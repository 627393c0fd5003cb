//! Renders a built-in scene with every strategy and prints how far each is
//! from the A-buffer:
//! `cargo run --release --example compare_strategies -- cyclic [OUT_DIR]`.
//! The A-buffer image is written to `OUT_DIR/<scene>.png`, by default
//! `target/examples-out/` (never the working folder).

use oit::{render, RenderOptions, Strategy};
use std::path::PathBuf;

fn main() -> oit::Result<()> {
    let mut args = std::env::args().skip(1);
    let name = args.next().unwrap_or_else(|| "cyclic".into());
    let out_dir = args
        .next()
        .map_or_else(|| PathBuf::from("target/examples-out"), PathBuf::from);
    let scene = oit::scene::presets::build(&name)?;
    let opts = |strategy| RenderOptions {
        strategy,
        width: 256,
        height: 256,
        ..RenderOptions::default()
    };
    let truth = render(&scene, &opts(Strategy::ABuffer))?;
    println!(
        "{name}: {} translucent fragments, depth complexity {}",
        truth.stats.fragments, truth.stats.layers
    );
    for strategy in Strategy::DEFAULT_SET {
        let f = render(&scene, &opts(strategy))?;
        // A NaN counts as an infinite error (`f32::max` would drop it).
        let max = f
            .pixels
            .iter()
            .flatten()
            .zip(truth.pixels.iter().flatten())
            .map(|(a, b)| (a - b).abs())
            .map(|d| if d.is_nan() { f32::INFINITY } else { d })
            .fold(0.0f32, f32::max);
        println!(
            "{:<18} {:>8.2} ms  max error {max:.4}",
            strategy.label(),
            f.timing.wall_ms
        );
    }
    std::fs::create_dir_all(&out_dir).map_err(|source| oit::Error::Io {
        path: out_dir.clone(),
        source,
    })?;
    let path = out_dir.join(format!("{name}.png"));
    truth.save(&path)?;
    println!("wrote {}", path.display());
    Ok(())
}
