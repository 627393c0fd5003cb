//! Tests of `oit::compare`: metrics with hand-computed answers, error maps,
//! the report.json contract, and a whole comparison of a tiny scene.

use glam::{Vec3, Vec4};
use oit::compare::errormap::{error_map_size, viridis, LEGEND_BACKGROUND, NON_FINITE_COLOUR};
use oit::compare::report::{format_table, Report};
use oit::compare::{compare, error_map, run_comparison, run_set, OpacityChoice, RunSpec};
use oit::scene::{AlphaMode, Camera, Material, Mesh};
use oit::{Backend, Frame, OpacityModel, RenderOptions, Scene, Strategy};
use std::path::PathBuf;

#[path = "common/browser.rs"]
mod browser;

fn grey(w: u32, h: u32) -> Frame {
    // 0.25 and 0.75 are exact in binary, so differences below are exact too.
    Frame::filled(w, h, [0.25, 0.25, 0.25, 1.0])
}

#[test]
fn identical_frames_have_no_error() {
    let f = grey(8, 8);
    let s = compare(&f, &f).unwrap();
    assert_eq!(s.rmse, 0.0);
    assert_eq!(s.max_abs, 0.0);
    assert_eq!(s.mean_abs, 0.0);
    assert_eq!(s.psnr_db, None);
    assert_eq!(s.bad_pixels, 0);
    assert_eq!(s.non_finite, 0);
    assert_eq!(s.flip, Some(0.0));
}

#[test]
fn one_channel_off_by_half() {
    let reference = grey(4, 4);
    let mut test = reference.clone();
    test.pixels[9][0] = 0.75;
    let s = compare(&test, &reference).unwrap();
    assert_eq!(s.max_abs, 0.5);
    assert_eq!(s.bad_pixels, 1);
    // One error of 0.5 among 4 * 16 = 64 values: mse = 0.25 / 64 = 1/256, rmse = 1/16.
    // Tolerance: a few f64 ulps of sqrt and division.
    assert!((s.rmse - 1.0 / 16.0).abs() < 1e-15, "{}", s.rmse);
    assert!((s.mean_abs - 0.5 / 64.0).abs() < 1e-15, "{}", s.mean_abs);
    // psnr = 10 log10(256); tolerance: f64 rounding of log10.
    let psnr = s.psnr_db.unwrap();
    assert!((psnr - 10.0 * 256f64.log10()).abs() < 1e-12, "{psnr}");
    let flip = s.flip.expect("built with the flip feature");
    assert!(flip > 0.0 && flip <= 1.0, "{flip}");
}

/// Frames that differ only in alpha are not equal: the metrics cover all
/// four channels (a metric over RGB alone would measure these as equal).
#[test]
fn frames_differing_only_in_alpha() {
    let reference = grey(4, 4);
    let mut test = reference.clone();
    test.pixels[6][3] = 0.75; // alpha 1 -> 0.75, colour untouched
    let s = compare(&test, &reference).unwrap();
    assert_eq!(s.max_abs, 0.25);
    assert_eq!(s.bad_pixels, 1);
    // One error of 0.25 among 64 values: mse = 0.0625 / 64 = 1/1024, rmse
    // = 1/32 exactly (a power of two: sqrt and division are exact).
    assert_eq!(s.rmse, 1.0 / 32.0);
    assert_eq!(s.mean_abs, 0.25 / 64.0);
    assert_eq!(s.psnr_db, Some(10.0 * 1024f64.log10()));
}

#[test]
fn error_below_the_bad_pixel_threshold_is_not_bad() {
    let reference = Frame::filled(2, 2, [0.0; 4]);
    let mut test = reference.clone();
    // Half a step of an 8-bit channel: below 1/255, so not bad.
    test.pixels[0][1] = 0.5 / 255.0;
    let s = compare(&test, &reference).unwrap();
    assert_eq!(s.bad_pixels, 0);
    assert!(s.max_abs > 0.0);
}

