//! The extreme suite on both back ends (each test is `fn case(backend)`,
//! instantiated as `cpu::case` and `gpu::case`): no NaN, Inf or negative
//! value anywhere, and errors against the closed forms within stated bounds.

mod common;
use oit::stability::{closed_form, run_case, StabilityRow, CASES};
use oit::{Backend, OpacityModel, RenderOptions, Strategy};

/// The suite's strategies (the strategy table's `stability` lists) but
/// the peeling family (peel, dual peeling, hybrid's peeled layers), whose
/// deep case is [`peeling_a_deep_stack_matches_the_abuffer`] (4096 layers
/// peeled would be 4096 passes over 4096 layers) and whose other cases run
/// in [`peeling_family_on_the_shallow_cases`].
fn strategies() -> Vec<Strategy> {
    oit::stability::strategies()
        .into_iter()
        .filter(|s| !peels(s))
        .collect()
}

fn peels(s: &Strategy) -> bool {
    matches!(
        s,
        Strategy::Peel { .. } | Strategy::DualPeel | Strategy::Hybrid { .. }
    )
}

/// Layers of a case's stack (0 for a case that is not a layer stack).
fn layers(case: &str) -> u32 {
    oit::scene::presets::extreme_spec(case)
        .unwrap()
        .map_or(0, |s| s.layers.len() as u32)
}

/// Whether the closed-form bound applies: the strategy claims exactness for
/// a stack this deep (the approximations, and bounded layers past their
/// budget, are held to finiteness only; their error is what the suite
/// reports). Full-screen parallel layers are in depth order for a painter.
fn claims_exact(s: &Strategy, case: &str) -> bool {
    s.exact_for(layers(case), true, true)
}

/// The bound on the error of `layers` compositing steps against the f64
/// closed form. Each step rounds once (half an ulp of 1 at most), so the
/// worst case is `layers` ulps; the roundings are not correlated, and
/// their sum grows like `sqrt(layers)` ulps: 4 sqrt(layers) ulps leaves a
/// margin of 4 over that. Measured (CPU and lavapipe alike): 63 ulps for
/// the 4096 layers of `deep` (bound 256), 3.5 ulps for 1024 layers on the
/// CPU (bound 128) and 1.1 ulps for 128 on lavapipe (bound 45).
fn deep_bound(layers: u32) -> f64 {
    4.0 * (layers as f64).sqrt() * f32::EPSILON as f64
}

fn bound(case: &str) -> f64 {
    if case.starts_with("deep") {
        deep_bound(4096)
    } else {
        // A handful of layers (and `coplanar:ulps=64`, whose 64 ulps of
        // depth the projection keeps apart, so its order is right): a few
        // ulps of values in [0, 1], plus the f32 transmittance of tau = 1e-8
        // rounding to 1 (the alpha channel then loses 4 layers * 1e-8).
        // Measured: at most 8.7e-8 (`stiff:tau=1e-4`, painters), CPU and
        // lavapipe alike. `coplanar:ulps=1` is held to its own expected
        // error instead ([`tie_order_error`]), and the faint layers of
        // `stiff:tau=1e-8`, whose whole signal is 4e-8, relative to their
        // value ([`faint_layers_keep_their_colour`]).
        1e-7
    }
}

/// Layers an ulp apart in view depth project to the same f32 depth: the
/// strategies that order by the (depth, primitive id) key then put them in
/// primitive order, the wrong one here by construction (`coplanar` submits
/// far to near). Their error against the closed form is the error of that
/// order: the closed form of the same stack with every layer at one
/// distance (ties by submission order), against the true one, in f64.
fn tie_order_error(case: &str, model: OpacityModel) -> f64 {
    let stack = oit::scene::presets::extreme_spec(case).unwrap().unwrap();
    let mut tied = stack.clone();
    for l in &mut tied.layers {
        l.distance = stack.layers[0].distance;
    }
    let (a, b) = (
        closed_form(&stack, model, [0.0; 4]),
        closed_form(&tied, model, [0.0; 4]),
    );
    (0..4).map(|k| (a[k] - b[k]).abs()).fold(0.0, f64::max)
}

