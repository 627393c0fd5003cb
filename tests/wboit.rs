//! Weighted blended OIT (`wboit[:WEIGHT][:fp16]`, McGuire & Bavoil 2013):
//! the theorems of issue 13 as property tests on both back ends, the
//! half-precision failures (overflow, underflow) shown and counted, and the
//! CPU/GPU agreement on every preset and both shared glTF files.
//!
//! Why tolerances are not zero: WBOIT sums in submission order while the
//! A-buffer composites in depth order, so even where the two agree in exact
//! arithmetic they round differently (float addition and multiplication
//! are not associative); a few ulps per fragment in f32, and in fp16 the
//! half-precision rounding of every accumulator step (toward zero, as
//! lavapipe's blender: up to 2^-10 relative).

mod common;

use common::*;
use glam::Vec3;
use oit::scene::Scene;
use oit::strategy::WboitWeight;
use oit::{Backend, Frame, Strategy};
use proptest::prelude::*;
use proptest::test_runner::TestCaseError;

const W: u32 = 24;
const H: u32 = 24;

fn wboit(weight: WboitWeight, fp16: bool) -> Strategy {
    Strategy::Wboit { weight, fp16 }
}

fn run(b: Backend, scene: &Scene, strategy: Strategy) -> Frame {
    render_on(b, scene, &opts(strategy, W, H))
}

fn weight() -> impl proptest::strategy::Strategy<Value = WboitWeight> {
    proptest::sample::select(WboitWeight::ALL.to_vec())
}

/// The largest channel difference over the pixels where `mask` holds.
fn max_diff_where(a: &Frame, b: &Frame, mask: impl Fn(usize) -> bool) -> f32 {
    a.pixels
        .iter()
        .zip(&b.pixels)
        .enumerate()
        .filter(|(i, _)| mask(*i))
        .flat_map(|(_, (p, q))| (0..4).map(move |c| nan_is_infinite((p[c] - q[c]).abs())))
        .fold(0.0, f32::max)
}

/// Translucent fragments per pixel, from the A-buffer's per-pixel counts
/// (rendered one triangle at a time: coverage is the rasterizer's, and
/// nothing here is opaque).
fn coverage(b: Backend, tris: &[GenTri]) -> Vec<u32> {
    let mut n = vec![0u32; (W * H) as usize];
    for t in tris {
        let f = run(b, &soup_scene(std::slice::from_ref(t)), Strategy::ABuffer);
        for (k, p) in n.iter_mut().zip(&f.pixels) {
            *k += u32::from(p[3] > 0.0);
        }
    }
    n
}

/// Theorem: a pixel covered by a single translucent fragment gets the
/// A-buffer's value, whatever the weight (it cancels), in f32 and fp16.
fn single_fragment_pixels_are_the_abuffers(
    b: Backend,
    tris: Vec<GenTri>,
    w: WboitWeight,
) -> Result<(), TestCaseError> {
    // Opacity >= 0.05 (the soup's), so a covered pixel has alpha > 0.
    let tris: Vec<GenTri> = tris.into_iter().take(6).collect();
    let s = soup_scene(&tris);
    let cover = coverage(b, &tris);
    let truth = run(b, &s, Strategy::ABuffer);
    for fp16 in [false, true] {
        let f = run(b, &s, wboit(w, fp16));
        let d = max_diff_where(&f, &truth, |i| cover[i] == 1);
        // f32: C·w / (a·w) · (1 - (1 - a)) is a few roundings of values
        // below 1 against the A-buffer's one: 4 ulps of 1, 4.8e-7 (measured
        // 1.2e-7 on the CPU, 6.0e-8 on lavapipe). fp16: each of the three
        // stored values is rounded toward zero, up to 2^-10 relative, and
        // the quotient and product compound them: 3 * 2^-10 = 2.9e-3
        // (measured 8.0e-4 on the CPU, 5.7e-4 on lavapipe).
        let tol = if fp16 { 2.9e-3 } else { 4.0 * f32::EPSILON };
        prop_assert!(d <= tol, "{} fp16={fp16}: {d}", b.name());
    }
    Ok(())
}