#[test]
fn non_finite_values_are_reported_not_propagated() {
    let reference = grey(4, 4);
    let mut test = reference.clone();
    test.pixels[3][2] = f32::NAN;
    test.pixels[7][1] = f32::INFINITY;
    let s = compare(&test, &reference).unwrap();
    assert_eq!(s.non_finite, 2);
    assert_eq!(s.bad_pixels, 2);
    assert_eq!(s.max_abs, 1.0);
    // Two errors of 1 among 64 values: rmse = sqrt(2/64). Tolerance: f64 rounding of sqrt.
    assert!(
        (s.rmse - (2.0f64 / 64.0).sqrt()).abs() < 1e-15,
        "{}",
        s.rmse
    );
    for v in [
        s.rmse,
        s.max_abs,
        s.mean_abs,
        s.flip.unwrap(),
        s.psnr_db.unwrap(),
    ] {
        assert!(v.is_finite(), "{s:?}");
    }
}

#[test]
fn size_mismatch_names_both_sizes() {
    let e = compare(&grey(4, 4), &grey(8, 4)).unwrap_err().to_string();
    assert!(e.contains("4x4") && e.contains("8x4"), "{e}");
    let e = error_map(&grey(4, 4), &grey(8, 4), None)
        .unwrap_err()
        .to_string();
    assert!(e.contains("4x4") && e.contains("8x4"), "{e}");
    for (w, h) in [(0, 0), (0, 3), (3, 0)] {
        let e = compare(&grey(w, h), &grey(w, h)).unwrap_err().to_string();
        assert!(e.contains("no pixels"), "{w}x{h}: {e}");
    }
    let mut short = grey(4, 4);
    short.pixels.pop();
    assert!(compare(&short, &grey(4, 4)).is_err());
}

/// FLIP compares 8-bit sRGB, rounded to nearest: a value 0.7 of an 8-bit
/// step above black is one step there, so FLIP sees it (truncation would
/// make both black and FLIP 0).
#[test]
fn flip_input_rounds_to_the_nearest_8_bit_step() {
    let reference = Frame::filled(4, 4, [0.0, 0.0, 0.0, 1.0]);
    let mut test = reference.clone();
    // sRGB 0.7/255 lies on the curve's linear segment: linear = srgb / 12.92.
    test.pixels[5][1] = 0.7 / 255.0 / 12.92;
    let flip = compare(&test, &reference).unwrap().flip.unwrap();
    assert!(flip > 0.0, "{flip}");
}

/// A non-finite test value enters FLIP as the complement of the reference
/// value: against white it is black, an error FLIP sees (white itself, or
/// anything clamped to it, would be none).
#[test]
fn flip_sees_a_nan_against_white() {
    let reference = Frame::filled(4, 4, [1.0; 4]);
    let mut test = reference.clone();
    test.pixels[5] = [f32::NAN, f32::NAN, f32::NAN, 1.0];
    let flip = compare(&test, &reference).unwrap().flip.unwrap();
    assert!(flip > 0.0, "{flip}");
}

#[test]
fn flip_handles_tiny_frames() {
    for (w, h) in [(1, 1), (3, 2), (1, 17)] {
        let reference = grey(w, h);
        let mut test = reference.clone();
        test.pixels[0] = [1.0, 0.0, 0.0, 1.0];
        let s = compare(&test, &reference).unwrap();
        let flip = s.flip.expect("built with the flip feature");
        assert!(flip.is_finite() && flip > 0.0, "{w}x{h}: {flip}");
    }
}

