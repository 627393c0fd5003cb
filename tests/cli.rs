//! The `oit` binary end to end: main jobs succeed and write their files;
//! bad input exits non-zero with a message naming the problem.

use std::path::PathBuf;
use std::process::Command;

#[path = "common/bin.rs"]
mod bin;
use bin::oit;

fn tmp(name: &str) -> PathBuf {
    let d = std::env::temp_dir().join(format!("oit-cli-{}-{name}", std::process::id()));
    std::fs::create_dir_all(&d).unwrap();
    d
}

#[test]
fn render_scenes_analyze_and_compare() {
    let d = tmp("ok");
    let png = d.join("s.png");
    let (ok, out) = oit(&[
        "render",
        "--scene",
        "spheres:count=8,segments=8",
        "--size",
        "64x48",
        "--out",
        png.to_str().unwrap(),
    ]);
    assert!(ok, "{out}");
    let img = image::open(&png).unwrap();
    assert_eq!((img.width(), img.height()), (64, 48));
    let exr = d.join("s.exr");
    let (ok, out) = oit(&[
        "render",
        "--scene",
        "cyclic",
        "--strategy",
        "auto",
        "--size",
        "32x32",
        "--out",
        exr.to_str().unwrap(),
    ]);
    assert!(ok && out.contains("auto chose"), "{out}");
    assert!(exr.exists());
    let (ok, out) = oit(&["scenes"]);
    assert!(
        ok && out.contains("spheres") && out.contains("deep"),
        "{out}"
    );
    let (ok, out) = oit(&["analyze", "--scene", "cyclic", "--size", "64x64"]);
    assert!(ok && out.contains("painter-object exact: false"), "{out}");
    let (ok, out) = oit(&["analyze", "--scene", "stack", "--size", "32x32", "--json"]);
    assert!(ok);
    let v: serde_json::Value = serde_json::from_str(&out).unwrap();
    assert_eq!(v["painter_triangle"]["exact"], true);
    let cmp = d.join("cmp");
    let (ok, out) = oit(&[
        "compare",
        "--scene",
        "cyclic",
        "--size",
        "48x48",
        "--strategies",
        "abuffer,painter-object,peel:1",
        "--out-dir",
        cmp.to_str().unwrap(),
    ]);
    assert!(ok, "{out}");
    let report: serde_json::Value =
        serde_json::from_slice(&std::fs::read(cmp.join("report.json")).unwrap()).unwrap();
    assert_eq!(report["runs"].as_array().unwrap().len(), 3);
    assert!(cmp.join("painter-object-exact-error.png").exists());
}

/// `render --repeat N` times N frames after a warm-up and prints their
/// median first (where the peer script reads the time), the warm-up and
/// the range after it; the file is the same frame a single render writes.
#[test]
fn render_repeat_prints_the_median_of_warm_frames() {
    let d = tmp("repeat");
    let (one, three) = (d.join("one.exr"), d.join("three.exr"));
    let args = |out: &PathBuf, repeat: &str| {
        let mut v = vec!["render", "--scene", "cyclic", "--size", "40x30", "--out"];
        v.push(out.to_str().unwrap());
        v.extend(["--repeat", repeat]);
        v.into_iter().map(String::from).collect::<Vec<_>>()
    };
    let run = |a: Vec<String>| oit(&a.iter().map(String::as_str).collect::<Vec<_>>());
    let (ok, out) = run(args(&one, "0"));
    assert!(ok && !out.contains("median"), "{out}");
    let (ok, out) = run(args(&three, "3"));
    assert!(ok, "{out}");
    let line = out.lines().last().unwrap();
    let num = |after: &str| -> f64 {
        let rest = &line[line
            .find(after)
            .unwrap_or_else(|| panic!("{after:?} in {line}"))
            + after.len()..];
        rest[..rest
            .find(|c: char| !(c.is_ascii_digit() || c == '.'))
            .unwrap()]
            .parse()
            .unwrap()
    };
    let (median, lo, hi) = (num(" in "), num("; "), num(" to "));
    assert!(
        line.contains("median of 3 frames after a warm-up frame of"),
        "{line}"
    );
    assert!(lo <= median && median <= hi, "{line}");
    assert_eq!(std::fs::read(&one).unwrap(), std::fs::read(&three).unwrap());
}