/// Checks a row's error against its case's expectation where the strategy
/// claims exactness; `far` (no closed form over the whole image) must have
/// none, every other case one.
fn check_error(case: &str, strategy: Strategy, model: OpacityModel, r: &StabilityRow) {
    let what = format!("{case} {} {} {}", r.backend, r.strategy, model.name());
    assert_eq!(
        r.max_abs_error.is_none(),
        case == "far",
        "{what}: closed form {:?}",
        r.max_abs_error
    );
    let Some(e) = r.max_abs_error.filter(|_| claims_exact(&strategy, case)) else {
        return;
    };
    let n = layers(case);
    let keyed = strategy.exact_for(n, false, false);
    let triangle_painter = !keyed && !strategy.exact_for(n, true, false);
    if case == "coplanar:ulps=1" && keyed {
        // The tie order's error is 0.25 (exact model) and 0.35 (linear);
        // the renderers reach it to a few ulps of values in [0, 1], as the
        // other stacks: measured within 6e-8 of it.
        let want = tie_order_error(case, model);
        assert!(
            (e - want).abs() <= 1e-7,
            "{what}: {e}, the tie order gives {want}"
        );
    } else if case == "coplanar:ulps=1" && triangle_painter {
        // The painters sort by their own view distances, not the projected
        // key. The object painter's (the box centre of a layer, exact) keeps
        // the layers an ulp apart, so its order is right: the stacks' bound
        // (below). The triangle painter's centroids (`sum / 3` in f32) round
        // some of them together, and ties go by primitive id: an order
        // between the right one and the tie order, measured 0.096 (exact
        // model) against the tie order's 0.25, held to at most the latter.
        let worst = tie_order_error(case, model) + 1e-7;
        assert!(e <= worst, "{what}: {e} > {worst}");
    } else {
        assert!(e <= bound(case), "{what}: {e} > {}", bound(case));
    }
}

fn extreme_cases_are_finite_and_close_to_closed_form(backend: Backend) {
    for case in CASES {
        for strategy in strategies() {
            for model in OpacityModel::ALL {
                let r = run_case(case, strategy, backend, model, (4, 4)).unwrap();
                assert!(r.error.is_none(), "{case} {strategy}: {:?}", r.error);
                assert_eq!(r.non_finite + r.negative + r.above_one_alpha, 0, "{r:?}");
                check_error(case, strategy, model, &r);
            }
        }
    }
}

fn peeling_a_deep_stack_matches_the_abuffer(backend: Backend) {
    // Peeling is layers x geometry: 1024 layers keep the CPU test short;
    // lavapipe peels 100 layers in about 1.5 s (16x16), and the time grows
    // with the square of the depth, so the GPU peels 128.
    let layers = if backend == Backend::Cpu { 1024 } else { 128 };
    let case = format!("deep:layers={layers},alpha=0.0078125");
    let run = |strategy| run_case(&case, strategy, backend, OpacityModel::Exact, (2, 2)).unwrap();
    let a = run(Strategy::ABuffer);
    let p = run(Strategy::Peel { max_layers: None });
    assert!(a.error.is_none() && p.error.is_none(), "{a:?} {p:?}");
    assert_eq!(
        a.max_abs_error, p.max_abs_error,
        "peel and the A-buffer composite the same sequence"
    );
    let e = a.max_abs_error.unwrap();
    assert!(e <= deep_bound(layers), "{e} > {}", deep_bound(layers));
}

fn coincident_layers_tie_identically_in_every_exact_strategy(backend: Backend) {
    let run =
        |strategy| run_case("coplanar", strategy, backend, OpacityModel::Exact, (4, 4)).unwrap();
    let a = run(Strategy::ABuffer);
    let p = run(Strategy::Peel { max_layers: None });
    assert_eq!(a.max_abs_error, p.max_abs_error);
    // Exactly coincident: the closed form's tie rule (submission order) is
    // the renderers', so the error is that of a handful of layers.
    // Measured: 6.0e-8 on the CPU, 2.9e-8 on lavapipe.
    let e = a.max_abs_error.unwrap();
    assert!(e <= bound("coplanar"), "{e}");
}

/// The peeling family (the suite's `stability` strategies that peel) on
/// every case but `deep` (see [`peeling_a_deep_stack_matches_the_abuffer`]):
/// finite, and within the case's bound where it claims exactness.
fn peeling_family_on_the_shallow_cases(backend: Backend) {
    let family: Vec<Strategy> = oit::stability::strategies()
        .into_iter()
        .filter(peels)
        .collect();
    for case in CASES.iter().filter(|c| !c.starts_with("deep")) {
        for &strategy in &family {
            for model in OpacityModel::ALL {
                let r = run_case(case, strategy, backend, model, (4, 4)).unwrap();
                assert!(r.error.is_none(), "{case} {strategy}: {:?}", r.error);
                assert_eq!(r.non_finite + r.negative + r.above_one_alpha, 0, "{r:?}");
                check_error(case, strategy, model, &r);
            }
        }
    }
}