#[test]
fn error_map_colours_and_legend() {
    let (w, h) = (64, 48);
    let reference = grey(w, h);
    let mut test = reference.clone();
    test.pixels[(10 * w + 20) as usize][1] = 0.75; // error 0.5, the largest
    test.pixels[(30 * w + 5) as usize][3] = 0.75; // alpha 1 -> 0.75: error 0.25, half scale
    let img = error_map(&test, &reference, None).unwrap();
    assert_eq!(img.dimensions(), error_map_size(w, h));
    assert!(img.width() >= w && img.height() > h);

    let rgb = |x: u32, y: u32| {
        let p = img.get_pixel(x, y).0;
        [p[0], p[1], p[2]]
    };
    assert_eq!(
        rgb(20, 10),
        viridis(1.0),
        "largest error maps to the top colour"
    );
    assert_eq!(viridis(1.0), [0xFD, 0xE7, 0x25]);
    assert_eq!(rgb(5, 30), viridis(0.5));
    assert_eq!(rgb(0, 0), viridis(0.0));

    // The legend strip: more than background, with the gradient's top colour
    // and some label (light grey) pixels in it.
    let legend: Vec<[u8; 4]> = (h..img.height())
        .flat_map(|y| (0..img.width()).map(move |x| (x, y)))
        .map(|(x, y)| img.get_pixel(x, y).0)
        .collect();
    let non_bg = legend.iter().filter(|p| **p != LEGEND_BACKGROUND.0).count();
    assert!(non_bg > legend.len() / 10, "{non_bg} of {}", legend.len());
    assert!(legend.iter().any(|p| p[..3] == viridis(1.0)));
    assert!(
        legend
            .iter()
            .any(|p| p[0] > 200 && p[0] == p[1] && p[1] == p[2]),
        "no label pixels"
    );

    // A fixed scale of 1: the 0.5 error sits at half scale.
    let img = error_map(&test, &reference, Some(1.0)).unwrap();
    assert_eq!(&img.get_pixel(20, 10).0[..3], &viridis(0.5));
    assert!(error_map(&test, &reference, Some(0.0)).is_err());
    assert!(error_map(&test, &reference, Some(f32::NAN)).is_err());
}

#[test]
fn error_map_of_identical_frames_is_uniform_and_flags_nan() {
    let reference = grey(8, 8);
    let img = error_map(&reference, &reference, None).unwrap();
    assert_eq!(img.dimensions(), error_map_size(8, 8));
    // Narrow frames get a wider image so that the labels fit.
    assert!(img.width() > 8);
    for y in 0..8 {
        for x in 0..8 {
            assert_eq!(&img.get_pixel(x, y).0[..3], &viridis(0.0));
        }
    }
    let mut test = reference.clone();
    test.pixels[0][0] = f32::NAN;
    let img = error_map(&test, &reference, None).unwrap();
    assert_eq!(*img.get_pixel(0, 0), NON_FINITE_COLOUR);
    assert_eq!(
        &img.get_pixel(1, 0).0[..3],
        &viridis(0.0),
        "a NaN does not set the scale"
    );
}

/// Two overlapping unlit translucent quads (red in front of blue, alpha 0.5)
/// filling the middle of the view.
fn two_quads() -> Scene {
    let quad = |z: f32, material: usize, name: &str| {
        let positions = vec![
            Vec3::new(-1.0, -1.0, z),
            Vec3::new(1.0, -1.0, z),
            Vec3::new(1.0, 1.0, z),
            Vec3::new(-1.0, 1.0, z),
        ];
        Mesh {
            name: name.into(),
            normals: vec![Vec3::Z; 4],
            positions,
            indices: vec![[0, 1, 2], [0, 2, 3]],
            material,
            ..Default::default()
        }
    };
    let blend = |name: &str, colour: Vec4| Material {
        name: name.into(),
        base_color: colour,
        alpha_mode: AlphaMode::Blend,
        unlit: true,
        double_sided: true,
        ..Default::default()
    };
    Scene {
        name: "two quads".into(),
        meshes: vec![quad(-0.5, 1, "back"), quad(0.0, 0, "front")],
        materials: vec![
            blend("red", Vec4::new(1.0, 0.0, 0.0, 0.5)),
            blend("blue", Vec4::new(0.0, 0.0, 1.0, 0.5)),
        ],
        camera: Some(Camera {
            eye: Vec3::new(0.0, 0.0, 3.0),
            target: Vec3::ZERO,
            up: Vec3::Y,
            yfov: 60f32.to_radians(),
            znear: 0.1,
            zfar: 10.0,
        }),
        ..Default::default()
    }
}

