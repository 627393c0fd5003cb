//! The suite's result: shards merged ([`merge`], [`merge_dirs`]), the
//! leaderboard ([`leaderboard`]) and the files (`suite.json`, `suite.csv`,
//! `runs.csv`, `suite.html`: [`write`]).
//!
//! # The leaderboard
//!
//! One row per (back end, strategy, opacity model), in the order the plan
//! first meets them, over the cases where it ran:
//!
//! | column | meaning |
//! |---|---|
//! | `cases` | cases where it ran |
//! | `skipped` | cases that left it out (plan budget, or unsupported) |
//! | `failed` | cases planned with it that failed or are missing |
//! | `time_geomean_ms` | geometric mean of its `time_ms` (each at least 1 µs) |
//! | `rmse_mean`, `rmse_worst`, `rmse_worst_case` | mean and largest RMSE, and the case of the largest (the first such; null when the largest is 0) |
//! | `flip_mean`, `flip_worst`, `flip_worst_case` | the same of mean FLIP (absent without the `flip` feature) |
//! | `bytes_per_pixel` | mean over its cases of `peak_bytes` / pixels |
//! | `overflow`, `left_out`, `saturated_pixels`, `underflow_pixels`, `guarded_pixels`, `non_finite` | totals over its cases |
//! | `exact` | cases with no bad pixel (every channel within 1/255) and no non-finite value |
//! | `bit_exact` | cases with `max_abs` 0 and no non-finite value |
//!
//! Everything but the times is a function of the cases' results in plan
//! order, so a merged suite equals the unsharded one apart from times and
//! the `run` bookkeeping (which shard ran what, how long).

use super::run::{read_record, CaseResult, CaseStatus, ShardRecord, ShardStatus, CASES_DIR};
use super::{CaseInfo, SuiteFile};
use crate::compare::report::RunMeasures;
use crate::compare::study::{csv, csv_cell, csv_opt, write_file, write_json};
use crate::error::{Error, Result};
use serde::{Deserialize, Serialize};
use std::path::{Path, PathBuf};

/// `suite.json`.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct SuiteResult {
    /// The suite's name.
    pub suite: String,
    /// Where the suite came from.
    pub source: String,
    /// The plan's digest.
    pub digest: String,
    /// Whether every case has a result (done or failed).
    pub complete: bool,
    /// Cases that failed or are missing, by id.
    pub problems: Vec<String>,
    /// The suite file as planned.
    pub spec: SuiteFile,
    /// Every case in plan order.
    pub cases: Vec<CaseEntry>,
    /// One row per back end, strategy and opacity model.
    pub leaderboard: Vec<BoardRow>,
    /// Which shards ran what: the only part besides times that differs
    /// between an unsharded and a merged result.
    pub run: RunInfo,
}

/// A case of `suite.json`: its plan and its result.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct CaseEntry {
    /// The plan.
    #[serde(flatten)]
    pub info: CaseInfo,
    /// Done, failed or missing.
    pub status: CaseStatus,
    /// Why it failed or is missing.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub error: Option<String>,
    /// Its `report.json`, relative to the suite's folder (absent when
    /// missing or failed).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub report: Option<String>,
    /// Its runs' measures.
    pub runs: Vec<RunMeasures>,
    /// Runs left out, and why.
    pub skipped: Vec<crate::compare::study::Skipped>,
}

/// The shards behind a result.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct RunInfo {
    /// Shards the suite was split into.
    pub shards: u32,
    /// The shards merged (1-based).
    pub merged: Vec<u32>,
    /// Shards not among the merged folders.
    pub missing_shards: Vec<u32>,
    /// Shards whose record says they stopped before their end.
    pub incomplete_shards: Vec<u32>,
    /// The shard of each case, in plan order.
    pub case_shard: Vec<u32>,
    /// Seconds each case took (null where it has no result).
    pub case_elapsed_s: Vec<Option<f64>>,
    /// Each merged shard's seconds, in `merged` order.
    pub shard_elapsed_s: Vec<f64>,
}

