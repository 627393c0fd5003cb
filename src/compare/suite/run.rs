//! Running one shard of a planned suite (module docs of [`super`], rules 1,
//! 3 and 4): its cases one after another, `shard.json` rewritten after
//! each.

use super::{CaseInfo, Plan, Shard, Suite, SuiteFile};
use crate::compare::report::{Report, RunReport, RunSpec};
use crate::compare::study::{write_json, Skipped};
use crate::error::{Error, Result};
use crate::options::RenderOptions;
use serde::{Deserialize, Serialize};
use std::path::Path;
use std::time::Instant;

/// File name of a shard's record.
pub const SHARD_FILE: &str = "shard.json";

/// The folder, under a shard's or a suite's output, of the cases.
pub const CASES_DIR: &str = "cases";

/// File name of a case's job, in its folder.
pub const JOB_FILE: &str = "job.json";

/// Version of the `shard.json` layout.
pub const FORMAT: u32 = 1;

/// Whether a shard ran to its end.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum ShardStatus {
    /// Still running, or stopped before its end (killed, timed out).
    Running,
    /// Every case of the shard has a result (done or failed).
    Done,
}

/// What a shard writes to `shard.json`.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct ShardRecord {
    /// [`FORMAT`].
    pub format: u32,
    /// The suite's name.
    pub suite: String,
    /// Where the suite came from.
    pub source: String,
    /// [`Plan::digest`]: shards merge only with shards of the same plan.
    pub digest: String,
    /// Which shard this is.
    pub shard: Shard,
    /// Whether it ran to its end.
    pub status: ShardStatus,
    /// The suite file as planned.
    pub spec: SuiteFile,
    /// Every case of the plan (all shards'), in order.
    pub cases: Vec<CaseInfo>,
    /// The shard (1-based) of each case.
    pub assignment: Vec<u32>,
    /// This shard's finished cases, in order.
    pub results: Vec<CaseResult>,
    /// Seconds since the shard started.
    pub elapsed_s: f64,
}

/// How a case ended.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum CaseStatus {
    /// Its comparison finished.
    Done,
    /// Its comparison failed (`error` says how).
    Failed,
    /// No result: its shard was not merged or stopped first.
    Missing,
}

/// A finished case.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct CaseResult {
    /// The case's id.
    pub id: String,
    /// Done or failed.
    pub status: CaseStatus,
    /// Why it failed.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub error: Option<String>,
    /// Wall-clock seconds of the case.
    pub elapsed_s: f64,
    /// Its runs as its `report.json` has them.
    pub runs: Vec<RunReport>,
    /// Runs left out: by the plan, and those the back end does not support.
    pub skipped: Vec<Skipped>,
}

/// What a running shard tells its caller.
#[derive(Clone, Copy, Debug)]
pub enum Event<'a> {
    /// A step inside a case (the comparison's own lines).
    Step {
        /// Cases of the shard finished so far.
        done: usize,
        /// Cases of the shard.
        total: usize,
        /// The case.
        case: &'a str,
        /// What is happening.
        message: &'a str,
    },
    /// A case finished.
    CaseDone {
        /// Cases of the shard finished, this one included.
        done: usize,
        /// Cases of the shard.
        total: usize,
        /// The case's result.
        result: &'a CaseResult,
        /// Estimated seconds left: elapsed times the estimated cost left
        /// over the estimated cost done.
        eta_s: f64,
    },
}

/// Runs shard `shard` of `plan` (of `suite`) into `out_dir`, every case in
/// this process ([`run_job`]): see [`run_shard_with`].
pub fn run_shard(
    suite: &Suite,
    plan: &Plan,
    shard: Shard,
    out_dir: &Path,
    progress: impl FnMut(Event),
) -> Result<ShardRecord> {
    run_shard_with(
        suite,
        plan,
        shard,
        out_dir,
        |job, dir, p| run_job(job, dir, p),
        progress,
    )
}