/// The faint layers of `stiff:tau=1e-8` (4 layers of optical depth 1e-8,
/// alpha 0): their colour is some 1e-8 a channel, below any absolute bound
/// worth stating, so it is held relative to its value. Opacity
/// `-expm1(-tau)` keeps 1e-8 to an ulp, and the colour sums 4 such terms
/// (each a few f32 roundings: 1e-6 relative); `1 - exp(-tau)` would round
/// it to 0. The alpha channel is `1 - T`, whose f32 transmittance rounds
/// to 1: it may lose the whole 4e-8, no more.
fn faint_layers_keep_their_colour(backend: Backend) {
    for case in ["stiff:tau=1e-8", "stiff:tau=1e-8,coloured=1"] {
        let scene = oit::scene::presets::build(case).unwrap();
        let stack = oit::scene::presets::extreme_spec(case).unwrap().unwrap();
        let exact = oit::stability::strategies()
            .into_iter()
            .filter(|s| claims_exact(s, case));
        for strategy in exact {
            for model in OpacityModel::ALL {
                let o = RenderOptions {
                    opacity: model,
                    ..common::opts(strategy, 2, 2)
                };
                let f = common::render_on(backend, &scene, &o);
                let r = closed_form(&stack, model, [0.0; 4]);
                let what = format!("{case} {} {strategy} {}", backend.name(), model.name());
                for p in &f.pixels {
                    for k in 0..3 {
                        let e = (p[k] as f64 - r[k]).abs();
                        assert!(
                            e <= 1e-5 * r[k],
                            "{what} channel {k}: {} against {}",
                            p[k],
                            r[k]
                        );
                    }
                    let e = (p[3] as f64 - r[3]).abs();
                    assert!(
                        e <= r[3] * (1.0 + 1e-5),
                        "{what} alpha: {} against {}",
                        p[3],
                        r[3]
                    );
                }
            }
        }
    }
}

/// `far`, whose triangle crossing the near plane leaves no closed form over
/// the whole image, per pixel: where a pixel centre's ray meets the
/// triangle (away from its edges and from the layers' depths, where
/// coverage and order are the rasterizer's and the depth's), the
/// triangle is one more layer of that pixel's stack at the hit's distance;
/// elsewhere the stack is the five layers. Held to the stacks' bound.
fn far_matches_the_closed_form_pixel_by_pixel(backend: Backend) {
    use glam::DVec3;
    const N: u32 = 8;
    let case = "far";
    let scene = oit::scene::presets::build(case).unwrap();
    let stack = oit::scene::presets::extreme_spec(case).unwrap().unwrap();
    let crossing = scene.meshes.last().unwrap();
    let m = &scene.materials[crossing.material];
    let [a, b, c] = [0, 1, 2].map(|k| crossing.positions[k].as_dvec3());
    let face = (b - a).cross(c - a);
    let mut covered = 0;
    let stacks: Vec<Option<_>> = (0..N * N)
        .map(|i| {
            let (x, y) = (i % N, i / N);
            let d = DVec3::new(
                2.0 * (x as f64 + 0.5) / N as f64 - 1.0,
                1.0 - 2.0 * (y as f64 + 0.5) / N as f64,
                -1.0,
            );
            let t = face.dot(a) / face.dot(d);
            let p = d * t;
            let area = |u: DVec3, v: DVec3, w: DVec3| (v - u).cross(w - u).dot(face);
            let w = [area(p, b, c), area(a, p, c), area(a, b, p)].map(|k| k / face.dot(face));
            let mut s = stack.clone();
            if t > 0.0 && w.iter().all(|&k| k > 0.0) {
                let near_a_layer = s
                    .layers
                    .iter()
                    .any(|l| (l.distance as f64 / t - 1.0).abs() < 0.01);
                if w.iter().any(|&k| k < 0.02) || t < 2.0 * stack.znear as f64 || near_a_layer {
                    return None;
                }
                covered += 1;
                s.layers.push(oit::scene::extreme::Layer {
                    color: m.base_color.truncate(),
                    alpha: m.base_color.w,
                    absorption: glam::Vec3::ZERO,
                    distance: t as f32,
                });
            }
            Some(s)
        })
        .collect();
    assert!(
        covered >= 4,
        "the crossing triangle covers {covered} pixels"
    );
    let exact = oit::stability::strategies()
        .into_iter()
        .filter(|s| s.exact_for(6, false, false));
    for strategy in exact {
        for model in OpacityModel::ALL {
            let o = RenderOptions {
                opacity: model,
                ..common::opts(strategy, N, N)
            };
            let f = common::render_on(backend, &scene, &o);
            for (i, s) in stacks.iter().enumerate() {
                let Some(s) = s else { continue };
                let r = closed_form(s, model, [0.0; 4]);
                let p = f.pixels[i];
                for k in 0..4 {
                    let e = (p[k] as f64 - r[k]).abs();
                    assert!(
                        e <= bound(case),
                        "{} {strategy} {} pixel {i} channel {k}: {} against {} ({} layers)",
                        backend.name(),
                        model.name(),
                        p[k],
                        r[k],
                        s.layers.len()
                    );
                }
            }
        }
    }
}

on_both_backends!(
    peeling_family_on_the_shallow_cases,
    extreme_cases_are_finite_and_close_to_closed_form,
    peeling_a_deep_stack_matches_the_abuffer,
    coincident_layers_tie_identically_in_every_exact_strategy,
    faint_layers_keep_their_colour,
    far_matches_the_closed_form_pixel_by_pixel,
);