/// A leaderboard row (module docs).
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct BoardRow {
    /// Back end name.
    pub backend: String,
    /// Strategy label.
    pub strategy: String,
    /// Opacity model name.
    pub opacity: String,
    /// Cases where it ran.
    pub cases: u32,
    /// Cases that left it out.
    pub skipped: u32,
    /// Cases planned with it that failed or are missing.
    pub failed: u32,
    /// Geometric mean time, ms (null when it never ran).
    pub time_geomean_ms: Option<f64>,
    /// Mean RMSE.
    pub rmse_mean: Option<f64>,
    /// Largest RMSE.
    pub rmse_worst: Option<f64>,
    /// Case of the largest RMSE.
    pub rmse_worst_case: Option<String>,
    /// Mean FLIP.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub flip_mean: Option<f64>,
    /// Largest mean FLIP.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub flip_worst: Option<f64>,
    /// Case of the largest mean FLIP.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub flip_worst_case: Option<String>,
    /// Mean bytes of compositing storage per pixel.
    pub bytes_per_pixel: Option<f64>,
    /// Fragments merged, tailed or dropped, summed.
    pub overflow: u64,
    /// Fragments left out, summed.
    pub left_out: u64,
    /// Saturated pixels, summed.
    pub saturated_pixels: u64,
    /// Underflow pixels, summed.
    pub underflow_pixels: u64,
    /// Guarded pixels, summed.
    pub guarded_pixels: u64,
    /// Non-finite channel values, summed.
    pub non_finite: u64,
    /// Cases within 1/255 everywhere, all finite.
    pub exact: u32,
    /// Cases equal to the reference, all finite.
    pub bit_exact: u32,
}

/// The leaderboard over `cases` (module docs).
pub fn leaderboard(cases: &[CaseEntry]) -> Vec<BoardRow> {
    type Key = (String, String, String);
    let mut keys: Vec<Key> = Vec::new();
    let mut add_key = |k: Key| {
        if !keys.contains(&k) {
            keys.push(k);
        }
    };
    for c in cases {
        for r in &c.info.runs {
            add_key((r.backend.clone(), r.strategy.clone(), r.opacity.clone()));
        }
        for r in &c.runs {
            add_key((r.backend.clone(), r.strategy.clone(), r.opacity.clone()));
        }
        for s in &c.skipped {
            for l in &s.labels {
                if let Some(k) = key_of_label(l, &s.backend) {
                    add_key(k);
                }
            }
        }
    }
    keys.into_iter()
        .map(|(backend, strategy, opacity)| {
            let is = |b: &str, s: &str, o: &str| b == backend && s == strategy && o == opacity;
            let mut row = BoardRow {
                backend: backend.clone(),
                strategy: strategy.clone(),
                opacity: opacity.clone(),
                cases: 0,
                skipped: 0,
                failed: 0,
                time_geomean_ms: None,
                rmse_mean: None,
                rmse_worst: None,
                rmse_worst_case: None,
                flip_mean: None,
                flip_worst: None,
                flip_worst_case: None,
                bytes_per_pixel: None,
                overflow: 0,
                left_out: 0,
                saturated_pixels: 0,
                underflow_pixels: 0,
                guarded_pixels: 0,
                non_finite: 0,
                exact: 0,
                bit_exact: 0,
            };
            let (mut log_t, mut rmse, mut flip, mut flips, mut bpp) = (0.0, 0.0, 0.0, 0u32, 0.0);
            for c in cases {
                let skipped_here = c.skipped.iter().any(|s| {
                    s.labels.iter().any(|l| {
                        key_of_label(l, &s.backend).is_some_and(|(b, st, o)| is(&b, &st, &o))
                    })
                });
                if skipped_here {
                    row.skipped += 1;
                    continue;
                }
                if c.status != CaseStatus::Done {
                    if c.info
                        .runs
                        .iter()
                        .any(|r| is(&r.backend, &r.strategy, &r.opacity))
                    {
                        row.failed += 1;
                    }
                    continue;
                }
                let Some(m) = c
                    .runs
                    .iter()
                    .find(|m| is(&m.backend, &m.strategy, &m.opacity))
                else {
                    continue;
                };
                row.cases += 1;
                log_t += m.time_ms.max(1e-3).ln();
                rmse += m.rmse;
                // The worst case is named only where it is wrong at all.
                if row.rmse_worst.is_none_or(|w| m.rmse > w) {
                    row.rmse_worst = Some(m.rmse);
                    row.rmse_worst_case = (m.rmse > 0.0).then(|| c.info.id.clone());
                }
                if let Some(f) = m.flip {
                    flip += f;
                    flips += 1;
                    if row.flip_worst.is_none_or(|w| f > w) {
                        row.flip_worst = Some(f);
                        row.flip_worst_case = (f > 0.0).then(|| c.info.id.clone());
                    }
                }
                bpp += m.peak_bytes as f64 / (f64::from(c.info.width) * f64::from(c.info.height));
                row.overflow += m.overflow;
                row.left_out += m.left_out;
                row.saturated_pixels += m.saturated_pixels;
                row.underflow_pixels += m.underflow_pixels;
                row.guarded_pixels += m.guarded_pixels;
                row.non_finite += m.non_finite;
                row.exact += u32::from(m.bad_pixels == 0 && m.non_finite == 0);
                row.bit_exact += u32::from(m.max_abs == 0.0 && m.non_finite == 0);
            }
            if row.cases > 0 {
                let n = f64::from(row.cases);
                row.time_geomean_ms = Some((log_t / n).exp());
                row.rmse_mean = Some(rmse / n);
                row.bytes_per_pixel = Some(bpp / n);
            }
            if flips > 0 {
                row.flip_mean = Some(flip / f64::from(flips));
            }
            row
        })
        .collect()
}