/// Runs shard `shard` of `plan` (of `suite`) into `out_dir`: writes
/// `shard.json` before the first case and after each, and every case's
/// comparison into `cases/<id>/` through `runner` (given the case's
/// [`CaseJob`], its folder and a progress sink; [`run_job`] in this
/// process, or anything that leaves the same `report.json`: the CLI runs
/// each case in a child process, so that a driver's leak or crash ends
/// with its case). A failed case is recorded and the shard goes on; only a
/// file that cannot be written ends it early.
pub fn run_shard_with(
    suite: &Suite,
    plan: &Plan,
    shard: Shard,
    out_dir: &Path,
    mut runner: impl FnMut(&CaseJob, &Path, &mut dyn FnMut(&str)) -> Result<Report>,
    mut progress: impl FnMut(Event),
) -> Result<ShardRecord> {
    let assignment = plan.assignment(shard.count);
    let mine: Vec<usize> = (0..plan.cases.len())
        .filter(|&i| assignment[i] == shard.index)
        .collect();
    std::fs::create_dir_all(out_dir.join(CASES_DIR)).map_err(|source| Error::Io {
        path: out_dir.join(CASES_DIR),
        source,
    })?;
    let start = Instant::now();
    let mut record = ShardRecord {
        format: FORMAT,
        suite: plan.name.clone(),
        source: suite.source.clone(),
        digest: plan.digest.clone(),
        shard,
        status: ShardStatus::Running,
        spec: suite.file.clone(),
        cases: plan.cases.iter().map(super::Case::info).collect(),
        assignment,
        results: Vec::new(),
        elapsed_s: 0.0,
    };
    write_record(out_dir, &record)?;
    let total_cost: f64 = mine.iter().map(|&i| plan.cases[i].cost_ms).sum();
    let mut done_cost = 0.0;
    for (k, &i) in mine.iter().enumerate() {
        let case = &plan.cases[i];
        let case_start = Instant::now();
        let dir = out_dir.join(CASES_DIR).join(&case.id);
        let job = CaseJob::of(suite, case);
        // Every case folder records what it ran (and a child process reads
        // it from there).
        std::fs::create_dir_all(&dir).map_err(|source| Error::Io {
            path: dir.clone(),
            source,
        })?;
        job.write(&dir.join(JOB_FILE))?;
        let mut step = |m: &str| {
            progress(Event::Step {
                done: k,
                total: mine.len(),
                case: &case.id,
                message: m,
            })
        };
        let outcome = runner(&job, &dir, &mut step);
        let mut skipped = case.skipped.clone();
        let result = match outcome {
            Ok(report) => {
                skipped.extend(report.skipped);
                CaseResult {
                    id: case.id.clone(),
                    status: CaseStatus::Done,
                    error: None,
                    elapsed_s: case_start.elapsed().as_secs_f64(),
                    runs: report.runs,
                    skipped,
                }
            }
            Err(e) => CaseResult {
                id: case.id.clone(),
                status: CaseStatus::Failed,
                error: Some(e.to_string()),
                elapsed_s: case_start.elapsed().as_secs_f64(),
                runs: Vec::new(),
                skipped,
            },
        };
        done_cost += case.cost_ms;
        let elapsed = start.elapsed().as_secs_f64();
        record.results.push(result);
        record.elapsed_s = elapsed;
        if k + 1 == mine.len() {
            record.status = ShardStatus::Done;
        }
        write_record(out_dir, &record)?;
        let eta_s = if done_cost > 0.0 {
            elapsed * (total_cost - done_cost).max(0.0) / done_cost
        } else {
            0.0
        };
        progress(Event::CaseDone {
            done: k + 1,
            total: mine.len(),
            result: record.results.last().expect("just pushed"),
            eta_s,
        });
    }
    record.status = ShardStatus::Done;
    record.elapsed_s = start.elapsed().as_secs_f64();
    write_record(out_dir, &record)?;
    Ok(record)
}

/// Everything one case's comparison needs, apart from the plan: what a
/// child process is given (`oit suite --run-case JOB`).
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct CaseJob {
    /// The case's id.
    pub id: String,
    /// The scene as the suite writes it (the report's name for it).
    pub scene: String,
    /// Where it loads from: a glTF path resolved against the suite's
    /// folder, or the preset spec.
    pub scene_source: String,
    /// Make every material translucent with this opacity.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub force_alpha: Option<f32>,
    /// Frame width.
    pub width: u32,
    /// Frame height.
    pub height: u32,
    /// Degrees the camera is turned about its up axis.
    pub view_degrees: f32,
    /// The runs.
    pub runs: Vec<super::PlannedRun>,
    /// Whether to write the case's `report.html`.
    pub html: bool,
}

