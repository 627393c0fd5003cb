//! Progress of a long subcommand on stderr: indicatif's bar on a terminal,
//! and off a terminal (a pipe, a log file) one plain line per step, so that
//! a run whose output is captured still says what it is doing.

use indicatif::{ProgressBar, ProgressDrawTarget, ProgressStyle};
use std::io::IsTerminal;

/// Where a subcommand reports its steps.
pub enum Progress {
    /// A bar on the terminal.
    Bar(ProgressBar),
    /// One line per step.
    Lines,
}

impl Progress {
    /// A bar when stderr is a terminal, lines otherwise.
    pub fn new() -> Progress {
        if std::io::stderr().is_terminal() {
            let pb = ProgressBar::with_draw_target(Some(0), ProgressDrawTarget::stderr());
            pb.set_style(
                ProgressStyle::with_template("{bar:40} {pos}/{len} {elapsed} {msg}")
                    .expect("static template"),
            );
            Progress::Bar(pb)
        } else {
            Progress::Lines
        }
    }

    /// Step `done` of `total` starts (or, at `done == total`, all are done).
    pub fn step(&self, done: usize, total: usize, message: &str) {
        match self {
            Progress::Bar(pb) => {
                pb.set_length(total as u64);
                pb.set_position(done as u64);
                pb.set_message(message.to_string());
            }
            Progress::Lines if done < total => eprintln!("[{}/{total}] {message}", done + 1),
            Progress::Lines => eprintln!("[{total}/{total}] {message}"),
        }
    }

    /// Moves the bar, where there is one; says nothing off a terminal (for
    /// steps too fine for a line each).
    pub fn bar(&self, done: usize, total: usize, message: &str) {
        if let Progress::Bar(pb) = self {
            pb.set_length(total as u64);
            pb.set_position(done as u64);
            pb.set_message(message.to_string());
        }
    }

    /// A note above the bar, or a line.
    pub fn note(&self, line: &str) {
        match self {
            Progress::Bar(pb) => pb.println(line),
            Progress::Lines => eprintln!("{line}"),
        }
    }

    /// Clears the bar.
    pub fn finish(&self) {
        if let Progress::Bar(pb) = self {
            pb.finish_and_clear();
        }
    }
}