/// The key of a run label `<strategy>-<opacity>@<backend>`.
fn key_of_label(label: &str, backend: &str) -> Option<(String, String, String)> {
    let (run, b) = label.rsplit_once('@')?;
    let (strategy, opacity) = run.rsplit_once('-')?;
    (b == backend).then(|| (b.to_string(), strategy.to_string(), opacity.to_string()))
}

/// Merges shard records of one plan into the suite's result (module docs
/// of [`super`], rule 5). Errors when the records are of different plans,
/// when two are the same shard, or when none is given.
pub fn merge(records: &[ShardRecord]) -> Result<SuiteResult> {
    let first = records.first().ok_or_else(|| Error::Suite {
        source_name: "merge".into(),
        message: "no shard records to merge".into(),
    })?;
    let n = first.shard.count;
    for r in records {
        // A record is a file a person may have edited: check what indexing
        // below relies on.
        let bad = |m: String| Error::Suite {
            source_name: format!("shard {}", r.shard),
            message: m,
        };
        if r.shard.index == 0 || r.shard.index > r.shard.count {
            return Err(bad("its index is not in 1..=count".into()));
        }
        if r.assignment.len() != r.cases.len()
            || r.assignment.iter().any(|&s| s == 0 || s > r.shard.count)
        {
            return Err(bad(format!(
                "its assignment ({} entries) does not give each of its {} cases a shard in 1..={}",
                r.assignment.len(),
                r.cases.len(),
                r.shard.count
            )));
        }
    }
    let mut by_index: Vec<Option<&ShardRecord>> = vec![None; n as usize];
    for r in records {
        if r.digest != first.digest || r.shard.count != n {
            return Err(Error::Suite {
                source_name: "merge".into(),
                message: format!(
                    "shard {} (plan {}) and shard {} (plan {}) are not of the same suite plan: run every shard with the same suite file, options and oit build",
                    r.shard, r.digest, first.shard, first.digest
                ),
            });
        }
        let slot = &mut by_index[r.shard.index as usize - 1];
        if slot.is_some() {
            return Err(Error::Suite {
                source_name: "merge".into(),
                message: format!("shard {} is given twice", r.shard),
            });
        }
        *slot = Some(r);
    }
    let missing_shards: Vec<u32> = (1..=n)
        .filter(|&i| by_index[i as usize - 1].is_none())
        .collect();
    let merged: Vec<u32> = (1..=n)
        .filter(|&i| by_index[i as usize - 1].is_some())
        .collect();
    let incomplete_shards: Vec<u32> = merged
        .iter()
        .copied()
        .filter(|&i| by_index[i as usize - 1].is_some_and(|r| r.status != ShardStatus::Done))
        .collect();
    let mut cases = Vec::with_capacity(first.cases.len());
    let mut problems = Vec::new();
    let mut case_elapsed_s = Vec::with_capacity(first.cases.len());
    for (info, &shard) in first.cases.iter().zip(&first.assignment) {
        let record = by_index[shard as usize - 1];
        let result: Option<&CaseResult> =
            record.and_then(|r| r.results.iter().find(|c| c.id == info.id));
        let entry = match result {
            Some(r) => CaseEntry {
                info: info.clone(),
                status: r.status,
                error: r.error.clone(),
                report: (r.status == CaseStatus::Done)
                    .then(|| format!("{CASES_DIR}/{}/report.json", info.id)),
                runs: r.runs.iter().map(|x| x.measures.clone()).collect(),
                skipped: r.skipped.clone(),
            },
            None => CaseEntry {
                info: info.clone(),
                status: CaseStatus::Missing,
                error: Some(match record {
                    None => format!("shard {shard}/{n} was not among the merged folders"),
                    Some(r) if r.status == ShardStatus::Running => format!(
                        "shard {shard}/{n} stopped before this case (its shard.json says running: killed, timed out or still running)"
                    ),
                    Some(_) => format!(
                        "shard {shard}/{n} says it is done but has no result for this case (its shard.json was edited or truncated)"
                    ),
                }),
                report: None,
                runs: Vec::new(),
                skipped: info.skipped.clone(),
            },
        };
        if entry.status != CaseStatus::Done {
            problems.push(format!(
                "{} {}: {}",
                entry.info.id,
                match entry.status {
                    CaseStatus::Failed => "failed",
                    _ => "missing",
                },
                entry.error.as_deref().unwrap_or("")
            ));
        }
        case_elapsed_s.push(result.map(|r| r.elapsed_s));
        cases.push(entry);
    }
    let complete = cases.iter().all(|c| c.status != CaseStatus::Missing);
    Ok(SuiteResult {
        suite: first.suite.clone(),
        source: first.source.clone(),
        digest: first.digest.clone(),
        complete,
        problems,
        spec: first.spec.clone(),
        leaderboard: leaderboard(&cases),
        cases,
        run: RunInfo {
            shards: n,
            shard_elapsed_s: merged
                .iter()
                .map(|&i| by_index[i as usize - 1].map_or(0.0, |r| r.elapsed_s))
                .collect(),
            merged,
            missing_shards,
            incomplete_shards,
            case_shard: first.assignment.clone(),
            case_elapsed_s,
        },
    })
}

