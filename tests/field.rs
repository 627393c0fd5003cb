//! The field's test scenes (`src/scene/field.rs`) and motion (`oit compare
//! --orbit`): every new preset renders with every strategy on the CPU
//! (the GPU agreement tests cover them through `common::gpu::presets`),
//! exact strategies match the A-buffer where the strategy table says they
//! are exact, the scenes have the structure their descriptions claim, and
//! along an orbit painters pop while exact strategies score 0.

mod common;

use common::max_diff;
use oit::compare::{self, orbit::Orbit, RunSpec};
use oit::pipeline::analysis::analyze;
use oit::scene::presets;
use oit::scene::AlphaMode;
use oit::{Backend, OpacityModel, RenderOptions, Strategy};

const FIELD: [&str; 5] = ["hair", "smoke", "foliage", "shells", "order"];

fn options(strategy: Strategy, size: u32) -> RenderOptions {
    RenderOptions {
        strategy,
        width: size,
        height: size,
        ..RenderOptions::default()
    }
}

/// The field's presets as the tests render them: scaled down (as
/// `common::gpu::presets` has them, and `hair` with 60 strands).
fn field_scenes() -> Vec<(String, oit::Scene)> {
    let mut v: Vec<(String, oit::Scene)> = common::gpu::presets()
        .into_iter()
        .filter(|(spec, _)| FIELD.iter().any(|f| spec.starts_with(f)))
        .map(|(spec, s)| (spec.to_string(), s))
        .collect();
    v.push((HAIR.into(), presets::build(HAIR).unwrap()));
    assert_eq!(v.len(), FIELD.len());
    v
}

/// `hair` at a depth lavapipe peels in seconds (at most 9 layers at 48x48).
const HAIR: &str = "hair:strands=60,segments=4";

#[test]
fn every_field_preset_renders_with_every_strategy_and_the_exact_ones_agree() {
    for (spec, scene) in field_scenes() {
        let base = options(Strategy::ABuffer, 48);
        let truth = oit::render(&scene, &base).unwrap();
        let a = analyze(&scene, &base).unwrap();
        assert!(
            a.depth_complexity.max >= 1,
            "{spec}: something translucent in view"
        );
        for s in Strategy::EVERY_KIND {
            if s == Strategy::ZBuffer {
                // Refuses any translucent fragment in view, as it must.
                assert!(
                    oit::render(&scene, &options(s, 48)).is_err(),
                    "{spec} zbuffer"
                );
                continue;
            }
            let f = oit::render(&scene, &options(s, 48))
                .unwrap_or_else(|e| panic!("{spec} {}: {e}", s.label()));
            assert!(
                f.pixels.iter().flatten().all(|v| v.is_finite()),
                "{spec} {}: a non-finite pixel",
                s.label()
            );
            assert_eq!(
                f.stats.fragments,
                truth.stats.fragments,
                "{spec} {}",
                s.label()
            );
            if s.exact_for(
                a.depth_complexity.max,
                a.painter_object.exact,
                a.painter_triangle.exact,
            ) {
                // Exact strategies composite the same fragments in the same
                // order; only their association of the `over` products
                // differs (dual peeling joins two halves, hybrid a tail):
                // 1e-5 is a few hundred f32 ulps at 1. `wboit:fp16` is
                // exact for one layer up to its half-precision targets:
                // 11 significant bits, a few roundings of values up to 1
                // (measured 2.5e-4 on `order`), so 1e-3.
                let tol = match s {
                    Strategy::Wboit { fp16: true, .. } => 1e-3,
                    _ => 1e-5,
                };
                let d = max_diff(&f, &truth);
                assert!(d <= tol, "{spec} {}: {d} from the A-buffer", s.label());
            }
        }
    }
}