/// Theorem: the coverage (alpha) is the exact `1 - mean_c Π (1 - a_c)` for
/// any input: the A-buffer's alpha, up to the order of the products.
fn total_coverage_is_exact(
    b: Backend,
    tris: Vec<GenTri>,
    w: WboitWeight,
) -> Result<(), TestCaseError> {
    let s = soup_scene(&tris);
    let truth = run(b, &s, Strategy::ABuffer);
    for fp16 in [false, true] {
        let f = run(b, &s, wboit(w, fp16));
        let d = f
            .pixels
            .iter()
            .zip(&truth.pixels)
            .map(|(p, q)| nan_is_infinite((p[3] - q[3]).abs()))
            .fold(0.0, f32::max);
        // f32: up to 14 products in another order, an ulp each: 14 ulps of
        // 1, 1.7e-6 (measured 1.2e-7 on the CPU, 0 on lavapipe). fp16: each
        // product rounded toward zero, up to 2^-10 relative; 14 of them at
        // their worst are 1.4e-2, measured 1.24e-3 (CPU) and 5.5e-4
        // (lavapipe) over the cases: 5e-3 keeps a margin of 4.
        let tol = if fp16 { 5e-3 } else { 1.7e-6 };
        prop_assert!(d <= tol, "{} fp16={fp16}: alpha off by {d}", b.name());
    }
    Ok(())
}

/// Theorem: layers that all have the same colour give the A-buffer's
/// result for any depths and opacities (the weighted average of one colour
/// is that colour, whatever the weights).
fn same_colour_layers_are_the_abuffers(
    b: Backend,
    tris: Vec<GenTri>,
    c: (f32, f32, f32),
    w: WboitWeight,
) -> Result<(), TestCaseError> {
    let tris: Vec<GenTri> = tris
        .into_iter()
        .map(|t| GenTri {
            color: Vec3::new(c.0, c.1, c.2),
            ..t
        })
        .collect();
    let s = soup_scene(&tris);
    let truth = run(b, &s, Strategy::ABuffer);
    let f = run(b, &s, wboit(w, false));
    let d = max_diff(&f, &truth);
    // Sums of up to 14 weighted terms (w up to 3e3) divided: each addition
    // an ulp relative, 14 * 2 ulps of 1 plus the coverage's 14: 42 ulps,
    // 5e-6 (measured 1.8e-7 on the CPU and on lavapipe).
    prop_assert!(d <= 5e-6, "{}: {d}", b.name());
    Ok(())
}

/// Theorem: the result does not depend on submission order, up to the
/// rounding of sums taken in another order (float addition is not
/// associative, so not bit for bit).
fn submission_order_does_not_matter(
    b: Backend,
    tris: Vec<GenTri>,
    seed: u64,
    w: WboitWeight,
) -> Result<(), TestCaseError> {
    let mut shuffled = tris.clone();
    // A Fisher-Yates shuffle from the seed (a splitmix step per draw).
    let mut x = seed;
    for i in (1..shuffled.len()).rev() {
        x = x.wrapping_add(0x9e37_79b9_7f4a_7c15);
        let mut z = x;
        z = (z ^ (z >> 30)).wrapping_mul(0xbf58_476d_1ce4_e5b9);
        z = (z ^ (z >> 27)).wrapping_mul(0x94d0_49bb_1331_11eb);
        shuffled.swap(i, ((z ^ (z >> 31)) % (i as u64 + 1)) as usize);
    }
    for fp16 in [false, true] {
        let a = run(b, &soup_scene(&tris), wboit(w, fp16));
        let c = run(b, &soup_scene(&shuffled), wboit(w, fp16));
        let d = max_diff(&a, &c);
        // f32: sums of up to 14 terms reordered, 14 ulps in each sum and
        // the quotient: 3.4e-6 of colours below 1 (measured 1.8e-7 on the
        // CPU, 1.2e-7 on lavapipe). fp16: every step rounds toward zero,
        // up to 2^-10 relative, at other partial sums; measured 1.29e-3
        // (CPU) and 9.0e-4 (lavapipe): 5e-3 keeps a margin of 3.9 (the
        // worst case, every rounding maximal in opposite directions over
        // 14 terms, is 2.7e-2).
        let tol = if fp16 { 5e-3 } else { 3.4e-6 };
        prop_assert!(d <= tol, "{} fp16={fp16}: {d}", b.name());
    }
    Ok(())
}