/// Reads the shard folders `dirs`, merges them ([`merge`]), copies every
/// case folder with a result into `out_dir/cases/` (unless `out_dir` is
/// that shard's own folder), and writes the suite's files there
/// ([`write`]). Returns the result and the paths written.
pub fn merge_dirs(dirs: &[PathBuf], out_dir: &Path) -> Result<(SuiteResult, Vec<PathBuf>)> {
    let records = dirs
        .iter()
        .map(|d| read_record(d))
        .collect::<Result<Vec<_>>>()?;
    let result = merge(&records)?;
    let out_cases = out_dir.join(CASES_DIR);
    std::fs::create_dir_all(&out_cases).map_err(|source| Error::Io {
        path: out_cases.clone(),
        source,
    })?;
    for (dir, record) in dirs.iter().zip(&records) {
        if same_dir(dir, out_dir) {
            continue;
        }
        for c in &record.results {
            copy_dir(&dir.join(CASES_DIR).join(&c.id), &out_cases.join(&c.id))?;
        }
    }
    let written = write(&result, out_dir)?;
    Ok((result, written))
}

fn same_dir(a: &Path, b: &Path) -> bool {
    match (a.canonicalize(), b.canonicalize()) {
        (Ok(x), Ok(y)) => x == y,
        _ => a == b,
    }
}

/// Copies the files of `from` (one level: a case folder has no folders)
/// into `to`.
fn copy_dir(from: &Path, to: &Path) -> Result<()> {
    let io = |path: &Path| {
        let path = path.to_owned();
        move |source| Error::Io { path, source }
    };
    std::fs::create_dir_all(to).map_err(io(to))?;
    for entry in std::fs::read_dir(from).map_err(io(from))? {
        let entry = entry.map_err(io(from))?;
        let src = entry.path();
        if src.is_file() {
            std::fs::copy(&src, to.join(entry.file_name())).map_err(io(&src))?;
        }
    }
    Ok(())
}

/// Columns of `suite.csv` (the leaderboard).
pub const BOARD_COLUMNS: [&str; 22] = [
    "backend",
    "strategy",
    "opacity",
    "cases",
    "skipped",
    "failed",
    "time_geomean_ms",
    "rmse_mean",
    "rmse_worst",
    "rmse_worst_case",
    "flip_mean",
    "flip_worst",
    "flip_worst_case",
    "bytes_per_pixel",
    "overflow",
    "left_out",
    "saturated_pixels",
    "underflow_pixels",
    "guarded_pixels",
    "non_finite",
    "exact",
    "bit_exact",
];

