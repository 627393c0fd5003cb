//! `oit suite` end to end: the default suite on a small configuration gives
//! the same results unsharded and as three shards merged (apart from
//! times); a merge that lacks a shard, or has one that stopped early, names
//! what is missing and fails; shards of different plans refuse to merge.

#[path = "common/browser.rs"]
mod browser;
mod common;

use serde_json::Value;
use std::path::{Path, PathBuf};
use std::process::Command;

#[path = "common/bin.rs"]
mod bin;
use bin::oit;

fn tmp(name: &str) -> PathBuf {
    let d = std::env::temp_dir().join(format!("oit-suite-{}-{name}", std::process::id()));
    let _ = std::fs::remove_dir_all(&d);
    std::fs::create_dir_all(&d).unwrap();
    d
}

fn s(p: &Path) -> &str {
    p.to_str().unwrap()
}

fn json(p: &Path) -> Value {
    serde_json::from_str(&std::fs::read_to_string(p).unwrap()).unwrap()
}

/// `v` without what may differ between two runs of the same plan: every
/// time (keys ending in `_ms` or `_s`) and the `run` bookkeeping of which
/// shard ran what.
fn timeless(v: &Value) -> Value {
    match v {
        Value::Object(m) => Value::Object(
            m.iter()
                .filter(|(k, _)| !(k.ends_with("_ms") || k.ends_with("_s") || *k == "run"))
                .map(|(k, x)| (k.clone(), timeless(x)))
                .collect(),
        ),
        Value::Array(a) => Value::Array(a.iter().map(timeless).collect()),
        x => x.clone(),
    }
}

/// The cells of a CSV line (RFC 4180 quotes: a scene spec has commas).
fn cells(line: &str) -> Vec<String> {
    let (mut out, mut cur, mut quoted) = (Vec::new(), String::new(), false);
    let mut chars = line.chars().peekable();
    while let Some(c) = chars.next() {
        match c {
            '"' if quoted && chars.peek() == Some(&'"') => {
                cur.push('"');
                chars.next();
            }
            '"' => quoted = !quoted,
            ',' if !quoted => out.push(std::mem::take(&mut cur)),
            c => cur.push(c),
        }
    }
    out.push(cur);
    out
}

/// `runs.csv` without its `time_ms` column.
fn csv_without_time(p: &Path) -> Vec<Vec<String>> {
    let text = std::fs::read_to_string(p).unwrap();
    let header = cells(text.lines().next().unwrap());
    let t = header.iter().position(|h| h == "time_ms").unwrap();
    text.lines()
        .map(|l| {
            let mut c = cells(l);
            assert_eq!(c.len(), header.len(), "{l}");
            c.remove(t);
            c
        })
        .collect()
}

/// The files under `dir/cases`, relative, sorted.
fn case_files(dir: &Path) -> Vec<PathBuf> {
    let mut out = Vec::new();
    for c in std::fs::read_dir(dir.join("cases")).unwrap() {
        let c = c.unwrap().path();
        for f in std::fs::read_dir(&c).unwrap() {
            out.push(f.unwrap().path().strip_prefix(dir).unwrap().to_owned());
        }
    }
    out.sort();
    out
}

/// Asserts that `a` and `b` hold the same suite: suite.json and every
/// report.json equal but for times, runs.csv equal but for its time column,
/// the same case files, every image byte for byte.
fn assert_same_suite(a: &Path, b: &Path) {
    let (ja, jb) = (json(&a.join("suite.json")), json(&b.join("suite.json")));
    assert_eq!(
        timeless(&ja),
        timeless(&jb),
        "suite.json differs beyond times"
    );
    assert_eq!(
        csv_without_time(&a.join("runs.csv")),
        csv_without_time(&b.join("runs.csv"))
    );
    let files = case_files(a);
    assert_eq!(files, case_files(b), "case files differ");
    let mut images = 0;
    for f in &files {
        let name = f.to_str().unwrap();
        if name.ends_with("report.json") {
            assert_eq!(
                timeless(&json(&a.join(f))),
                timeless(&json(&b.join(f))),
                "{name}"
            );
        } else if name.ends_with(".png") {
            images += 1;
            assert!(
                std::fs::read(a.join(f)).unwrap() == std::fs::read(b.join(f)).unwrap(),
                "{name} differs"
            );
        }
    }
    assert!(images > 0, "no images compared");
}