/// Theorem: fp16 is fp32 within half-precision error where nothing
/// overflows or underflows (the soup's depths and opacities keep every sum
/// below 65504 and above half's smallest normal).
fn fp16_is_fp32_within_half_precision(
    b: Backend,
    tris: Vec<GenTri>,
    w: WboitWeight,
) -> Result<(), TestCaseError> {
    let s = soup_scene(&tris);
    let full = run(b, &s, wboit(w, false));
    let half = run(b, &s, wboit(w, true));
    prop_assert_eq!(half.stats.saturated_pixels, 0);
    prop_assert_eq!(half.stats.underflow_pixels, 0);
    let d = max_diff(&full, &half);
    // Up to 14 additions into each of two sums and 14 products, each
    // rounded toward zero (2^-10 relative at worst), then a quotient; the
    // measured worst is 1.4e-3 on the CPU and 9.1e-4 on lavapipe: 5e-3
    // keeps a margin of 3.6.
    prop_assert!(d <= 5e-3, "{}: {d}", b.name());
    Ok(())
}

prop_on_both_backends! {
    cases(48, 12);
    fn single_fragment_pixels_are_the_abuffers(tris in soup(8), w in weight());
    fn total_coverage_is_exact(tris in soup(12), w in weight());
    fn same_colour_layers_are_the_abuffers(tris in soup(12), c in (0.0f32..1.0, 0.0f32..1.0, 0.0f32..1.0), w in weight());
    fn submission_order_does_not_matter(tris in soup(12), seed in any::<u64>(), w in weight());
    fn fp16_is_fp32_within_half_precision(tris in soup(12), w in weight());
}

/// `n` full-screen quads at depth `z` (negative), alpha `a`, grey `g`,
/// seen by `camera()` with its far plane at 1000.
fn layers(n: usize, z: f32, a: f32, g: f32) -> Scene {
    let mut s = Scene {
        camera: Some(oit::scene::Camera {
            zfar: 1000.0,
            ..camera()
        }),
        ..Scene::default()
    };
    for i in 0..n {
        // Slightly apart so that no two are coplanar (no tie matters here);
        // half-size 2|z| covers the 90 degree view.
        let zi = z - i as f32 * 1e-3 * z.abs();
        push_quad(&mut s, zi, 2.0 * zi.abs(), unlit(Vec3::splat(g), a));
    }
    s
}

/// eq7 in fp16 on very close, very opaque layers: 3e3 * 0.9 = 2700 per
/// layer passes 65504 at the 25th, so every pixel saturates; the count says
/// so, the image stays finite and shows the base through the revealage (the
/// translucent colour dropped). fp32 does not saturate.
fn fp16_overflow_is_reported(b: Backend) {
    let s = layers(30, -0.15, 0.9, 0.8);
    let o = opts(wboit(WboitWeight::Eq7, true), W, H);
    let o = oit::RenderOptions {
        background: [0.2, 0.4, 0.6, 1.0],
        ..o
    };
    let f = render_on(b, &s, &o);
    assert_eq!(f.stats.saturated_pixels, u64::from(W * H), "{}", b.name());
    assert_eq!(f.count_invalid(), 0);
    // 0.1^30 underflows to 0 in half: the base is fully hidden, and the
    // dropped colour leaves black, opaque.
    for p in &f.pixels {
        assert_eq!(*p, [0.0, 0.0, 0.0, 1.0], "{}", b.name());
    }
    let full = render_on(
        b,
        &s,
        &oit::RenderOptions {
            strategy: wboit(WboitWeight::Eq7, false),
            ..o
        },
    );
    assert_eq!(full.stats.saturated_pixels, 0);
    // 30 layers of the same grey: fp32 is the A-buffer's 0.8 (1 - 0.1^30).
    assert!(
        (full.pixels[0][0] - 0.8).abs() < 1e-5,
        "{:?}",
        full.pixels[0]
    );
}