/// Columns of `runs.csv` (every run of every case).
pub const RUN_COLUMNS: [&str; 20] = [
    "case",
    "scene",
    "width",
    "height",
    "view_degrees",
    "label",
    "backend",
    "strategy",
    "opacity",
    "time_ms",
    "rmse",
    "max_abs",
    "mean_abs",
    "bad_pixels",
    "flip",
    "flip_p99",
    "fragments",
    "peak_bytes",
    "overflow",
    "non_finite",
];

/// `suite.csv`.
pub fn board_csv(rows: &[BoardRow]) -> String {
    let s = |v: Option<&String>| v.map_or(String::new(), |x| csv_cell(x));
    csv(
        &BOARD_COLUMNS,
        rows.iter().map(|r| {
            vec![
                csv_cell(&r.backend),
                csv_cell(&r.strategy),
                csv_cell(&r.opacity),
                r.cases.to_string(),
                r.skipped.to_string(),
                r.failed.to_string(),
                csv_opt(r.time_geomean_ms),
                csv_opt(r.rmse_mean),
                csv_opt(r.rmse_worst),
                s(r.rmse_worst_case.as_ref()),
                csv_opt(r.flip_mean),
                csv_opt(r.flip_worst),
                s(r.flip_worst_case.as_ref()),
                csv_opt(r.bytes_per_pixel),
                r.overflow.to_string(),
                r.left_out.to_string(),
                r.saturated_pixels.to_string(),
                r.underflow_pixels.to_string(),
                r.guarded_pixels.to_string(),
                r.non_finite.to_string(),
                r.exact.to_string(),
                r.bit_exact.to_string(),
            ]
        }),
    )
}

/// `runs.csv`.
pub fn runs_csv(cases: &[CaseEntry]) -> String {
    csv(
        &RUN_COLUMNS,
        cases.iter().flat_map(|c| {
            c.runs.iter().map(move |m| {
                vec![
                    csv_cell(&c.info.id),
                    csv_cell(&c.info.scene),
                    c.info.width.to_string(),
                    c.info.height.to_string(),
                    c.info.view_degrees.to_string(),
                    csv_cell(&m.label),
                    csv_cell(&m.backend),
                    csv_cell(&m.strategy),
                    csv_cell(&m.opacity),
                    m.time_ms.to_string(),
                    m.rmse.to_string(),
                    m.max_abs.to_string(),
                    m.mean_abs.to_string(),
                    m.bad_pixels.to_string(),
                    csv_opt(m.flip),
                    csv_opt(m.flip_p99),
                    m.fragments.to_string(),
                    m.peak_bytes.to_string(),
                    m.overflow.to_string(),
                    m.non_finite.to_string(),
                ]
            })
        }),
    )
}

/// Writes `suite.json`, `suite.csv`, `runs.csv` and `suite.html` into
/// `out_dir`; returns their paths.
pub fn write(result: &SuiteResult, out_dir: &Path) -> Result<Vec<PathBuf>> {
    std::fs::create_dir_all(out_dir).map_err(|source| Error::Io {
        path: out_dir.to_owned(),
        source,
    })?;
    let json = out_dir.join("suite.json");
    write_json(&json, result)?;
    let board = out_dir.join("suite.csv");
    write_file(&board, board_csv(&result.leaderboard))?;
    let runs = out_dir.join("runs.csv");
    write_file(&runs, runs_csv(&result.cases))?;
    let html = crate::compare::html::write_suite(result, out_dir)?;
    Ok(vec![json, board, runs, html])
}