/// Reports equal up to float parsing: serde_json's default float parser
/// (without its `float_roundtrip` feature) may read a printed f64 back one
/// ulp or so off, hence a relative tolerance of a few f64 epsilons.
fn assert_same_report(a: &Report, b: &Report) {
    fn same(a: &serde_json::Value, b: &serde_json::Value) -> bool {
        use serde_json::Value;
        match (a, b) {
            (Value::Number(x), Value::Number(y)) if x.is_f64() || y.is_f64() => {
                let (x, y) = (x.as_f64().unwrap(), y.as_f64().unwrap());
                (x - y).abs() <= 4.0 * f64::EPSILON * x.abs().max(y.abs())
            }
            (Value::Array(x), Value::Array(y)) => {
                x.len() == y.len() && x.iter().zip(y).all(|(x, y)| same(x, y))
            }
            (Value::Object(x), Value::Object(y)) => {
                x.len() == y.len() && x.iter().all(|(k, v)| y.get(k).is_some_and(|w| same(v, w)))
            }
            _ => a == b,
        }
    }
    let (va, vb) = (
        serde_json::to_value(a).unwrap(),
        serde_json::to_value(b).unwrap(),
    );
    assert!(same(&va, &vb), "{a:?}\n!=\n{b:?}");
}

fn options(width: u32, height: u32) -> RenderOptions {
    RenderOptions {
        width,
        height,
        ..RenderOptions::default()
    }
}

fn temp_dir(name: &str) -> PathBuf {
    let nanos = std::time::SystemTime::now()
        .duration_since(std::time::UNIX_EPOCH)
        .map_or(0, |d| d.as_nanos());
    std::env::temp_dir().join(format!("oit-{name}-{}-{nanos}", std::process::id()))
}

#[test]
fn default_run_set() {
    let runs = run_set(Backend::Cpu, None, None);
    let labels: Vec<&str> = runs.iter().map(|r| r.label.as_str()).collect();
    assert_eq!(
        labels,
        [
            "abuffer-exact",
            "painter-object-exact",
            "painter-triangle-exact",
            "peel-exact",
            "peel:1-exact",
            "peel:2-exact",
            "peel:4-exact",
            "dualpeel-exact",
            "hybrid:2-exact",
            "hybrid:4-exact",
            "mlab:4-exact",
            "fixed:4-exact",
            "fixed:4:tail-exact",
            "wboit-exact",
            "wboit:fp16-exact",
            "mboit-exact",
            "mboit:trig3-exact",
            "abuffer-linear"
        ]
    );
    assert_eq!(
        run_set(Backend::Cpu, None, Some(OpacityChoice::Both)).len(),
        2 * Strategy::DEFAULT_SET.len()
    );
    let some = [Strategy::Peel {
        max_layers: Some(2),
    }];
    let runs = run_set(Backend::Cpu, Some(&some), Some(OpacityChoice::Linear));
    assert_eq!(
        runs,
        [RunSpec::new(Backend::Cpu, some[0], OpacityModel::Linear)]
    );
}

#[test]
fn comparison_of_two_quads_writes_everything() {
    let dir = temp_dir("compare");
    let opts = options(32, 32);
    let runs = run_set(Backend::Cpu, None, None);
    let mut lines = Vec::new();
    let report = run_comparison(&two_quads(), "two quads", &opts, &runs, &dir, |l| {
        lines.push(l.to_string())
    })
    .unwrap();
    assert!(!lines.is_empty());

    assert_eq!(report.runs.len(), runs.len());
    assert!(dir.join("reference.png").is_file());
    assert!(dir.join("report.json").is_file());
    for r in &report.runs {
        assert!(dir.join(&r.image).is_file(), "{}", r.image);
        assert!(dir.join(&r.error_image).is_file(), "{}", r.error_image);
        assert!(r.measures.fragments > 0, "{}", r.measures.label);
    }
    assert!(dir.join("peel_4-exact.png").is_file());
    assert!(dir.join("peel_4-exact-error.png").is_file());
    let by = |label: &str| {
        report
            .runs
            .iter()
            .find(|r| r.measures.label == label)
            .unwrap()
    };
    assert_eq!(by("abuffer-exact").measures.rmse, 0.0);
    assert_eq!(by("abuffer-exact").measures.psnr_db, None);
    // Two layers: a single peel misses the back quad, so it must be wrong
    // where the quads overlap; peeling all of them is exact.
    assert!(by("peel:1-exact").measures.bad_pixels > 0);
    assert_eq!(by("peel-exact").measures.bad_pixels, 0);

    let json = std::fs::read_to_string(dir.join("report.json")).unwrap();
    let back: Report = serde_json::from_str(&json).unwrap();
    assert_same_report(&back, &report);
    std::fs::remove_dir_all(&dir).unwrap();
}