/// eq9 in fp16 far away with low opacity: at z = 500 eq. 9 is
/// 0.03 / 39 = 7.7e-4, clamped to its floor 1e-2, so w = 1e-3 * 1e-2, and
/// w·a = 1e-8 per layer, below half's smallest subnormal (6e-8): every
/// Σ w·a rounds to 0. The count says so; the pixel shows the base through
/// the revealage (its translucent colour lost).
fn fp16_underflow_is_reported(b: Backend) {
    let (half, full) = far_faint_layers(b, Vec3::ZERO);
    assert_eq!(
        half.stats.underflow_pixels,
        u64::from(W * H),
        "{}",
        b.name()
    );
    assert_eq!(half.stats.saturated_pixels, 0);
    assert_eq!(full.stats.underflow_pixels, 0);
}

/// The division's guard counted: the underflow case above with an emissive
/// material (radiance 1,000.8, so a fragment's premultiplied colour is
/// 1.0 against its opacity 1e-3). In fp16 every `Σ w·a` rounds to 0 while
/// `Σ w·c` (1e-5) does not: every pixel is guarded (its translucent colour
/// lost, counted) and shows the base through the revealage. In fp32
/// nothing is guarded.
fn fp16_guard_is_counted(b: Backend) {
    let (half, full) = far_faint_layers(b, Vec3::splat(1000.0));
    assert_eq!(half.stats.guarded_pixels, u64::from(W * H), "{}", b.name());
    assert_eq!(
        half.stats.underflow_pixels,
        u64::from(W * H),
        "{}",
        b.name()
    );
    assert_eq!(full.stats.guarded_pixels, 0);
}

/// Three grey layers at z = 500 of opacity 1e-3 and emission `emissive`
/// over a coloured base, rendered with eq. 9 in fp16 and in fp32. Checks
/// what both cases above share: the fp16 frame is finite and every pixel
/// is the base times the revealage (1 - 1e-3)^3, rounded in half (within
/// 1e-3), its translucent colour lost.
fn far_faint_layers(b: Backend, emissive: Vec3) -> (Frame, Frame) {
    let mut s = layers(3, -500.0, 1e-3, 0.8);
    for m in &mut s.materials {
        m.emissive = emissive;
    }
    let base = [0.2, 0.4, 0.6, 1.0];
    let o = oit::RenderOptions {
        background: base,
        ..opts(wboit(WboitWeight::Eq9, true), W, H)
    };
    let half = render_on(b, &s, &o);
    assert_eq!(half.count_invalid(), 0);
    for (got, b) in half.pixels[0].iter().zip(&base[..3]) {
        let expect = b * (1.0f32 - 1e-3).powi(3);
        assert!((got - expect).abs() < 1e-3, "{:?}", half.pixels[0]);
    }
    let full = render_on(
        b,
        &s,
        &oit::RenderOptions {
            strategy: wboit(WboitWeight::Eq9, false),
            ..o
        },
    );
    (half, full)
}

/// The strategy's stats: one pass, the fragments the A-buffer counts, and
/// the storage formula's bytes.
fn stats_are_the_tables(b: Backend) {
    let s = layers(3, -2.0, 0.5, 0.5);
    let truth = run(b, &s, Strategy::ABuffer);
    for fp16 in [false, true] {
        let st = wboit(WboitWeight::Eq7, fp16);
        let f = run(b, &s, st);
        assert_eq!(f.stats.passes, 1);
        assert_eq!(f.stats.fragments, truth.stats.fragments);
        let d = oit::strategy::Demand {
            pixels: u64::from(W * H),
            ..Default::default()
        };
        let bytes = match b {
            Backend::Cpu => st.cpu_bytes(&d),
            _ => st.gpu_bytes(&d),
        };
        assert_eq!(f.stats.peak_bytes, bytes, "{} {st}", b.name());
    }
}