/// Runs the suite given by `args` unsharded into `whole` and as three
/// shards merged into `merged`; returns the shard folders.
fn whole_and_three_shards(args: &[&str], whole: &Path, merged: &Path, root: &Path) -> Vec<PathBuf> {
    let mut a = args.to_vec();
    a.extend(["--out-dir", s(whole)]);
    let (ok, out) = oit(&a);
    assert!(ok, "{out}");
    // A line per finished case, with an estimate of the time left.
    assert!(out.contains("[1/") && out.contains("left"), "{out}");
    let mut dirs = Vec::new();
    for i in 1..=3 {
        let d = root.join(format!("shard-{i}"));
        let shard = format!("{i}/3");
        let mut a = args.to_vec();
        a.extend(["--shard", &shard, "--out-dir", s(&d)]);
        let (ok, out) = oit(&a);
        assert!(ok, "shard {i}: {out}");
        assert!(
            !d.join("suite.json").exists(),
            "a shard writes only its own record"
        );
        dirs.push(d);
    }
    let mut m = vec!["suite", "merge"];
    m.extend(dirs.iter().map(|d| s(d)));
    m.extend(["--out-dir", s(merged)]);
    let (ok, out) = oit(&m);
    assert!(ok, "{out}");
    dirs
}

#[test]
fn the_default_suite_merged_from_three_shards_equals_the_unsharded_run() {
    let root = tmp("default");
    let (whole, merged) = (root.join("whole"), root.join("merged"));
    let args = [
        "suite",
        "--default",
        "--sizes",
        "16x16",
        "--backends",
        "cpu",
    ];
    let dirs = whole_and_three_shards(&args, &whole, &merged, &root);
    assert_same_suite(&whole, &merged);

    let suite = json(&merged.join("suite.json"));
    assert_eq!(suite["complete"], true);
    assert_eq!(suite["run"]["merged"], serde_json::json!([1, 2, 3]));
    let cases = suite["cases"].as_array().unwrap();
    // Every preset and both glTF files, every shard with some of them.
    let scenes: std::collections::BTreeSet<&str> =
        cases.iter().map(|c| c["scene"].as_str().unwrap()).collect();
    for p in oit::scene::presets::PRESETS {
        assert!(
            scenes.contains(p.name),
            "{} not in the default suite",
            p.name
        );
    }
    assert!(scenes.iter().any(|s| s.ends_with("Duck.glb")));
    assert!(scenes.iter().any(|s| s.ends_with("AlphaBlendModeTest.glb")));
    let shards: std::collections::BTreeSet<u64> = suite["run"]["case_shard"]
        .as_array()
        .unwrap()
        .iter()
        .map(|v| v.as_u64().unwrap())
        .collect();
    assert_eq!(shards.len(), 3, "every shard got a case");
    // The leaderboard: the CPU A-buffer is the reference, bit-exact in
    // every case; peel (unbounded) exact everywhere; painters wrong
    // somewhere (cyclic).
    let board = suite["leaderboard"].as_array().unwrap();
    let row = |strategy: &str| {
        board
            .iter()
            .find(|r| r["strategy"] == strategy && r["backend"] == "cpu")
            .unwrap_or_else(|| panic!("no row for {strategy}"))
    };
    let n = cases.len() as u64;
    assert_eq!(row("abuffer")["cases"].as_u64(), Some(n));
    assert_eq!(row("abuffer")["bit_exact"].as_u64(), Some(n));
    assert_eq!(row("peel")["exact"].as_u64(), Some(n));
    assert!(row("painter-object")["exact"].as_u64().unwrap() < n);
    assert!(row("painter-object")["rmse_worst"].as_f64().unwrap() > 0.0);
    // The CSV has a line per leaderboard row.
    let board_csv = std::fs::read_to_string(merged.join("suite.csv")).unwrap();
    assert_eq!(board_csv.lines().count(), board.len() + 1);
    // The page in a browser: the leaderboard's rows, every case linked to
    // its own page, sorting both ways.
    if let Some(chromium) = browser::chromium_or_skip("suite.html in a browser") {
        let check = browser::selfcheck(&chromium, &merged.join("suite.html"), &root);
        assert_eq!(check["rows"].as_u64(), Some(board.len() as u64), "{check}");
        assert_eq!(check["sorts"], true, "{check}");
        let page = std::fs::read_to_string(merged.join("suite.html")).unwrap();
        assert_eq!(
            page.matches("/report.html\">").count(),
            cases.len(),
            "a link per case"
        );
        let first = cases[0]["id"].as_str().unwrap();
        assert!(merged
            .join("cases")
            .join(first)
            .join("report.html")
            .is_file());
    }

    // A merge without shard 3 names it and its cases, writes the files,
    // and fails.
    let partial = root.join("partial");
    let (ok, out) = oit(&[
        "suite",
        "merge",
        s(&dirs[0]),
        s(&dirs[1]),
        "--out-dir",
        s(&partial),
    ]);
    assert!(!ok, "a merge that lacks a shard must fail: {out}");
    assert!(out.contains("missing shards: [3]"), "{out}");
    let p = json(&partial.join("suite.json"));
    assert_eq!(p["complete"], false);
    assert_eq!(p["run"]["missing_shards"], serde_json::json!([3]));
    let missing: Vec<&Value> = p["cases"]
        .as_array()
        .unwrap()
        .iter()
        .filter(|c| c["status"] == "missing")
        .collect();
    let of_three = suite["run"]["case_shard"]
        .as_array()
        .unwrap()
        .iter()
        .filter(|v| v.as_u64() == Some(3))
        .count();
    assert_eq!(missing.len(), of_three);
    assert_eq!(p["problems"].as_array().unwrap().len(), of_three);
    assert!(missing[0]["error"].as_str().unwrap().contains("shard 3/3"));

    // A shard that stopped early (its record still says running, its last
    // case without a result) is named incomplete, its case missing.
    let record_path = dirs[2].join("shard.json");
    let mut record = json(&record_path);
    record["status"] = "running".into();
    let last = record["results"].as_array_mut().unwrap().pop().unwrap();
    std::fs::write(&record_path, record.to_string()).unwrap();
    let stopped = root.join("stopped");
    let mut m = vec!["suite", "merge"];
    m.extend(dirs.iter().map(|d| s(d)));
    m.extend(["--out-dir", s(&stopped)]);
    let (ok, out) = oit(&m);
    assert!(
        !ok && out.contains("stopped before their end: [3]"),
        "{out}"
    );
    let st = json(&stopped.join("suite.json"));
    assert_eq!(st["run"]["incomplete_shards"], serde_json::json!([3]));
    let case = st["cases"]
        .as_array()
        .unwrap()
        .iter()
        .find(|c| c["id"] == last["id"])
        .unwrap();
    assert_eq!(case["status"], "missing");
    assert!(case["error"]
        .as_str()
        .unwrap()
        .contains("stopped before this case"));

    // Shards of another plan (another size) refuse to merge.
    let other = root.join("other");
    let (ok, out) = oit(&[
        "suite",
        "--default",
        "--sizes",
        "8x8",
        "--backends",
        "cpu",
        "--shard",
        "1/3",
        "--out-dir",
        s(&other),
    ]);
    assert!(ok, "{out}");
    let (ok, out) = oit(&[
        "suite",
        "merge",
        s(&other),
        s(&dirs[1]),
        s(&dirs[2]),
        "--out-dir",
        s(&root.join("mixed")),
    ]);
    assert!(!ok && out.contains("not of the same suite plan"), "{out}");
    // The same shard twice is refused.
    let (ok, out) = oit(&[
        "suite",
        "merge",
        s(&dirs[0]),
        s(&dirs[0]),
        "--out-dir",
        s(&root.join("twice")),
    ]);
    assert!(!ok && out.contains("given twice"), "{out}");
    let _ = std::fs::remove_dir_all(&root);
}

