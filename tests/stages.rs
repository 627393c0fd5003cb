//! The CPU frame's stage breakdown (`Timing::stages`): present on the CPU,
//! absent on the GPU, the A-buffer's parts nested inside its tile time, and
//! `oit throughput` printing it with the nanoseconds per fragment.

use oit::{Backend, RenderOptions, Strategy};

fn opts(strategy: Strategy, backend: Backend) -> RenderOptions {
    RenderOptions {
        backend,
        strategy,
        width: 96,
        height: 80,
        ..RenderOptions::default()
    }
}

/// The A-buffer's five timed parts, summed.
fn parts(a: &oit::frame::AbufferStages) -> f64 {
    a.raster_ms + a.place_ms + a.sort_ms + a.shade_ms + a.composite_ms
}

#[test]
fn cpu_frames_say_where_their_time_went() {
    let scene = oit::scene::presets::build("spheres:count=8,segments=10").unwrap();
    let f = oit::render(&scene, &opts(Strategy::ABuffer, Backend::Cpu)).unwrap();
    let s = f.timing.stages.expect("a CPU frame has its stages");
    let a = s.abuffer.expect("the A-buffer splits its tile time");
    let all = [
        s.vertex_ms,
        s.binning_ms,
        s.tiles_ms,
        s.opaque_ms,
        s.translucent_ms,
        s.gather_ms,
        a.raster_ms,
        a.place_ms,
        a.sort_ms,
        a.shade_ms,
        a.composite_ms,
    ];
    assert!(all.iter().all(|v| v.is_finite() && *v >= 0.0), "{s:?}");
    // Nested intervals of one thread per tile: the parts cannot exceed the
    // whole (a part counted twice, or timed outside the tile, would).
    let sum = parts(&a);
    assert!(sum <= s.translucent_ms, "{sum} > {}", s.translucent_ms);
    // And they are most of it, in the same unit: outside the five parts a
    // tile only sets up and hands back its buffers. A worker preempted
    // between two parts counts the wait in the whole alone, so one frame
    // can fall far below any fixed share on a loaded machine (a hundredth
    // failed once, while apt was installing beside the tests): the best of
    // up to eight frames must reach a tenth. A part in seconds instead of
    // ms would be a thousandth in every frame.
    let share = |s: &oit::frame::Stages| {
        parts(
            s.abuffer
                .as_ref()
                .expect("the A-buffer splits its tile time"),
        ) / s.translucent_ms
    };
    let mut best = sum / s.translucent_ms;
    for _ in 0..7 {
        if best >= 0.1 {
            break;
        }
        let again = oit::render(&scene, &opts(Strategy::ABuffer, Backend::Cpu)).unwrap();
        best = best.max(share(&again.timing.stages.unwrap()));
    }
    assert!(best >= 0.1, "the parts are at best {best} of the whole");
    // The serial stages and the tile loop happen within the frame's wall time.
    assert!(
        s.vertex_ms + s.binning_ms + s.tiles_ms + s.gather_ms <= f.timing.wall_ms,
        "{s:?} {:?}",
        f.timing
    );
    // Something was rasterized and shaded, and every tile ran its opaque
    // pass (here without opaque geometry: its buffers and the background),
    // summed over the tiles (a sum that lost its terms would read 0).
    assert!(a.shade_ms > 0.0 && a.composite_ms > 0.0 && a.raster_ms > 0.0 && f.stats.fragments > 0);
    assert!(s.opaque_ms > 0.0 && s.translucent_ms > 0.0, "{s:?}");

    // Other strategies time their tile work as a whole.
    let w = oit::render(
        &scene,
        &opts("wboit".parse::<Strategy>().unwrap(), Backend::Cpu),
    )
    .unwrap();
    let ws = w.timing.stages.unwrap();
    assert!(ws.abuffer.is_none() && ws.translucent_ms > 0.0, "{ws:?}");
}

/// `oit throughput --repeat 1` on `scene` at `size` (with `OIT_SIMD` set
/// to `simd` where given): its printed text, which must report success,
/// and the JSON object that ends it.
#[cfg(feature = "cli")]
fn throughput(scene: &str, size: &str, simd: Option<&str>) -> (String, serde_json::Value) {
    let mut cmd = std::process::Command::new(env!("CARGO_BIN_EXE_oit"));
    if let Some(cap) = simd {
        cmd.env("OIT_SIMD", cap);
    }
    let out = cmd
        .args([
            "throughput",
            "--scene",
            scene,
            "--size",
            size,
            "--repeat",
            "1",
        ])
        .output()
        .unwrap();
    let text = String::from_utf8_lossy(&out.stdout).into_owned();
    assert!(out.status.success(), "{simd:?}: {text}");
    let json = serde_json::from_str(&text[..text.rfind('}').unwrap() + 1]).unwrap();
    (text, json)
}

#[cfg(feature = "cli")]
#[test]
fn throughput_prints_the_breakdown() {
    let (text, json) = throughput("spheres:count=8,segments=10", "64x64", None);
    for stage in [
        "vertex stage",
        "binning",
        "raster pass",
        "place keys",
        "sort",
        "shade ",
        "composite",
        "lane-wise shading on",
        "ns of thread time per translucent fragment",
        "ns per triangle",
    ] {
        assert!(text.contains(stage), "no '{stage}' in {text}");
    }
    assert!(json["stages"]["abuffer"]["shade_ms"].as_f64().unwrap() > 0.0);
    assert!(json["stages"]["abuffer"]["composite_ms"].as_f64().unwrap() > 0.0);
    assert!(["scalar", "sse2", "avx2"].contains(&json["simd"].as_str().unwrap()));
    assert!(json["ns_per_fragment"].as_f64().unwrap() > 0.0);
}

/// `OIT_SIMD` caps the lane-wise instruction set a process uses, and
/// `oit throughput` reports the one in use: `scalar` and `sse2` as asked
/// (every x86-64 CPU runs SSE2), `avx2` or a name it does not know give
/// the widest this CPU runs (std's detection, which this test repeats).
#[cfg(feature = "cli")]
#[test]
fn oit_simd_caps_the_instruction_set() {
    let widest = if cfg!(target_arch = "x86_64") {
        if std::arch::is_x86_feature_detected!("avx2") {
            "avx2"
        } else {
            "sse2"
        }
    } else {
        "scalar"
    };
    let sse2 = if cfg!(target_arch = "x86_64") {
        "sse2"
    } else {
        "scalar"
    };
    for (cap, want) in [
        ("scalar", "scalar"),
        ("sse2", sse2),
        ("avx2", widest),
        ("avx512", widest),
    ] {
        let (text, json) = throughput("spheres:count=1,segments=6", "16x16", Some(cap));
        assert_eq!(json["simd"].as_str(), Some(want), "OIT_SIMD={cap}");
        assert!(
            text.contains(&format!("lane-wise shading on {want},")),
            "OIT_SIMD={cap}: {text}"
        );
    }
}

#[cfg(feature = "gpu")]
#[test]
fn gpu_frames_have_no_cpu_stages() {
    if !oit::gpu_available() {
        assert!(
            std::env::var("OIT_REQUIRE_GPU").map_or(true, |v| v != "1"),
            "OIT_REQUIRE_GPU=1 but no adapter"
        );
        eprintln!("skipping: no GPU adapter");
        return;
    }
    let scene = oit::scene::presets::build("cyclic").unwrap();
    let f = oit::render(&scene, &opts(Strategy::ABuffer, Backend::Gpu)).unwrap();
    assert!(f.timing.stages.is_none());
}