#[test]
fn bad_input_exits_non_zero_with_a_message() {
    let d = tmp("bad");
    let out = d.join("x.png");
    let o = out.to_str().unwrap();
    let truncated = d.join("truncated.glb");
    let duck = std::fs::read(concat!(env!("CARGO_MANIFEST_DIR"), "/scenes/Duck.glb")).unwrap();
    std::fs::write(&truncated, &duck[..duck.len() / 2]).unwrap();
    let bmp = d.join("x.bmp");
    let cases: Vec<(Vec<&str>, &str)> = vec![
        (
            vec!["render", "--scene", "teapot", "--out", o],
            "unknown scene",
        ),
        (
            vec!["render", "--scene", "stack", "--size", "0x10", "--out", o],
            "zero dimension",
        ),
        (
            vec![
                "render",
                "--scene",
                "stack",
                "--size",
                "100000x100000",
                "--out",
                o,
            ],
            "100000x100000",
        ),
        (
            vec![
                "render",
                "--scene",
                "stack",
                "--force-alpha",
                "1.5",
                "--out",
                o,
            ],
            "force-alpha",
        ),
        (
            vec![
                "render",
                "--scene",
                "stack",
                "--strategy",
                "peel:0",
                "--out",
                o,
            ],
            "peel",
        ),
        (
            vec!["render", "--scene", "stack", "--out", bmp.to_str().unwrap()],
            "extension",
        ),
        (
            vec!["render", "--scene", "/nonexistent/file.glb", "--out", o],
            "nonexistent",
        ),
        (
            vec!["render", "--scene", truncated.to_str().unwrap(), "--out", o],
            "truncated.glb",
        ),
        (
            vec![
                "render",
                "--scene",
                "deep",
                "--size",
                "64x64",
                "--max-memory",
                "1M",
                "--out",
                o,
            ],
            "budget",
        ),
        (
            vec![
                "render",
                "--scene",
                "stack",
                "--strategy",
                "zbuffer",
                "--out",
                o,
            ],
            "translucent fragments",
        ),
    ];
    for (args, needle) in cases {
        let (ok, text) = oit(&args);
        assert!(!ok, "{args:?} should fail");
        assert!(text.contains(needle), "{args:?}: '{needle}' not in: {text}");
        assert!(!text.contains("panicked"), "{args:?}: {text}");
    }
}

#[test]
fn stability_says_its_skips_up_front_and_a_line_per_run_off_a_terminal() {
    let d = tmp("stability");
    let out = Command::new(env!("CARGO_BIN_EXE_oit"))
        .args([
            "stability",
            "--backends",
            "gpu",
            "--cases",
            "deep:layers=1024;stiff:tau=1",
            "--size",
            "4x4",
            "--out-dir",
        ])
        .arg(&d)
        .output()
        .expect("the binary runs");
    let stderr = String::from_utf8_lossy(&out.stderr);
    assert!(out.status.success(), "{stderr}");
    // Without an adapter the runs fail as rows; the plan is the same.
    let ours: Vec<&str> = stderr
        .lines()
        .filter(|l| !l.contains("XDG_RUNTIME_DIR"))
        .collect();
    // 2 cases x 1 back end x the suite's strategies x 2 models; of the
    // peeling family on 1024 layers, those over the GPU budget of 2^18
    // layer draws are skipped (peel: 1024^2 = 2^20; dualpeel: 1024 x 512 =
    // 2^19; hybrid:4 is 5 x 1024), in both models.
    let strategies = oit::stability::strategies();
    let runs = 2 * strategies.len() * 2;
    let over: Vec<String> = strategies
        .iter()
        .filter(|s| {
            oit::stability::layer_draws(s, 1024)
                .is_some_and(|d| d > oit::stability::GPU_PEEL_DRAW_BUDGET)
        })
        .map(|s| s.label())
        .collect();
    assert_eq!(over, ["peel", "dualpeel"]);
    let skipped_runs = 2 * over.len();
    assert!(
        ours[0].starts_with(&format!("{runs} runs planned"))
            && ours[0].contains(&format!("{skipped_runs} skipped")),
        "{ours:#?}"
    );
    assert!(
        ours[1].starts_with("  skipping deep:layers=1024 gpu peel exact: "),
        "{ours:#?}"
    );
    assert!(
        ours[2].starts_with("  skipping deep:layers=1024 gpu peel linear: "),
        "{ours:#?}"
    );
    let lines: Vec<&&str> = ours.iter().filter(|l| l.starts_with('[')).collect();
    assert_eq!(lines.len(), runs, "{ours:#?}");
    assert!(
        lines[0].starts_with(&format!("[1/{runs}] deep:layers=1024 gpu abuffer exact")),
        "{ours:#?}"
    );
    assert!(!stderr.contains(['\r', '\u{1b}']), "{stderr:?}");
    let rows: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(d.join("stability.json")).unwrap()).unwrap();
    let rows = rows.as_array().unwrap();
    assert_eq!(rows.len(), runs);
    let skipped = rows
        .iter()
        .filter(|r| {
            r["error"]
                .as_str()
                .is_some_and(|e| e.starts_with("skipped: "))
        })
        .count();
    assert_eq!(skipped, skipped_runs);
    std::fs::remove_dir_all(&d).unwrap();
}

#[test]
fn strategies_lists_every_entry_of_the_table_with_its_support() {
    let (ok, out) = oit(&["strategies"]);
    assert!(ok, "{out}");
    for e in &oit::strategy::TABLE {
        let line = out
            .lines()
            .position(|l| l.starts_with(&format!("{} ", e.syntax)))
            .unwrap_or_else(|| panic!("{} missing:\n{out}", e.syntax));
        let next = out.lines().nth(line + 1).unwrap_or("");
        assert!(next.contains("cpu ") && next.contains("gpu "), "{next}");
    }
}