/// Both back ends: a small suite file with a view variant, on the CPU and
/// the GPU (lavapipe in CI), sharded and merged equals unsharded too, and
/// the GPU's peel over the draw budget is skipped, said in the plan and
/// counted in the leaderboard.
#[cfg(feature = "gpu")]
#[test]
fn a_suite_file_on_both_back_ends_merges_to_the_unsharded_result() {
    if common::gpu::gpu().is_none() {
        return; // said by gpu(); a failure under OIT_REQUIRE_GPU=1
    }
    let root = tmp("file");
    let file = root.join("small.json");
    std::fs::write(
        &file,
        r#"{
  "name": "small",
  "sizes": ["24x24"],
  "backends": ["cpu", "gpu"],
  "strategies": ["abuffer", "peel", "wboit", "mboit", "painter-object"],
  "gpu_budget_s": 0.05,
  "scenes": [
    {"scene": "cyclic", "views": [0, 30]},
    {"scene": "spheres:count=4,segments=6"},
    {"scene": "stack", "backends": ["cpu"]}
  ]
}"#,
    )
    .unwrap();
    let (ok, plan) = oit(&["suite", s(&file), "--plan"]);
    assert!(ok, "{plan}");
    assert!(
        plan.contains("skipping in")
            && plan.contains("peel-exact@gpu")
            && plan.contains("gpu_budget_s"),
        "{plan}"
    );
    let (whole, merged) = (root.join("whole"), root.join("merged"));
    whole_and_three_shards(&["suite", s(&file)], &whole, &merged, &root);
    assert_same_suite(&whole, &merged);
    let suite = json(&whole.join("suite.json"));
    let cases = suite["cases"].as_array().unwrap();
    assert_eq!(cases.len(), 4);
    assert_eq!(cases[1]["view_degrees"], 30.0);
    let board = suite["leaderboard"].as_array().unwrap();
    let gpu_peel = board
        .iter()
        .find(|r| r["backend"] == "gpu" && r["strategy"] == "peel")
        .unwrap();
    assert!(gpu_peel["skipped"].as_u64().unwrap() >= 1, "{gpu_peel}");
    let gpu_abuffer = board
        .iter()
        .find(|r| r["backend"] == "gpu" && r["strategy"] == "abuffer")
        .unwrap();
    // Three cases run on the GPU (stack is CPU only); the GPU A-buffer
    // is within 1/255 of the reference everywhere in them.
    assert_eq!(gpu_abuffer["cases"].as_u64(), Some(3));
    assert_eq!(gpu_abuffer["exact"].as_u64(), Some(3));
    let _ = std::fs::remove_dir_all(&root);
}

