//! Renders a built-in scene with every strategy and prints how far each is
//! from the A-buffer: `cargo run --release --example compare_strategies -- cyclic`.

use oit::{render, RenderOptions, Strategy};

fn main() -> oit::Result<()> {
    let name = std::env::args().nth(1).unwrap_or_else(|| "cyclic".into());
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
        let max = f
            .pixels
            .iter()
            .flatten()
            .zip(truth.pixels.iter().flatten())
            .map(|(a, b)| (a - b).abs())
            .fold(0.0f32, f32::max);
        println!(
            "{:<18} {:>8.2} ms  max error {max:.4}",
            strategy.label(),
            f.timing.wall_ms
        );
    }
    truth.save(std::path::Path::new(&format!("{name}.png")))?;
    Ok(())
}
