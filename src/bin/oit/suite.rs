//! `oit suite`: a suite of comparisons over scenes, sizes and views, with a
//! leaderboard; sharded (`--shard I/N`) and merged (`oit suite merge`).

use super::progress::Progress;
use anyhow::{bail, Context, Result};
use oit::compare::suite::{board, run, Shard, Suite, DEFAULT_SUITE};
use std::path::PathBuf;

/// Arguments of `oit suite`.
#[derive(clap::Args, Debug)]
#[command(args_conflicts_with_subcommands = true)]
pub struct Args {
    #[command(subcommand)]
    pub command: Option<SuiteCommand>,
    /// The suite file (.toml or .json; see the README's "Suites").
    #[arg(required_unless_present_any = ["default", "print_default", "run_case"])]
    pub file: Option<PathBuf>,
    /// Run the built-in default suite (examples/suites/default.toml).
    #[arg(long, conflicts_with = "file")]
    pub default: bool,
    /// Print the built-in default suite's file and exit.
    #[arg(long)]
    pub print_default: bool,
    /// Run only this shard of the cases, I/N (1-based): see `oit suite merge`.
    #[arg(long)]
    pub shard: Option<Shard>,
    /// Replace every size of the suite, e.g. `--sizes 64x64,128x128`.
    #[arg(long, value_delimiter = ',')]
    pub sizes: Option<Vec<String>>,
    /// Replace every back end of the suite, e.g. `--backends cpu`.
    #[arg(long, value_delimiter = ',')]
    pub backends: Option<Vec<String>>,
    /// Print the plan (cases, runs, skipped runs, estimated cost, shard of
    /// each case for --shard's N) and exit without rendering.
    #[arg(long)]
    pub plan: bool,
    /// Run every case in this process instead of a child process per case
    /// (the default, so that a GPU driver's leak or crash ends with its
    /// case).
    #[arg(long)]
    pub in_process: bool,
    /// Run one case's job file (written by the suite into its case folder)
    /// in this process: how the suite runs each case.
    #[arg(long, hide = true, requires = "out_dir")]
    pub run_case: Option<PathBuf>,
    /// Folder for shard.json, cases/ and, unsharded, the suite's files.
    #[arg(long, required_unless_present_any = ["plan", "print_default"])]
    pub out_dir: Option<PathBuf>,
}

#[derive(clap::Subcommand, Debug)]
pub enum SuiteCommand {
    /// Combine the folders of a suite's shards into the files an unsharded
    /// run writes; names every shard or case missing.
    Merge {
        /// The shards' output folders.
        #[arg(required = true)]
        dirs: Vec<PathBuf>,
        /// Folder for the merged suite.json, suite.csv, runs.csv,
        /// suite.html and cases/.
        #[arg(long)]
        out_dir: PathBuf,
    },
}