#[test]
fn bad_suite_files_are_named() {
    let root = tmp("bad");
    let file = root.join("bad.toml");
    std::fs::write(
        &file,
        "name = \"x\"\nsizes = [\"64x\"]\n[[scenes]]\nscene = \"stack\"\n",
    )
    .unwrap();
    let (ok, out) = oit(&["suite", s(&file), "--plan"]);
    assert!(
        !ok && out.contains("bad.toml") && out.contains("64x"),
        "{out}"
    );
    std::fs::write(&file, "name = \"x\"\n[[scenes]]\nscene = \"nosuch\"\n").unwrap();
    let (ok, out) = oit(&["suite", s(&file), "--plan"]);
    assert!(!ok && out.contains("nosuch"), "{out}");
    std::fs::write(&file, "name = \"x\"\n[[scenes]]\nscene = \"missing.glb\"\n").unwrap();
    let (ok, out) = oit(&["suite", s(&file), "--plan"]);
    assert!(!ok && out.contains("missing.glb"), "{out}");
    // GPU runs where no adapter exists (the Vulkan loader pointed at no
    // driver): refused once, up front, naming the way out.
    let out = Command::new(env!("CARGO_BIN_EXE_oit"))
        .args(["suite", "--default", "--plan"])
        .env("VK_ICD_FILENAMES", root.join("no-such-driver.json"))
        .env("VK_DRIVER_FILES", root.join("no-such-driver.json"))
        .output()
        .unwrap();
    let text = String::from_utf8_lossy(&out.stderr);
    assert!(
        !out.status.success() && text.contains("no GPU adapter") && text.contains("--backends cpu"),
        "{text}"
    );
    let (ok, out) = oit(&["suite", "--default", "--shard", "4/3", "--plan"]);
    assert!(!ok && out.contains("4/3"), "{out}");
    let (ok, out) = oit(&["suite", "merge", s(&root), "--out-dir", s(&root.join("m"))]);
    assert!(!ok && out.contains("shard.json"), "{out}");
    let _ = std::fs::remove_dir_all(&root);
}

/// The library's in-process runner (`run_shard`, what `--in-process` and
/// library users run) and the CLI's process per case give the same suite.
#[test]
fn in_process_and_a_process_per_case_agree() {
    use oit::compare::suite::{board, run, Shard, Suite};
    let root = tmp("inproc");
    let file = root.join("tiny.toml");
    std::fs::write(
        &file,
        "name = \"tiny\"\nsizes = [\"20x16\"]\nstrategies = [\"abuffer\", \"mlab:2\", \"wboit:fp16\", \"painter-triangle\"]\nopacity = [\"exact\", \"linear\"]\n\
         [[scenes]]\nscene = \"shells:segments=8\"\nviews = [0, -45]\n[[scenes]]\nscene = \"slabs\"\n",
    )
    .unwrap();
    let suite = Suite::load(&file).unwrap();
    let plan = suite.plan(|_| {}).unwrap();
    assert_eq!(plan.cases.len(), 3);
    assert_eq!(plan.cases[1].id, "001-shells_segments_8-20x16-v-45");
    let lib = root.join("lib");
    let record = run::run_shard(&suite, &plan, Shard::WHOLE, &lib, |_| {}).unwrap();
    assert_eq!(record.status, run::ShardStatus::Done);
    assert_eq!(record.results.len(), 3);
    board::merge_dirs(std::slice::from_ref(&lib), &lib).unwrap();
    let cli = root.join("cli");
    let (ok, out) = oit(&["suite", s(&file), "--out-dir", s(&cli)]);
    assert!(ok, "{out}");
    assert_same_suite(&lib, &cli);
    let _ = std::fs::remove_dir_all(&root);
}