#[test]
fn duplicate_labels_are_refused() {
    let dir = temp_dir("dup");
    let opts = options(8, 8);
    let runs = [
        RunSpec::new(Backend::Cpu, Strategy::ABuffer, OpacityModel::Exact),
        RunSpec::new(Backend::Cpu, Strategy::ABuffer, OpacityModel::Exact),
    ];
    assert!(run_comparison(&two_quads(), "two quads", &opts, &runs, &dir, |_| {}).is_err());
    let mut named = RunSpec::new(Backend::Cpu, Strategy::ABuffer, OpacityModel::Exact);
    named.label = "reference".into();
    assert!(run_comparison(&two_quads(), "two quads", &opts, &[named], &dir, |_| {}).is_err());
    assert!(
        !dir.exists(),
        "nothing written before the labels are checked"
    );
}

#[test]
fn report_json_has_exactly_the_contract_keys() {
    let dir = temp_dir("json");
    let opts = options(16, 16);
    let runs = [
        RunSpec::new(Backend::Cpu, Strategy::ABuffer, OpacityModel::Exact),
        RunSpec::new(
            Backend::Cpu,
            Strategy::Peel {
                max_layers: Some(1),
            },
            OpacityModel::Exact,
        ),
    ];
    let report = run_comparison(&two_quads(), "two quads", &opts, &runs, &dir, |_| {}).unwrap();
    let json = std::fs::read_to_string(dir.join("report.json")).unwrap();
    std::fs::remove_dir_all(&dir).unwrap();

    let v: serde_json::Value = serde_json::from_str(&json).unwrap();
    let keys = |v: &serde_json::Value| -> Vec<String> {
        let mut k: Vec<String> = v.as_object().unwrap().keys().cloned().collect();
        k.sort();
        k
    };
    assert_eq!(keys(&v), ["height", "reference", "runs", "scene", "width"]);
    assert_eq!(v["scene"], "two quads");
    assert_eq!(v["width"].as_u64(), Some(16));
    assert_eq!(v["height"].as_u64(), Some(16));
    assert_eq!(keys(&v["reference"]), ["backend", "opacity", "strategy"]);
    assert_eq!(v["reference"]["backend"], "cpu");
    assert_eq!(v["reference"]["strategy"], "abuffer");
    assert_eq!(v["reference"]["opacity"], "exact");

    let runs_json = v["runs"].as_array().unwrap();
    assert_eq!(runs_json.len(), 2);
    let required = [
        "label",
        "backend",
        "strategy",
        "opacity",
        "time_ms",
        "rmse",
        "max_abs",
        "psnr_db",
        "bad_pixels",
        "fragments",
    ];
    for r in runs_json {
        for k in [
            "label",
            "backend",
            "strategy",
            "opacity",
            "image",
            "error_image",
        ] {
            assert!(r[k].is_string(), "{k}");
        }
        for k in ["time_ms", "rmse", "max_abs", "flip", "mean_abs"] {
            assert!(r[k].is_f64(), "{k}: {}", r[k]);
        }
        for k in [
            "bad_pixels",
            "fragments",
            "non_finite",
            "peak_bytes",
            "layers",
            "left_out",
            "passes",
            "overflow",
            "overflow_pixels",
            "saturated_pixels",
            "underflow_pixels",
            "guarded_pixels",
        ] {
            assert!(r[k].is_u64(), "{k}: {}", r[k]);
        }
        // Neither strategy has bounded layers: no overflow map.
        assert!(r.get("overflow_image").is_none(), "{r}");
        assert!(r["psnr_db"].is_null() || r["psnr_db"].is_f64());
        assert!(r["gpu_time_ms"].is_null() || r["gpu_time_ms"].is_f64());
    }
    // The contract's fields come first, in order, as each run is written.
    for run in &report.runs {
        let text = serde_json::to_string(run).unwrap();
        let pos: Vec<usize> = required
            .iter()
            .map(|k| text.find(&format!("\"{k}\":")).unwrap())
            .collect();
        assert!(pos.windows(2).all(|w| w[0] < w[1]) && pos[0] == 1, "{text}");
    }
    assert_eq!(runs_json[0]["label"], "abuffer-exact");
    assert!(runs_json[0]["psnr_db"].is_null());
    assert_eq!(runs_json[1]["label"], "peel:1-exact");
    assert!(runs_json[1]["psnr_db"].is_f64());

    let back: Report = serde_json::from_value(v).unwrap();
    assert_same_report(&back, &report);
}