#[test]
fn field_scenes_have_the_structure_they_claim() {
    let at = |spec: &str, size: u32| {
        let scene = presets::build(spec).unwrap();
        let a = analyze(&scene, &options(Strategy::ABuffer, size)).unwrap();
        (scene, a)
    };
    // hair: thousands of strands, depth complexity in the hundreds (its
    // ponytail) at 256x256; ribbons are one or two pixels wide: most
    // strand pixels have a neighbour across the strand that it misses.
    let (hair, a) = at("hair", 256);
    assert!(
        hair.meshes.len() > 1000,
        "{} strands",
        hair.meshes.len() - 1
    );
    assert!(
        a.depth_complexity.max >= 100,
        "hair depth complexity {}",
        a.depth_complexity.max
    );
    // smoke: textured camera-facing quads, hundreds of layers where dense.
    let (smoke, a) = at("smoke", 256);
    assert!(smoke
        .materials
        .iter()
        .all(|m| m.base_color_texture.is_some()));
    assert!(
        a.depth_complexity.max >= 100,
        "smoke depth {}",
        a.depth_complexity.max
    );
    // foliage: masked and blended leaves and opaque bark in one view.
    let (_, a) = at("foliage", 256);
    assert!(a.primitives.opaque > 0 && a.primitives.masked > 0 && a.primitives.blended > 0);
    // shells: nested spheres: no painter's order is exact.
    let (_, a) = at("shells", 128);
    assert!(!a.painter_object.exact && a.depth_complexity.max >= 6);
    // order: one translucent layer over opaque symbols: painters exact.
    let (_, a) = at("order", 128);
    assert!(a.painter_object.exact && a.depth_complexity.max == 1);
}

/// The masked leaves are cut out by their texture: with the cutoff at 0
/// every texel passes and the leaves cover whole quads; at 0.5 their shape;
/// above 1 nothing of them is left (bark only). Counted as covered pixels
/// of the frame (alpha above 0 over a transparent background).
#[test]
fn foliage_masks_its_leaves_by_texture_alpha() {
    let opaque = |cutoff: f32| {
        let mut s = presets::build("foliage:blend=0").unwrap();
        for m in &mut s.materials {
            if let AlphaMode::Mask { .. } = m.alpha_mode {
                m.alpha_mode = AlphaMode::Mask { cutoff };
            }
        }
        let o = RenderOptions {
            background: [0.0; 4],
            ..options(Strategy::ABuffer, 96)
        };
        let f = oit::render(&s, &o).unwrap();
        f.pixels.iter().filter(|p| p[3] > 0.0).count()
    };
    let (all, shaped, none) = (opaque(0.0), opaque(0.5), opaque(1.5));
    assert!(none < shaped && shaped < all, "{none} < {shaped} < {all}");
}

fn orbit_report(spec: &str, runs: &[RunSpec], dir: &std::path::Path) -> compare::report::Report {
    let scene = presets::build(spec).unwrap();
    compare::run_orbit_comparison(
        &scene,
        spec,
        &options(Strategy::ABuffer, 64),
        runs,
        Orbit {
            degrees: 30.0,
            frames: 16,
        },
        dir,
        |_| {},
    )
    .unwrap()
}

/// The case: `cyclic` along 30 degrees in 16 frames. Painters pop
/// (their sort order flips as the view turns), exact strategies score 0
/// exactly, and the report records every frame.
#[test]
fn painters_pop_along_an_orbit_and_exact_strategies_score_zero() {
    let dir = std::env::temp_dir().join(format!("oit-orbit-{}", std::process::id()));
    let runs: Vec<RunSpec> = [
        Strategy::ABuffer,
        Strategy::PainterObject,
        Strategy::PainterTriangle,
        Strategy::Peel { max_layers: None },
        Strategy::DualPeel,
        Strategy::Mlab { k: 4 },
    ]
    .into_iter()
    .map(|s| RunSpec::new(Backend::Cpu, s, OpacityModel::Exact))
    .collect();
    let report = orbit_report("cyclic", &runs, &dir);
    assert_eq!(report.orbit.map(|o| o.frames), Some(16));
    for r in &report.runs {
        let o = r.orbit.as_ref().expect("orbit measures");
        assert_eq!(o.frame_rmse.len(), 16, "{}", r.measures.label);
        for f in [&o.animation, &o.error_animation] {
            assert!(dir.join(f).is_file(), "{f}");
        }
        if r.measures.strategy.starts_with("painter") {
            assert!(
                o.temporal > 0.0,
                "{}: temporal {}",
                r.measures.label,
                o.temporal
            );
            assert!(o.pop_pixels > 0, "{}", r.measures.label);
        } else {
            assert_eq!((o.temporal, o.pop_pixels), (0.0, 0), "{}", r.measures.label);
            assert!(
                o.frame_rmse.iter().all(|&e| e == 0.0),
                "{}",
                r.measures.label
            );
        }
    }
    // The pooled RMSE is the root of the frames' mean square error (every
    // frame has as many values).
    for r in &report.runs {
        let o = r.orbit.as_ref().unwrap();
        let pooled = (o.frame_rmse.iter().map(|e| e * e).sum::<f64>() / 16.0).sqrt();
        // Two summation orders of the same squares: relative 1e-12.
        assert!(
            (pooled - r.measures.rmse).abs() <= 1e-12 * pooled.max(1e-300),
            "{}: {pooled} vs {}",
            r.measures.label,
            r.measures.rmse
        );
    }
    let _ = std::fs::remove_dir_all(&dir);
}