/// Runs `oit suite`.
pub fn run(args: Args) -> Result<()> {
    if let Some(SuiteCommand::Merge { dirs, out_dir }) = args.command {
        return merge(&dirs, &out_dir);
    }
    if let Some(job) = &args.run_case {
        let dir = args.out_dir.as_deref().expect("clap requires --out-dir");
        let job = run::CaseJob::read(job)?;
        run::run_job(&job, dir, &mut |line| eprintln!("{line}"))
            .with_context(|| format!("case {}", job.id))?;
        return Ok(());
    }
    if args.print_default {
        print!("{DEFAULT_SUITE}");
        return Ok(());
    }
    let mut suite = match &args.file {
        Some(f) => Suite::load(f)?,
        None => Suite::builtin_default()?,
    };
    if let Some(s) = args.sizes {
        suite.set_sizes(s)?;
    }
    if let Some(b) = args.backends {
        suite.set_backends(b)?;
    }
    let shard = args.shard.unwrap_or(Shard::WHOLE);
    if !oit::compare::metrics::MEASURES_FLIP {
        eprintln!("{}", super::NO_FLIP_NOTE);
    }
    let pb = Progress::new();
    let plan = suite.plan(|line| pb.note(line))?;
    let assignment = plan.assignment(shard.count);
    let mine: Vec<_> = plan
        .cases
        .iter()
        .zip(&assignment)
        .filter(|(_, &s)| s == shard.index)
        .map(|(c, _)| c)
        .collect();
    let runs: usize = mine.iter().map(|c| c.runs.len()).sum();
    let skipped: usize = mine
        .iter()
        .flat_map(|c| &c.skipped)
        .map(|s| s.labels.len())
        .sum();
    let cost: f64 = mine.iter().map(|c| c.cost_ms).sum();
    pb.note(&format!(
        "suite '{}' ({}), plan {}: {} cases in all; shard {shard}: {} cases, {runs} runs, {skipped} runs skipped by the plan, estimated {:.0} s",
        plan.name,
        suite.source,
        plan.digest,
        plan.cases.len(),
        mine.len(),
        cost / 1e3
    ));
    for c in &mine {
        for s in &c.skipped {
            pb.note(&format!(
                "  skipping in {}: {} ({})",
                c.id,
                s.labels.join(", "),
                s.reason
            ));
        }
    }
    if args.plan {
        println!(
            "{:<44} {:>6} {:>8} {:>10} {:>6} {:>10}  shard",
            "case", "runs", "skipped", "fragments", "depth", "est. s"
        );
        for (c, s) in plan.cases.iter().zip(&assignment) {
            println!(
                "{:<44} {:>6} {:>8} {:>10} {:>6} {:>10.1}  {s}/{}",
                c.id,
                c.runs.len(),
                c.skipped.iter().map(|s| s.labels.len()).sum::<usize>(),
                c.fragments,
                c.depth_max,
                c.cost_ms / 1e3,
                shard.count
            );
        }
        return Ok(());
    }
    let out_dir = args
        .out_dir
        .expect("clap requires --out-dir without --plan");
    let progress = |e: run::Event| match e {
        run::Event::Step {
            done,
            total,
            case,
            message,
        } => pb.bar(done, total, &format!("{case}: {message}")),
        run::Event::CaseDone {
            done,
            total,
            result,
            eta_s,
        } => {
            let skipped: usize = result.skipped.iter().map(|s| s.labels.len()).sum();
            let how = match &result.error {
                Some(e) => format!("FAILED: {e}"),
                None => format!("{} runs, {skipped} skipped", result.runs.len()),
            };
            pb.note(&format!(
                "[{done}/{total}] {} ({how}) in {:.1} s; about {} left",
                result.id,
                result.elapsed_s,
                duration(eta_s)
            ));
            pb.bar(done, total, &result.id);
        }
    };
    let record = if args.in_process {
        run::run_shard(&suite, &plan, shard, &out_dir, progress)
    } else {
        run::run_shard_with(&suite, &plan, shard, &out_dir, child_case, progress)
    };
    pb.finish();
    let record =
        record.with_context(|| format!("running shard {shard} into {}", out_dir.display()))?;
    let failed: Vec<&run::CaseResult> = record
        .results
        .iter()
        .filter(|r| r.status != run::CaseStatus::Done)
        .collect();
    if shard.count > 1 {
        eprintln!(
            "shard {shard} done in {}: {} cases ({} failed) -> {}; combine the shards with `oit suite merge DIR... --out-dir OUT`",
            duration(record.elapsed_s),
            record.results.len(),
            failed.len(),
            out_dir.join(run::SHARD_FILE).display()
        );
        if !failed.is_empty() {
            bail!(
                "{} of the shard's cases failed: {}",
                failed.len(),
                ids(&failed)
            );
        }
        return Ok(());
    }
    let (result, written) = board::merge_dirs(std::slice::from_ref(&out_dir), &out_dir)?;
    report(&result, &written)
}