#[test]
fn table_is_aligned() {
    let dir = temp_dir("table");
    let opts = options(16, 16);
    let runs = run_set(
        Backend::Cpu,
        Some(&[
            Strategy::ABuffer,
            Strategy::Peel {
                max_layers: Some(1),
            },
        ]),
        None,
    );
    let report = run_comparison(&two_quads(), "two quads", &opts, &runs, &dir, |_| {}).unwrap();
    std::fs::remove_dir_all(&dir).unwrap();
    let table = format_table(&report);
    let lines: Vec<&str> = table.lines().collect();
    assert_eq!(lines.len(), 2 + runs.len());
    for h in [
        "label",
        "time ms",
        "rmse",
        "max abs",
        "psnr",
        "bad px",
        "fragments",
        "flip",
        "bytes",
        "notes",
    ] {
        assert!(lines[0].contains(h), "{h}");
    }
    // peel:1 leaves the back quad out, and the notes say so.
    let peel = lines.iter().find(|l| l.starts_with("peel:1")).unwrap();
    assert!(peel.contains("left out"), "{peel}");
    assert!(!lines[2].contains("left out"), "{}", lines[2]);
    assert!(
        lines
            .iter()
            .all(|l| l.chars().count() == lines[0].chars().count()),
        "{table}"
    );
    assert!(lines[2].starts_with("abuffer-exact") && lines[2].contains("inf"));
    assert!(lines[3].starts_with("peel:1-exact"));
}

/// The overflow map: black where nothing overflowed, viridis from 1 (its
/// bottom) to the largest count (its top), the legend below; a count list of
/// the wrong length is an error naming both sizes.
#[test]
fn overflow_map_colours_counts_and_rejects_a_wrong_size() {
    use oit::compare::errormap::{overflow_map, viridis, NO_OVERFLOW_COLOUR};
    let counts = [0, 1, 5, 9];
    let img = overflow_map(&counts, 2, 2).unwrap();
    assert_eq!(*img.get_pixel(0, 0), NO_OVERFLOW_COLOUR);
    let rgb = |t: f32| {
        let [r, g, b] = viridis(t);
        image::Rgba([r, g, b, 255])
    };
    assert_eq!(*img.get_pixel(1, 0), rgb(0.0));
    assert_eq!(*img.get_pixel(0, 1), rgb(0.5));
    assert_eq!(*img.get_pixel(1, 1), rgb(1.0));
    assert!(img.height() > 2, "a legend strip below the map");
    let err = overflow_map(&counts, 3, 2).unwrap_err().to_string();
    assert!(err.contains("4 counts") && err.contains("3x2"), "{err}");
    // A single overflowing pixel takes the top colour.
    let one = overflow_map(&[0, 3], 2, 1).unwrap();
    assert_eq!(*one.get_pixel(1, 0), rgb(1.0));
}

