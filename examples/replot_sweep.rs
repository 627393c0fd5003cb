//! Redraws a sweep's plots (`sweep.svg`, `sweep.png`) and `sweep.csv` from
//! its `sweep.json`, without rendering again: for a sweep that took minutes
//! when only the plotting changed.
//!
//! ```sh
//! cargo run --release --example replot_sweep -- out/sweep
//! ```

use anyhow::{Context, Result};
use oit::compare::sweep::Sweep;
use std::path::PathBuf;

fn main() -> Result<()> {
    let dir: PathBuf = std::env::args()
        .nth(1)
        .context("usage: replot_sweep DIR (a folder holding sweep.json)")?
        .into();
    let json = dir.join("sweep.json");
    let text =
        std::fs::read_to_string(&json).with_context(|| format!("reading {}", json.display()))?;
    let sweep: Sweep =
        serde_json::from_str(&text).with_context(|| format!("parsing {}", json.display()))?;
    for path in sweep.write(&dir)? {
        println!("wrote {}", path.display());
    }
    Ok(())
}
