//! The `oit` command line (stub for testing `oit compare`; the real one is written elsewhere).

mod compare;

use clap::Parser;

/// oit: order-independent transparency, measured.
#[derive(Parser)]
enum Cli {
    /// Compare strategies against the A-buffer reference.
    Compare(compare::Args),
}

fn main() -> anyhow::Result<()> {
    match Cli::parse() {
        Cli::Compare(args) => compare::run(args),
    }
}