/// Runs a case in a child process (`oit suite --run-case`): its job file
/// in the case's folder, its stderr lines passed on as progress (the last
/// ones kept for the error when it fails), its `report.json` read back.
fn child_case(
    job: &run::CaseJob,
    dir: &std::path::Path,
    progress: &mut dyn FnMut(&str),
) -> oit::Result<oit::compare::report::Report> {
    use std::io::BufRead;
    let failed = |message: String| oit::Error::Suite {
        source_name: job.id.clone(),
        message,
    };
    // `run_shard_with` wrote the job into the case's folder.
    let job_path = dir.join(run::JOB_FILE);
    // This very program, even when its file was replaced since it started
    // (a rebuild): Linux keeps the running image at /proc/self/exe, so every
    // case runs the build that planned the suite.
    let exe = if cfg!(target_os = "linux") && std::path::Path::new("/proc/self/exe").exists() {
        std::path::PathBuf::from("/proc/self/exe")
    } else {
        std::env::current_exe().map_err(|e| failed(format!("finding this program: {e}")))?
    };
    let mut child = std::process::Command::new(exe)
        .arg("suite")
        .arg("--run-case")
        .arg(&job_path)
        .arg("--out-dir")
        .arg(dir)
        .stdin(std::process::Stdio::null())
        .stdout(std::process::Stdio::null())
        .stderr(std::process::Stdio::piped())
        .spawn()
        .map_err(|e| failed(format!("starting the case's process: {e}")))?;
    let mut tail: std::collections::VecDeque<String> = std::collections::VecDeque::new();
    if let Some(err) = child.stderr.take() {
        for line in std::io::BufReader::new(err).lines().map_while(|l| l.ok()) {
            progress(&line);
            if tail.len() == 8 {
                tail.pop_front();
            }
            tail.push_back(line);
        }
    }
    let status = child
        .wait()
        .map_err(|e| failed(format!("waiting for the case's process: {e}")))?;
    if !status.success() {
        let last: Vec<String> = tail
            .into_iter()
            .filter(|l| !l.contains("XDG_RUNTIME_DIR"))
            .collect();
        return Err(failed(format!(
            "the case's process ended with {status}: {}",
            last.last().map(String::as_str).unwrap_or("no message")
        )));
    }
    run::read_report(dir)
}

fn ids(failed: &[&run::CaseResult]) -> String {
    failed
        .iter()
        .map(|r| r.id.as_str())
        .collect::<Vec<_>>()
        .join(", ")
}

fn merge(dirs: &[PathBuf], out_dir: &std::path::Path) -> Result<()> {
    let (result, written) =
        board::merge_dirs(dirs, out_dir).context("merging the suite's shards")?;
    eprintln!(
        "merged shards {:?} of {}",
        result.run.merged, result.run.shards
    );
    report(&result, &written)
}

/// Prints the leaderboard and the files; an error (after the files are
/// written) when anything is missing or failed.
fn report(result: &board::SuiteResult, written: &[PathBuf]) -> Result<()> {
    println!(
        "suite '{}': {} cases, reference: cpu abuffer exact; time = geometric mean over the cases",
        result.suite,
        result.cases.len()
    );
    print!("{}", board::format_board(&result.leaderboard));
    for p in written {
        println!("wrote {}", p.display());
    }
    if !result.run.missing_shards.is_empty() {
        eprintln!(
            "missing shards: {:?} of {}",
            result.run.missing_shards, result.run.shards
        );
    }
    if !result.run.incomplete_shards.is_empty() {
        eprintln!(
            "shards that stopped before their end: {:?}",
            result.run.incomplete_shards
        );
    }
    for p in &result.problems {
        eprintln!("  {p}");
    }
    if !result.problems.is_empty() {
        bail!(
            "{} of {} cases failed or are missing (named above and in suite.json's \"problems\")",
            result.problems.len(),
            result.cases.len()
        );
    }
    Ok(())
}

/// `1 min 20 s`, `45 s`.
fn duration(s: f64) -> String {
    let s = s.max(0.0).round() as u64;
    if s >= 60 {
        format!("{} min {} s", s / 60, s % 60)
    } else {
        format!("{s} s")
    }
}