impl CaseJob {
    /// The job of `case` of `suite`.
    pub fn of(suite: &Suite, case: &super::Case) -> CaseJob {
        let info = case.info();
        CaseJob {
            id: case.id.clone(),
            scene: case.scene.clone(),
            scene_source: suite.scene_source(&case.scene),
            force_alpha: case.force_alpha,
            width: case.width,
            height: case.height,
            view_degrees: case.view_degrees,
            runs: info.runs,
            html: suite.file.html,
        }
    }

    /// Reads a job file, the error naming it.
    pub fn read(path: &Path) -> Result<CaseJob> {
        let text = std::fs::read_to_string(path).map_err(|source| Error::Io {
            path: path.to_owned(),
            source,
        })?;
        serde_json::from_str(&text).map_err(|e| Error::Suite {
            source_name: path.display().to_string(),
            message: format!("not a case job: {e}"),
        })
    }

    /// Writes the job to `path`.
    pub fn write(&self, path: &Path) -> Result<()> {
        write_json(path, self)
    }
}

/// Runs one case's comparison into `dir` in this process (and its
/// `report.html` where the job asks for it); `report.json` is written
/// there.
pub fn run_job(job: &CaseJob, dir: &Path, progress: &mut dyn FnMut(&str)) -> Result<Report> {
    let mut scene = crate::scene::load_with_alpha(&job.scene_source, job.force_alpha)?;
    scene.camera = Some(crate::compare::orbit::turned(
        &scene.camera_or_framing(),
        job.view_degrees,
    ));
    let base = RenderOptions {
        width: job.width,
        height: job.height,
        ..RenderOptions::default()
    };
    let runs = job
        .runs
        .iter()
        .map(|r| {
            let spec = |e: Error| Error::Suite {
                source_name: job.id.clone(),
                message: format!("run '{}': {e}", r.label),
            };
            Ok(RunSpec {
                label: r.label.clone(),
                backend: r.backend.parse().map_err(spec)?,
                strategy: r.strategy.parse().map_err(spec)?,
                opacity: r.opacity.parse().map_err(spec)?,
            })
        })
        .collect::<Result<Vec<_>>>()?;
    let report =
        crate::compare::run_comparison(&scene, &job.scene, &base, &runs, dir, |m| progress(m))?;
    if job.html {
        crate::compare::html::write_compare(&report, dir)?;
    }
    Ok(report)
}

/// Reads the `report.json` a case left in `dir`.
pub fn read_report(dir: &Path) -> Result<Report> {
    let path = dir.join("report.json");
    let text = std::fs::read_to_string(&path).map_err(|source| Error::Io {
        path: path.clone(),
        source,
    })?;
    serde_json::from_str(&text).map_err(|e| Error::Suite {
        source_name: path.display().to_string(),
        message: format!("not a report: {e}"),
    })
}

/// Writes `shard.json` through a temporary file and a rename, so that a
/// shard killed while writing leaves the previous record whole.
fn write_record(out_dir: &Path, record: &ShardRecord) -> Result<()> {
    let tmp = out_dir.join(format!("{SHARD_FILE}.tmp"));
    write_json(&tmp, record)?;
    let path = out_dir.join(SHARD_FILE);
    std::fs::rename(&tmp, &path).map_err(|source| Error::Io { path, source })
}

/// Reads a shard folder's `shard.json`, the error naming the folder.
pub fn read_record(dir: &Path) -> Result<ShardRecord> {
    let path = dir.join(SHARD_FILE);
    let text = std::fs::read_to_string(&path).map_err(|source| Error::Io {
        path: path.clone(),
        source,
    })?;
    let record: ShardRecord = serde_json::from_str(&text).map_err(|e| Error::Suite {
        source_name: path.display().to_string(),
        message: format!("not a shard record: {e}"),
    })?;
    if record.format != FORMAT {
        return Err(Error::Suite {
            source_name: path.display().to_string(),
            message: format!(
                "shard record format {} (this oit reads {FORMAT})",
                record.format
            ),
        });
    }
    Ok(record)
}
