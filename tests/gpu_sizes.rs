//! CPU and GPU agreement at many frame sizes, not one: coverage, fragment
//! counts and images of the shared glTF files at 64 to 1024 pixels and of
//! every preset at small sizes (issue 12: at one size the agreement tests
//! missed 4 pixels of AlphaBlendModeTest at 256x256 and 9 at 512x512).
//!
//! What is held exactly, at every size: the translucent and opaque
//! fragment counts (the pixels each back end covers; `tests/gpu.rs`'s
//! `coverage_matches` compares covered masks triangle by triangle).
//! What is held within a tolerance, and why, is at `assert_agrees`.

#![cfg(feature = "gpu")]

mod common;
use common::gpu::{diff, gpu};

use oit::scene::Scene;
use oit::{Backend, Frame, RenderOptions, Strategy};

/// Renders `scene` at `w x h` with the A-buffer on both back ends.
fn both(scene: &Scene, w: u32, h: u32) -> (Frame, Frame) {
    let o = RenderOptions {
        strategy: Strategy::ABuffer,
        width: w,
        height: h,
        ..RenderOptions::default()
    };
    let cpu = oit::render(scene, &o).unwrap_or_else(|e| panic!("CPU {w}x{h}: {e}"));
    let g = gpu()
        .expect("checked by the caller")
        .render(
            scene,
            &RenderOptions {
                backend: Backend::Gpu,
                ..o
            },
        )
        .unwrap_or_else(|e| panic!("GPU {w}x{h}: {e}"));
    (cpu, g)
}

/// Coverage equal, image within tolerance. The tolerance: at most
/// `max_bad` pixels differ by more than 1/255. Coverage is the same (the
/// counts), so such a pixel is one where two surfaces cross and their
/// (depth, primitive id) order flips: the sort keys are the CPU's bit for
/// bit (`shaders/key.wgsl`), but the shading of each fragment is not
/// (GPU `exp`, `pow` within a few ULP; barycentrics rebuilt in f32), and
/// neither are the pixels' colours, so only an order flip moves a pixel
/// by more than 1/255. RMSE <= 1e-3, `tests/gpu.rs`'s bound for all scenes.
fn assert_agrees(what: &str, cpu: &Frame, g: &Frame, max_bad: usize) {
    let d = diff(cpu, g);
    println!(
        "{what}: RMSE {:.2e}, {} pixels > 1/255 (max {:.3}) at {:?}; fragments {} / {}, opaque {} / {}",
        d.rmse,
        d.bad_pixels,
        d.max,
        d.first_bad,
        cpu.stats.fragments,
        g.stats.fragments,
        cpu.stats.opaque_fragments,
        g.stats.opaque_fragments
    );
    assert_eq!(
        cpu.stats.fragments, g.stats.fragments,
        "{what}: translucent fragments"
    );
    assert_eq!(
        cpu.stats.opaque_fragments, g.stats.opaque_fragments,
        "{what}: opaque fragments"
    );
    assert!(d.rmse <= 1e-3, "{what}: RMSE {:.3e} ({d:?})", d.rmse);
    assert!(d.bad_pixels <= max_bad, "{what}: {d:?}");
}

fn gltf(name: &str) -> Scene {
    let dir = std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("scenes");
    oit::scene::gltf::load(&dir.join(name)).unwrap_or_else(|e| panic!("{name}: {e}"))
}

const FILE_SIZES: [u32; 5] = [64, 128, 256, 512, 1024];

#[test]
fn duck_agrees_at_every_size() {
    if gpu().is_none() {
        return;
    }
    let mut duck = gltf("Duck.glb");
    duck.force_alpha(0.5).unwrap();
    for s in FILE_SIZES {
        let (cpu, g) = both(&duck, s, s);
        assert_agrees(&format!("Duck.glb {s}x{s}"), &cpu, &g, 0);
    }
}

#[test]
fn alpha_blend_mode_test_agrees_at_every_size() {
    if gpu().is_none() {
        return;
    }
    let scene = gltf("AlphaBlendModeTest.glb");
    for s in FILE_SIZES {
        let (cpu, g) = both(&scene, s, s);
        assert_agrees(&format!("AlphaBlendModeTest.glb {s}x{s}"), &cpu, &g, 0);
    }
}

#[test]
fn presets_agree_at_small_sizes() {
    if gpu().is_none() {
        return;
    }
    for name in oit::scene::presets::names() {
        // `deep`'s 4096 layers cost minutes on lavapipe; 48 show the same.
        let spec = if name == "deep" { "deep:layers=48" } else { name };
        let scene = oit::scene::presets::build(spec).unwrap();
        for (w, h) in [(48, 48), (97, 61), (160, 160)] {
            let (cpu, g) = both(&scene, w, h);
            assert_agrees(&format!("preset {spec} {w}x{h}"), &cpu, &g, 0);
        }
    }
}