/// The browser, for the HTML report's test: `OIT_CHROMIUM`, or `chromium`
/// (Debian's package, which `.ci/run` installs) on the PATH.
/// `report.html` in a real browser: headless Chromium loads the page from
/// its folder, runs its script, and the DOM it dumps holds the page's
/// self-check: every image decoded and one table row per run. Skipped,
/// saying so, where no browser is installed, except in CI (`CI` set),
/// where that is a failure.
#[test]
fn html_report_loads_every_image_in_a_headless_browser() {
    let Some(browser) = browser::chromium_or_skip("the HTML report test") else {
        return;
    };
    let dir = std::env::temp_dir().join(format!("oit-html-{}", std::process::id()));
    let runs: Vec<RunSpec> = ["abuffer", "painter-object", "fixed:1", "wboit"]
        .into_iter()
        .map(|s| RunSpec::new(Backend::Cpu, s.parse().unwrap(), OpacityModel::Exact))
        .collect();
    let scene = oit::scene::presets::build("cyclic").unwrap();
    let opts = RenderOptions {
        width: 40,
        height: 32,
        ..RenderOptions::default()
    };
    let report = oit::compare::run_orbit_comparison(
        &scene,
        "cyclic",
        &opts,
        &runs,
        oit::compare::orbit::Orbit {
            degrees: 20.0,
            frames: 3,
        },
        &dir,
        |_| {},
    )
    .unwrap();
    let page = oit::compare::html::write_compare(&report, &dir).unwrap();
    let check = browser::selfcheck(&browser, &page, &dir);
    // The reference's still and animation; per run its still, error map,
    // animation and error animation; fixed:1 overflows on cyclic (two
    // strips cross), so it has an overflow map too.
    let overflow_maps = report
        .runs
        .iter()
        .filter(|r| r.overflow_image.is_some())
        .count();
    assert_eq!(overflow_maps, 1, "fixed:1 has an overflow map");
    let expected = 2 + 4 * runs.len() + overflow_maps;
    assert_eq!(check["images"], expected, "{check}");
    assert_eq!(check["loaded"], expected, "images that decoded: {check}");
    assert_eq!(check["rows"], runs.len(), "{check}");
    assert_eq!(check["sorts"], true, "sorting by a numeric column: {check}");
    assert_eq!(
        check["viewer"], true,
        "the full-size viewer's toggle: {check}"
    );

    // The sweep's page: its plot (with the `plots` feature) and a row per run.
    let sweep_dir = dir.join("sweep");
    let sweep = oit::compare::sweep::run_sweep(
        &scene,
        "cyclic",
        &RenderOptions {
            width: 24,
            height: 24,
            ..RenderOptions::default()
        },
        &[Backend::Cpu],
        1,
        |_| {},
    )
    .unwrap();
    sweep.write(&sweep_dir).unwrap();
    let page = oit::compare::html::write_sweep(&sweep, &sweep_dir).unwrap();
    let check = browser::selfcheck(&browser, &page, &sweep_dir);
    let plots = usize::from(oit::compare::study::DRAWS_PLOTS);
    assert_eq!(check["images"], plots, "{check}");
    assert_eq!(check["loaded"], plots, "{check}");
    assert_eq!(check["rows"], sweep.runs.len(), "{check}");
    assert_eq!(check["sorts"], true, "{check}");
    let _ = std::fs::remove_dir_all(&dir);
}

/// FLIP's 99th percentile sees what its mean hides: a 4x4 white patch on a
/// 64x64 grey frame is 0.4% of the pixels; the mean FLIP stays small, the
/// 99th percentile lands inside the patch's error.
#[test]
fn flip_p99_sees_a_small_bad_region_the_mean_hides() {
    let reference = grey(64, 64);
    let mut test = reference.clone();
    for y in 30..34 {
        for x in 30..34 {
            test.pixels[y * 64 + x] = [1.0, 1.0, 1.0, 1.0];
        }
    }
    let s = compare(&test, &reference).unwrap();
    let (Some(mean), Some(p99)) = (s.flip, s.flip_p99) else {
        // Built without the `flip` feature: both absent, never made up.
        assert_eq!((s.flip, s.flip_p99), (None, None));
        return;
    };
    assert!(
        mean < 0.02 && p99 > 0.3 && p99 > 10.0 * mean,
        "mean {mean}, p99 {p99}"
    );
    let same = compare(&reference, &reference).unwrap();
    assert_eq!((same.flip, same.flip_p99), (Some(0.0), Some(0.0)));
}