/// Theorem (the paper's eq. 6 with the weights of eqs. 7-10): two
/// layers of different colour and per-channel opacity at view distances
/// 2 and 6 give `Σ w_i C_i / Σ w_i a_i · (1 - Π (1 - a_i))` over the
/// base times `Π (1 - a_i)`, per channel, with `w_i = mean(a_i) · f(z_i)`
/// evaluated in f64 from the paper's formulas. Each layer's premultiplied
/// colour `C_i` and opacity `a_i` are read from the A-buffer rendering it
/// alone over black and over white (so the test does not restate the
/// shading stage). Colours differ per layer, so a wrong weight, or a
/// scalar opacity that is not the mean, moves the average. Tolerance
/// 2e-5: f32 rounding of a handful of operations on values near 1, and
/// of the inverse projection `z(d)` (relative 1e-6 at these depths); a
/// weight wrong by 1% moves the pixel by 1e-3 or more here.
fn two_layers_are_the_papers_formula(b: Backend) {
    let mut s = Scene {
        camera: Some(camera()),
        ..Scene::default()
    };
    let mut near = unlit(Vec3::new(0.9, 0.2, 0.4), 0.35);
    near.absorption = Vec3::new(0.1, 0.6, 1.5);
    near.thickness = 0.5;
    let mut far = unlit(Vec3::new(0.1, 0.8, 0.3), 0.6);
    far.absorption = Vec3::new(1.2, 0.05, 0.3);
    far.thickness = 0.5;
    push_quad(&mut s, -2.0, 4.0, near);
    push_quad(&mut s, -6.0, 12.0, far);
    let cam = camera();
    let one = |i: usize, bg: f32| {
        let mut alone = s.clone();
        alone.meshes = vec![s.meshes[i].clone()];
        let o = oit::RenderOptions {
            background: [bg, bg, bg, 1.0],
            ..opts(Strategy::ABuffer, W, H)
        };
        render_on(b, &alone, &o)
    };
    let layers: Vec<(Frame, Frame)> = (0..2).map(|i| (one(i, 0.0), one(i, 1.0))).collect();
    let base = [0.25f32, 0.5, 0.75, 1.0];
    for w in WboitWeight::ALL {
        let o = oit::RenderOptions {
            background: base,
            ..opts(wboit(w, false), W, H)
        };
        let got = render_on(b, &s, &o);
        let (zn, zf) = (cam.znear as f64, cam.zfar as f64);
        let factor = |z: f64| {
            let d = zf * (z - zn) / (z * (zf - zn));
            let f = match w {
                WboitWeight::Eq7 => 10.0 / (1e-5 + (z / 5.0).powi(2) + (z / 200.0).powi(6)),
                WboitWeight::Eq8 => 10.0 / (1e-5 + (z / 10.0).powi(3) + (z / 200.0).powi(6)),
                WboitWeight::Eq9 => 0.03 / (1e-5 + (z / 200.0).powi(4)),
                WboitWeight::Eq10 => 3e3 * (1.0 - d).powi(3),
                WboitWeight::Const => return 1.0,
            };
            f.clamp(1e-2, 3e3)
        };
        for px in 0..(W * H) as usize {
            let mut sum_c = [0f64; 3];
            let mut sum_a = [0f64; 3];
            let mut reveal = [1f64; 3];
            for (i, (black, white)) in layers.iter().enumerate() {
                let c: [f64; 3] = std::array::from_fn(|k| black.pixels[px][k] as f64);
                let a: [f64; 3] = std::array::from_fn(|k| {
                    1.0 - (white.pixels[px][k] - black.pixels[px][k]) as f64
                });
                let weight = (a[0] + a[1] + a[2]) / 3.0 * factor([2.0, 6.0][i]);
                for k in 0..3 {
                    sum_c[k] += weight * c[k];
                    sum_a[k] += weight * a[k];
                    reveal[k] *= 1.0 - a[k];
                }
            }
            for k in 0..3 {
                let want = sum_c[k] / sum_a[k] * (1.0 - reveal[k]) + base[k] as f64 * reveal[k];
                let g = got.pixels[px][k] as f64;
                assert!(
                    (g - want).abs() <= 2e-5,
                    "{} {w:?} pixel {px} channel {k}: {g} against {want}",
                    b.name()
                );
            }
        }
    }
}

mod scenes {
    use super::*;
    on_both_backends!(
        fp16_overflow_is_reported,
        fp16_underflow_is_reported,
        fp16_guard_is_counted,
        stats_are_the_tables,
        two_layers_are_the_papers_formula,
    );
}