/// The leaderboard as an aligned text table, best mean RMSE first within
/// each back end (the files keep the plan's order).
pub fn format_board(rows: &[BoardRow]) -> String {
    let mut order: Vec<&BoardRow> = rows.iter().collect();
    order.sort_by(|a, b| {
        a.backend.cmp(&b.backend).then(
            a.rmse_mean
                .unwrap_or(f64::INFINITY)
                .total_cmp(&b.rmse_mean.unwrap_or(f64::INFINITY)),
        )
    });
    let f = |v: Option<f64>, p: usize| v.map_or("-".into(), |x| format!("{x:.p$}"));
    let e = |v: Option<f64>| v.map_or("-".into(), |x| format!("{x:.2e}"));
    let header = [
        "backend",
        "strategy",
        "opacity",
        "cases",
        "skip",
        "fail",
        "geomean ms",
        "rmse mean",
        "rmse worst",
        "worst case",
        "flip mean",
        "flip worst",
        "B/px",
        "exact",
        "notes",
    ];
    let body: Vec<Vec<String>> = order
        .iter()
        .map(|r| {
            let mut notes = Vec::new();
            for (n, v) in [
                ("overflow", r.overflow),
                ("left out", r.left_out),
                ("saturated px", r.saturated_pixels),
                ("underflow px", r.underflow_pixels),
                ("guarded px", r.guarded_pixels),
                ("non-finite", r.non_finite),
            ] {
                if v > 0 {
                    notes.push(format!("{n} {v}"));
                }
            }
            vec![
                r.backend.clone(),
                r.strategy.clone(),
                r.opacity.clone(),
                r.cases.to_string(),
                r.skipped.to_string(),
                r.failed.to_string(),
                f(r.time_geomean_ms, 2),
                e(r.rmse_mean),
                e(r.rmse_worst),
                r.rmse_worst_case.clone().unwrap_or_else(|| "-".into()),
                f(r.flip_mean, 4),
                f(r.flip_worst, 4),
                f(r.bytes_per_pixel, 1),
                format!("{}/{}", r.exact, r.cases),
                notes.join("; "),
            ]
        })
        .collect();
    crate::compare::report::aligned(&header, &body)
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::compare::suite::run::FORMAT;
    use crate::compare::suite::{PlannedRun, Shard, SuiteFile};

    fn record(index: u32, count: u32, assignment: Vec<u32>) -> ShardRecord {
        let file: SuiteFile =
            serde_json::from_str(r#"{"name":"t","scenes":[{"scene":"stack"}]}"#).unwrap();
        let case = |id: &str| CaseInfo {
            id: id.into(),
            scene: "stack".into(),
            force_alpha: None,
            width: 8,
            height: 8,
            view_degrees: 0.0,
            runs: vec![PlannedRun {
                label: "abuffer-exact@cpu".into(),
                backend: "cpu".into(),
                strategy: "abuffer".into(),
                opacity: "exact".into(),
            }],
            skipped: Vec::new(),
            cost_ms: 1.0,
            translucent_triangles: 2,
            fragments: 64,
            depth_max: 1,
        };
        ShardRecord {
            format: FORMAT,
            suite: "t".into(),
            source: "t.json".into(),
            digest: "d".into(),
            shard: Shard { index, count },
            status: ShardStatus::Done,
            spec: file,
            cases: vec![case("000"), case("001")],
            assignment,
            results: Vec::new(),
            elapsed_s: 0.0,
        }
    }

    #[test]
    fn malformed_records_are_refused_not_indexed() {
        let e = merge(&[record(5, 3, vec![1, 2])]).unwrap_err().to_string();
        assert!(e.contains("index"), "{e}");
        let e = merge(&[record(1, 2, vec![1])]).unwrap_err().to_string();
        assert!(e.contains("assignment"), "{e}");
        let e = merge(&[record(1, 2, vec![1, 3])]).unwrap_err().to_string();
        assert!(e.contains("assignment"), "{e}");
        assert!(merge(&[]).is_err());
    }

    #[test]
    fn a_missing_shard_leaves_its_cases_missing_and_the_result_incomplete() {
        // Shard 1 of 2 given, done, but without a result for its case (an
        // edited record); shard 2 not given.
        let r = merge(&[record(1, 2, vec![1, 2])]).unwrap();
        assert!(!r.complete);
        assert_eq!(r.run.missing_shards, vec![2]);
        assert_eq!(r.cases[1].status, CaseStatus::Missing);
        assert!(r.cases[1]
            .error
            .as_deref()
            .unwrap()
            .contains("shard 2/2 was not among"));
        assert!(r.cases[0]
            .error
            .as_deref()
            .unwrap()
            .contains("has no result"));
        // The leaderboard counts the missing case as failed for its run.
        assert_eq!(r.leaderboard[0].failed, 2);
        assert_eq!(r.leaderboard[0].cases, 0);
        assert_eq!(r.leaderboard[0].rmse_mean, None);
    }
}
