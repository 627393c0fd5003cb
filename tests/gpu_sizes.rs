//! CPU and GPU agreement at many frame sizes, not one: coverage, fragment
//! counts and images of the shared glTF files at 64 to 1024 pixels and of
//! every preset at small sizes (issue 12: at one size the agreement tests
//! missed 4 pixels of AlphaBlendModeTest at 256x256 and 9 at 512x512).
//!
//! What is held exactly, at every size: the translucent and opaque
//! fragment counts (the pixels each back end covers; `tests/gpu.rs`'s
//! `coverage_matches` compares covered masks triangle by triangle).
//! What is held within a tolerance, and why, is at each [`Tolerance`]:
//! nothing but the alpha test of masked materials at their cutoff
//! (`MASKED`) and the specular highlights of the `shading` preset (`LIT`)
//! differs by more than 1/255.

#![cfg(feature = "gpu")]

mod common;
use common::gpu::{diff, gpu, presets};

use oit::scene::{AlphaMode, Scene};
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

/// How far a GPU image may be from the CPU's, coverage being equal.
struct Tolerance {
    /// Pixels differing by more than 1/255 in some channel.
    bad_pixels: usize,
    /// Largest channel difference.
    max: f32,
    /// RMSE over all channels.
    rmse: f64,
}

/// Unlit or gently lit scenes: the sort keys are the CPU's bit for bit
/// (`shaders/key.wgsl`) and coverage is equal, so what remains is the
/// shading arithmetic (GPU `exp`, `pow` within a few ULP, barycentrics
/// rebuilt in f32), far below 1/255. RMSE: `tests/gpu.rs`'s bound.
const SAME: Tolerance = Tolerance {
    bad_pixels: 0,
    max: 1.0,
    rmse: 1e-3,
};

/// The `shading` preset's shiny spheres: `pow` with exponents in the
/// hundreds amplifies a few ULP of its log on lavapipe to up to 0.011
/// (measured, 97x61), on a handful of pixels (2, 5, 2 at the three sizes);
/// 1/32 bounds that with room, and an order or coverage flip of an alpha
/// 0.5 layer of another colour would move a pixel by more.
const LIT: Tolerance = Tolerance {
    bad_pixels: usize::MAX,
    max: 1.0 / 32.0,
    rmse: 1e-3,
};

/// AlphaBlendModeTest as it is: its masked materials test a texture's
/// alpha against a cutoff, and the GPU's sampled alpha (f32 barycentrics,
/// bilinear weights, `log2` for the level) is within rounding of the
/// CPU's, not equal, so a pixel whose alpha lies within that rounding of
/// the cutoff is kept on one back end and discarded on the other: a whole
/// layer of difference (up to 0.73), hence no RMSE bound. Measured on
/// lavapipe: 0, 0, 2, 2, 5 such pixels at 64 to 1024; the same scene with
/// the alpha test off (`unmasked`) differs nowhere.
const MASKED: Tolerance = Tolerance {
    bad_pixels: 8,
    max: 1.0,
    rmse: 1.0,
};

/// Coverage equal (the fragment counts), image within `tol`.
fn assert_agrees(what: &str, cpu: &Frame, g: &Frame, tol: &Tolerance) {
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
    assert!(d.rmse <= tol.rmse, "{what}: RMSE {:.3e} ({d:?})", d.rmse);
    assert!(d.bad_pixels <= tol.bad_pixels, "{what}: {d:?}");
    assert!(d.max <= tol.max, "{what}: {d:?}");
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
        assert_agrees(&format!("Duck.glb {s}x{s}"), &cpu, &g, &SAME);
    }
}

#[test]
fn alpha_blend_mode_test_agrees_at_every_size() {
    if gpu().is_none() {
        return;
    }
    let scene = gltf("AlphaBlendModeTest.glb");
    let mut unmasked = scene.clone();
    for m in &mut unmasked.materials {
        if matches!(m.alpha_mode, AlphaMode::Mask { .. }) {
            m.alpha_mode = AlphaMode::Opaque;
        }
    }
    for s in FILE_SIZES {
        let (cpu, g) = both(&scene, s, s);
        assert_agrees(
            &format!("AlphaBlendModeTest.glb {s}x{s}"),
            &cpu,
            &g,
            &MASKED,
        );
        let (cpu, g) = both(&unmasked, s, s);
        assert_agrees(
            &format!("AlphaBlendModeTest.glb unmasked {s}x{s}"),
            &cpu,
            &g,
            &SAME,
        );
    }
}

#[test]
fn presets_agree_at_small_sizes() {
    if gpu().is_none() {
        return;
    }
    for (spec, scene) in presets() {
        for (w, h) in [(48, 48), (97, 61), (160, 160)] {
            let (cpu, g) = both(&scene, w, h);
            let tol = if spec == "shading" { &LIT } else { &SAME };
            assert_agrees(&format!("preset {spec} {w}x{h}"), &cpu, &g, tol);
        }
    }
}