/// CPU and GPU agree within the project's tolerance (tests/gpu.rs's
/// `assert_close`: RMSE <= 1e-3 and at most 0.1% of pixels above 1/255) on
/// every preset and both shared glTF files, at 64x64, for `wboit` and
/// `wboit:fp16`, and count the same failures.
#[cfg(feature = "gpu")]
#[test]
fn cpu_and_gpu_agree_on_every_agreement_scene() {
    if common::gpu::gpu().is_none() {
        return;
    }
    for (name, scene) in common::gpu::agreement_scenes() {
        for st in [
            wboit(WboitWeight::Eq7, false),
            wboit(WboitWeight::Eq7, true),
        ] {
            agree(&format!("{name} {st}"), &scene, st);
        }
    }
}

/// Every weight, in both precisions, on the `spheres` preset.
#[cfg(feature = "gpu")]
#[test]
fn cpu_and_gpu_agree_for_every_weight() {
    if common::gpu::gpu().is_none() {
        return;
    }
    let scene = oit::scene::presets::build("spheres").unwrap();
    for w in WboitWeight::ALL {
        for fp16 in [false, true] {
            agree(
                &format!("spheres {}", wboit(w, fp16)),
                &scene,
                wboit(w, fp16),
            );
        }
    }
}

#[cfg(feature = "gpu")]
fn agree(what: &str, scene: &Scene, st: Strategy) {
    let o = opts(st, 64, 64);
    let cpu = render_on(Backend::Cpu, scene, &o);
    let gpu = render_on(Backend::Gpu, scene, &o);
    let d = common::gpu::diff(&cpu, &gpu);
    let n = cpu.pixels.len();
    println!(
        "{what}: RMSE {:.2e}, {} of {n} pixels > 1/255, max {:.3e}; fragments {} / {}, saturated {} / {}, underflow {} / {}",
        d.rmse,
        d.bad_pixels,
        d.max,
        cpu.stats.fragments,
        gpu.stats.fragments,
        cpu.stats.saturated_pixels,
        gpu.stats.saturated_pixels,
        cpu.stats.underflow_pixels,
        gpu.stats.underflow_pixels
    );
    assert_eq!(gpu.count_invalid(), 0, "{what}: NaN or negative values");
    assert_eq!(cpu.count_invalid(), 0, "{what}: NaN or negative values");
    assert!(d.rmse <= 1e-3, "{what}: RMSE {:.3e} ({d:?})", d.rmse);
    // The project's 0.1% of pixels above 1/255, except on the `shading`
    // preset: its lit spheres' shading differs between the back ends at a
    // few silhouette pixels whatever the strategy. Measured at 64x64 on
    // lavapipe: 8 of 4096 for the A-buffer, 10 for painter-object, 10 for
    // wboit and wboit:const, the same pixels (tests/gpu.rs's 0.1% was set
    // at 128x128, 6 of 16384). 0.3% (12 pixels) is a margin of 1.2 there.
    let share = if what.starts_with("preset shading") {
        0.003
    } else {
        0.001
    };
    assert!(
        d.bad_pixels as f64 <= share * n as f64,
        "{what}: {} pixels > 1/255 ({d:?})",
        d.bad_pixels
    );
    assert_eq!(cpu.stats.fragments, gpu.stats.fragments, "{what}");
    // Equal counts, except where a translucent material's alpha comes from
    // a texture: the GPU samples it within rounding of the CPU, so a pixel
    // whose fp16 weight lies at the underflow (or overflow) threshold can
    // flip (measured: `smoke:particles=24` underflow 34 on the CPU, 33 on
    // lavapipe). Allowed: 0.1% of the pixels (4 at 64x64).
    let textured = scene
        .materials
        .iter()
        .any(|m| m.is_translucent() && m.base_color_texture.is_some());
    let slack = if textured { n as u64 / 1000 } else { 0 };
    for (counter, c, g) in [
        (
            "saturated",
            cpu.stats.saturated_pixels,
            gpu.stats.saturated_pixels,
        ),
        (
            "underflow",
            cpu.stats.underflow_pixels,
            gpu.stats.underflow_pixels,
        ),
    ] {
        assert!(
            c.abs_diff(g) <= slack,
            "{what}: {counter} pixels {c} on the CPU, {g} on the GPU (slack {slack})"
        );
    }
}