/// The temporal score measures change of error, not error: along an orbit
/// of 0 degrees every frame is the same view, so strategies that are wrong
/// (here with the linearised opacity) still score 0.
#[test]
fn a_still_orbit_scores_zero_for_every_strategy() {
    let dir = std::env::temp_dir().join(format!("oit-still-{}", std::process::id()));
    let runs: Vec<RunSpec> = ["painter-object", "wboit"]
        .into_iter()
        .map(|s| RunSpec::new(Backend::Cpu, s.parse().unwrap(), OpacityModel::Linear))
        .collect();
    let scene = presets::build("cyclic").unwrap();
    let report = compare::run_orbit_comparison(
        &scene,
        "cyclic",
        &options(Strategy::ABuffer, 48),
        &runs,
        Orbit {
            degrees: 0.0,
            frames: 3,
        },
        &dir,
        |_| {},
    )
    .unwrap();
    for r in &report.runs {
        let o = r.orbit.as_ref().unwrap();
        assert!(r.measures.rmse > 0.0, "{} is wrong", r.measures.label);
        assert_eq!((o.temporal, o.pop_pixels), (0.0, 0), "{}", r.measures.label);
    }
    let _ = std::fs::remove_dir_all(&dir);
}

/// `hair` on the GPU (it is not in the GPU agreement tests' presets: see
/// `common::gpu::presets`): every strategy renders, with the CPU's
/// fragment counts; the A-buffer matches the CPU's within 1/255 at every
/// pixel but the head's silhouette pixel where the two z-buffers pick
/// different triangles (64x64: pixel (26, 31) only, measured with every
/// shading mode and with one strand or sixty).
#[cfg(feature = "gpu")]
#[test]
fn hair_on_the_gpu() {
    if common::gpu::gpu().is_none() {
        return;
    }
    let scene = presets::build(HAIR).unwrap();
    for s in Strategy::EVERY_KIND {
        if s == Strategy::ZBuffer {
            continue;
        }
        let o = options(s, 64);
        let c = common::render_on(Backend::Cpu, &scene, &o);
        let g = common::render_on(Backend::Gpu, &scene, &o);
        assert_eq!(c.stats.fragments, g.stats.fragments, "{}", s.label());
        assert_eq!(
            c.stats.opaque_fragments,
            g.stats.opaque_fragments,
            "{}",
            s.label()
        );
        assert_eq!(
            g.count_invalid(),
            0,
            "{}: NaN or negative values",
            s.label()
        );
        if s == Strategy::ABuffer {
            let bad: Vec<(usize, f32)> = c
                .pixels
                .iter()
                .zip(&g.pixels)
                .enumerate()
                .map(|(i, (p, q))| {
                    let d = (0..4).map(|k| (p[k] - q[k]).abs()).fold(0.0, f32::max);
                    (i, if d.is_nan() { f32::INFINITY } else { d })
                })
                .filter(|&(_, d)| d > 1.0 / 255.0)
                .collect();
            let at: Vec<(usize, usize)> = bad.iter().map(|&(i, _)| (i % 64, i / 64)).collect();
            assert!(
                at.is_empty() || at == [(26, 31)],
                "pixels off by > 1/255: {bad:?} at {at:?}"
            );
        }
    }
}
