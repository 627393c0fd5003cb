//! Property tests: the strategies agree where theory says they must, on
//! both back ends (each property is `fn case(backend, ..)`, run as
//! `cpu::case` and `gpu::case`; see `common::prop_on_both_backends!`).
//! Generated scenes are triangle soups and stacks seen by a fixed camera at
//! 24x24 pixels; proptest shrinks failures to a few triangles.

mod common;
use common::*;
use glam::Vec3;
use oit::composite::{over, under, Accum};
use oit::{Backend, Fragment, OpacityModel, RenderOptions, Scene, Strategy};
use proptest::prelude::*;
use proptest::strategy::Strategy as _;
use proptest::test_runner::TestCaseError;

const W: u32 = 24;
const H: u32 = 24;

fn run(backend: Backend, scene: &Scene, strategy: Strategy) -> oit::Frame {
    render_on(backend, scene, &opts(strategy, W, H))
}

/// Non-intersecting triangles parallel to the image plane at distinct depths.
fn parallel_layers(max: usize) -> impl proptest::strategy::Strategy<Value = Vec<GenTri>> {
    let tri = (
        proptest::array::uniform3((-1.0f32..1.0, -1.0f32..1.0)),
        0.0f32..1.0,
        0.0f32..1.0,
        0.0f32..1.0,
        0.05f32..1.0,
    );
    proptest::collection::vec(tri, 1..max).prop_map(|v| {
        v.into_iter()
            .enumerate()
            .map(|(i, (xy, r, g, b, alpha))| {
                let z = -1.0 - 0.1 * i as f32; // distinct depths
                GenTri {
                    p: xy.map(|(x, y)| Vec3::new(x * -z, y * -z, z)),
                    color: Vec3::new(r, g, b),
                    alpha,
                }
            })
            .filter(|t| (t.p[1] - t.p[0]).cross(t.p[2] - t.p[0]).length() > 1e-3)
            .collect()
    })
}

fn shuffle<T>(v: &mut [T], seed: u64) {
    let mut s = seed | 1;
    for i in (1..v.len()).rev() {
        s ^= s << 13;
        s ^= s >> 7;
        s ^= s << 17;
        v.swap(i, (s % (i as u64 + 1)) as usize);
    }
}

/// Property 1: Peeling until done equals the A-buffer bit for bit, coplanar and
/// duplicated triangles included: both composite the same fragments in
/// the same (depth, primitive id) order with the same operator.
fn peel_equals_abuffer_exactly(b: Backend, tris: Vec<GenTri>) -> Result<(), TestCaseError> {
    let s = soup_scene(&tris);
    let a = run(b, &s, Strategy::ABuffer);
    let p = run(b, &s, Strategy::Peel { max_layers: None });
    prop_assert_eq!(a.stats.fragments, p.stats.fragments);
    prop_assert!(a.pixels == p.pixels, "max diff {}", max_diff(&a, &p));
    Ok(())
}

/// Property 2a: Painter-triangle equals the A-buffer on parallel, depth-separated
/// triangles (submitted in random order): the centroid order is then the
/// per-pixel order. Over and under round differently, by at most an ulp of
/// 1 per layer: 12 ulps for the dozen layers (`PAINTER_ROUNDING`).
fn painter_triangle_exact_on_parallel_layers(
    b: Backend,
    mut tris: Vec<GenTri>,
    seed: u64,
) -> Result<(), TestCaseError> {
    shuffle(&mut tris, seed);
    let s = soup_scene(&tris);
    let d = max_diff(
        &run(b, &s, Strategy::ABuffer),
        &run(b, &s, Strategy::PainterTriangle),
    );
    prop_assert!(d <= PAINTER_ROUNDING, "max diff {d}");
    Ok(())
}

/// How far a painter (over, back to front) may round away from the A-buffer
/// (under, front to back) on the generated stacks of at most 12 layers: an
/// ulp of 1 per layer. Measured: 1.2e-7 (one ulp) at most over 64 cases
/// of 2a and 2b each, CPU and lavapipe alike (was 1e-5, 84 times that).
const PAINTER_ROUNDING: f32 = 12.0 * f32::EPSILON;

/// Property 2b: Painter-object equals the A-buffer when objects are separated in
/// depth: each object is a stack of triangles inside its own depth slab.
fn painter_object_exact_on_depth_separated_objects(
    b: Backend,
    objects: Vec<Vec<GenTri>>,
    seed: u64,
) -> Result<(), TestCaseError> {
    let mut s = Scene {
        camera: Some(camera()),
        ..Scene::default()
    };
    let mut order: Vec<usize> = (0..objects.len()).collect();
    shuffle(&mut order, seed);
    for (slot, &o) in order.iter().enumerate() {
        // Object o occupies depths [-1.5 - o, -1.0 - o]: slabs do not overlap.
        let tris = &objects[o];
        if tris.is_empty() {
            continue;
        }
        let mesh_first = s.meshes.len();
        for (k, t) in tris.iter().enumerate() {
            let z = -1.0 - o as f32 - 0.1 * k as f32;
            let p = t.p.map(|v| Vec3::new(v.x / -v.z * -z, v.y / -v.z * -z, z));
            push_triangle(&mut s, p, unlit(t.color, t.alpha));
        }
        // Merge this object's triangles into one mesh so painter-object sorts it as a whole.
        let merged = merge(&s.meshes[mesh_first..]);
        s.meshes.truncate(mesh_first);
        s.meshes.push(oit::scene::Mesh {
            name: format!("object {slot}"),
            ..merged
        });
    }
    prop_assume!(!s.meshes.is_empty());
    let d = max_diff(
        &run(b, &s, Strategy::ABuffer),
        &run(b, &s, Strategy::PainterObject),
    );
    prop_assert!(d <= PAINTER_ROUNDING, "max diff {d}");
    Ok(())
}

/// Property 3: The error of peel:K against the A-buffer never increases with K, per
/// pixel and channel, and is zero once K reaches the depth complexity.
/// The background is transparent black: then the missing part is
/// `T_K * C_rest`, a product of non-increasing and non-negative terms
/// (with a coloured background it need not be monotone).
fn peel_error_never_increases_with_k(b: Backend, tris: Vec<GenTri>) -> Result<(), TestCaseError> {
    let s = soup_scene(&tris);
    let full = run(b, &s, Strategy::ABuffer);
    let mut prev: Option<Vec<f32>> = None;
    for k in 1..=full.stats.layers.max(1) + 1 {
        let f = run(
            b,
            &s,
            Strategy::Peel {
                max_layers: Some(k),
            },
        );
        let err: Vec<f32> = f
            .pixels
            .iter()
            .flatten()
            .zip(full.pixels.iter().flatten())
            .map(|(a, b)| nan_is_infinite((a - b).abs()))
            .collect();
        if let Some(p) = &prev {
            for (i, (e, q)) in err.iter().zip(p).enumerate() {
                prop_assert!(e <= q, "K={k} value {i}: {e} > {q}");
            }
        }
        if k >= full.stats.layers {
            prop_assert!(
                f.pixels == full.pixels,
                "K={k} >= depth complexity {}",
                full.stats.layers
            );
            prop_assert_eq!(f.stats.left_out, 0);
        } else {
            prop_assert!(f.stats.left_out > 0);
        }
        prev = Some(err);
    }
    Ok(())
}

/// Property 4a: Exact and linearised opacity agree to within C tau^2 for small
/// optical depth. Per layer the opacities differ by at most tau^2/2 and
/// the composite is 2-Lipschitz in each opacity for colours in [0, 1],
/// so C = 1 with the sum of tau^2 over layers; 1e-6 for f32 rounding.
/// Measured: at most 0.57 of the tau^2 sum (CPU), 0.50 (lavapipe).
fn exact_and_linear_agree_to_second_order(
    b: Backend,
    taus: Vec<f32>,
    colors: Vec<(f32, f32, f32)>,
) -> Result<(), TestCaseError> {
    let s = slab_stack(&taus, &colors);
    let with = |opacity| {
        let o = RenderOptions {
            opacity,
            ..opts(Strategy::ABuffer, 4, 4)
        };
        render_on(b, &s, &o)
    };
    let (e, l) = (with(OpacityModel::Exact), with(OpacityModel::Linear));
    let bound: f32 = taus.iter().map(|t| t * t).sum::<f32>() + 1e-6;
    prop_assert!(max_diff(&e, &l) <= bound, "{} > {bound}", max_diff(&e, &l));
    Ok(())
}

/// Property 4b: For large optical depth the linearised result is never brighter
/// than physically possible: no value above the largest source radiance
/// or background, none negative (nor NaN).
fn linear_never_brighter_than_its_sources(
    b: Backend,
    taus: Vec<f32>,
    colors: Vec<(f32, f32, f32)>,
) -> Result<(), TestCaseError> {
    let s = slab_stack(&taus, &colors);
    for strategy in [
        Strategy::ABuffer,
        Strategy::PainterTriangle,
        Strategy::Peel { max_layers: None },
    ] {
        let o = RenderOptions {
            opacity: OpacityModel::Linear,
            background: [0.3, 0.3, 0.3, 1.0],
            ..opts(strategy, 4, 4)
        };
        let f = render_on(b, &s, &o);
        let max_source = colors
            .iter()
            .take(taus.len())
            .fold(0.3f32, |m, c| m.max(c.0).max(c.1).max(c.2));
        for p in &f.pixels {
            for c in &p[..3] {
                // A convex combination of the sources rounds by a few ulps
                // (1e-5 relative is ~80); measured: never above the
                // largest source, CPU and lavapipe.
                prop_assert!(
                    *c >= 0.0 && *c <= max_source * (1.0 + 1e-5),
                    "{strategy}: {p:?} max source {max_source}"
                );
            }
        }
    }
    Ok(())
}

/// Property 6: On a scene with nothing translucent every strategy gives the same
/// image as a plain opaque z-buffer render (`zbuffer`), bit for bit,
/// with no translucent fragment. (The storage figures are the CPU's
/// layout: checked there only.)
fn opaque_scene_is_the_same_for_every_strategy(
    b: Backend,
    tris: Vec<GenTri>,
) -> Result<(), TestCaseError> {
    let mut s = soup_scene(&tris);
    for m in &mut s.materials {
        m.alpha_mode = oit::scene::AlphaMode::Opaque;
    }
    let reference = run(b, &s, Strategy::ZBuffer);
    let a = run(b, &s, Strategy::ABuffer);
    prop_assert_eq!(a.stats.fragments, 0);
    if b == Backend::Cpu {
        prop_assert_eq!(reference.stats.peak_bytes, 0);
        prop_assert_eq!(a.stats.peak_bytes, zero_list_bytes());
    }
    for strategy in Strategy::DEFAULT_SET.into_iter().chain([Strategy::Auto]) {
        let f = run(b, &s, strategy);
        prop_assert!(
            f.pixels == reference.pixels,
            "{strategy}: max diff {}",
            max_diff(&f, &reference)
        );
        prop_assert_eq!(f.stats.fragments, 0);
    }
    Ok(())
}

fn rgb() -> impl proptest::strategy::Strategy<Value = (f32, f32, f32)> {
    (0.0f32..1.0, 0.0f32..1.0, 0.0f32..1.0)
}

prop_on_both_backends! {
    cases(64, 64);
    fn peel_equals_abuffer_exactly(tris in soup(12));
    fn painter_triangle_exact_on_parallel_layers(tris in parallel_layers(12), seed in any::<u64>());
    fn painter_object_exact_on_depth_separated_objects(objects in proptest::collection::vec(parallel_layers(4), 1..5), seed in any::<u64>());
    fn peel_error_never_increases_with_k(tris in soup(10));
    fn exact_and_linear_agree_to_second_order(taus in proptest::collection::vec(0.0f32..0.05, 1..8), colors in proptest::collection::vec(rgb(), 8));
    fn linear_never_brighter_than_its_sources(taus in proptest::collection::vec(0.5f32..1e4, 1..8), colors in proptest::collection::vec(rgb(), 8));
    fn opaque_scene_is_the_same_for_every_strategy(tris in soup(10));
}

proptest! {
    #![proptest_config(ProptestConfig::with_cases(64))]

    /// Property 5: Over (back to front) and under (front to back) of the same sorted
    /// list agree; 1e-5 covers 32 steps of f32 rounding in either order.
    /// (The operators themselves: no back end.)
    #[test]
    fn over_and_under_agree(frags in proptest::collection::vec((0.0f32..1.0, 0.0f32..1.0, 0.0f32..1.0, 0.0f32..1.0), 0..32)) {
        let frags: Vec<Fragment> = frags.iter().enumerate().map(|(i, &(r, g, b, a))| Fragment {
            color: [r * a, g * a, b * a], opacity: [a, a * 0.5, a], depth: i as f32 / 32.0, prim: i as u32,
        }).collect();
        let u = frags.iter().fold(Accum::CLEAR, under);
        let o = frags.iter().rev().fold(Accum::CLEAR, |acc, f| over(f, acc));
        prop_assert!((u.color - o.color).abs().max_element() <= 1e-5);
        prop_assert!((u.transmittance - o.transmittance).abs().max_element() <= 1e-5);
        // An opaque fragment in front hides everything behind it.
        let mut front = vec![Fragment { color: [0.1, 0.2, 0.3], opacity: [1.0; 3], depth: 0.0, prim: 0 }];
        front.extend(frags.iter().copied());
        let h = front.iter().fold(Accum::CLEAR, under);
        prop_assert_eq!(h.color, Vec3::new(0.1, 0.2, 0.3));
        prop_assert_eq!(h.transmittance, Vec3::ZERO);
    }
}

/// Storage of an A-buffer with no fragments: one offset per pixel plus one per tile.
fn zero_list_bytes() -> u64 {
    let tiles = (W.div_ceil(oit::cpu::raster::TILE) * H.div_ceil(oit::cpu::raster::TILE)) as u64;
    (W * H) as u64 * 4 + tiles * 4
}

fn merge(meshes: &[oit::scene::Mesh]) -> oit::scene::Mesh {
    let mut m = oit::scene::Mesh {
        material: meshes[0].material,
        ..Default::default()
    };
    for x in meshes {
        let base = m.positions.len() as u32;
        m.positions.extend(&x.positions);
        m.normals.extend(&x.normals);
        m.indices
            .extend(x.indices.iter().map(|t| t.map(|i| i + base)));
    }
    m
}

/// Full-screen slabs of optical depth `taus` (alpha 0, absorption tau, unit thickness).
fn slab_stack(taus: &[f32], colors: &[(f32, f32, f32)]) -> Scene {
    let mut s = Scene {
        camera: Some(camera()),
        ..Scene::default()
    };
    for (i, (&tau, &(r, g, b))) in taus.iter().zip(colors).enumerate() {
        let z = -1.0 - 0.1 * i as f32;
        let mut m = unlit(Vec3::new(r, g, b), 0.0);
        m.absorption = Vec3::splat(tau);
        m.thickness = 1.0;
        push_quad(&mut s, z, -2.0 * z, m);
    }
    s
}

/// Both painters are wrong where geometry interpenetrates or overlaps
/// cyclically, as in reality: no hidden per-pixel sort.
fn painters_are_wrong_on_cyclic_overlap(b: Backend) {
    let s = oit::scene::presets::build("cyclic").unwrap();
    let o = |strategy| RenderOptions {
        strategy,
        width: 96,
        height: 96,
        ..RenderOptions::default()
    };
    let truth = render_on(b, &s, &o(Strategy::ABuffer));
    for strategy in [Strategy::PainterObject, Strategy::PainterTriangle] {
        let f = render_on(b, &s, &o(strategy));
        let wrong = f
            .pixels
            .iter()
            .zip(&truth.pixels)
            .filter(|(a, b)| {
                a.iter()
                    .zip(b.iter())
                    .any(|(x, y)| nan_is_infinite((x - y).abs()) > 1.0 / 255.0)
            })
            .count();
        // Each strip lies wrongly over another somewhere: well over 1% of the image.
        assert!(
            wrong > 96 * 96 / 100,
            "{strategy}: only {wrong} pixels differ"
        );
    }
    let p = render_on(b, &s, &o(Strategy::Peel { max_layers: None }));
    assert!(
        p.pixels == truth.pixels,
        "max diff {}",
        max_diff(&p, &truth)
    );
}

/// Coplanar layers: every strategy breaks the depth tie by primitive id the
/// same way (lower id in front), so even the painters are exact here, and
/// `peel:K` below the four layers is the A-buffer of the first K quads.
/// WBOIT, which has no order, gives its weighted average (closed form).
fn coplanar_layers_tie_break_identically(b: Backend) {
    let quads = |n: usize| {
        let mut s = Scene {
            camera: Some(camera()),
            ..Scene::default()
        };
        for (i, c) in [Vec3::X, Vec3::Y, Vec3::Z, Vec3::ONE]
            .into_iter()
            .enumerate()
            .take(n)
        {
            push_quad(&mut s, -2.0, 4.0, unlit(c, 0.3 + 0.1 * i as f32));
        }
        s
    };
    let s = quads(4);
    let truth = run(b, &s, Strategy::ABuffer);
    for strategy in Strategy::DEFAULT_SET.into_iter().chain([Strategy::Auto]) {
        let f = run(b, &s, strategy);
        if let Strategy::Wboit { fp16, .. } = strategy {
            // WBOIT does not order layers: at one depth every weight has
            // the same depth factor, so the colour is the opacity-weighted
            // average `Σ a_i² c_i / Σ a_i²` times the coverage `1 - Π(1 - a_i)`
            // (McGuire & Bavoil 2013, eq. 6), whatever the tie. f32: a few
            // roundings of four-term sums, 1e-6 (measured 8.0e-8 on the CPU,
            // 3.8e-8 on lavapipe); fp16 rounds every sum and product toward
            // zero (up to 2^-10 relative, four of each: 8e-3 at worst):
            // 2e-3 (measured 1.6e-4 on both).
            let colours = [Vec3::X, Vec3::Y, Vec3::Z, Vec3::ONE];
            let alphas = [0.3f64, 0.4, 0.5, 0.6];
            let sum_a2: f64 = alphas.iter().map(|a| a * a).sum();
            let cover = 1.0 - alphas.iter().map(|a| 1.0 - a).product::<f64>();
            let mut expect = [0.0f64; 4];
            for (c, a) in colours.iter().zip(alphas) {
                for k in 0..3 {
                    expect[k] += a * a * f64::from(c[k]) / sum_a2 * cover;
                }
            }
            expect[3] = cover;
            let d = f
                .pixels
                .iter()
                .flat_map(|p| (0..4).map(move |k| (f64::from(p[k]) - expect[k]).abs()))
                .fold(0.0, f64::max);
            let tol = if fp16 { 2e-3 } else { 1e-6 };
            assert!(d <= tol, "{} {strategy}: {d}", b.name());
            continue;
        }
        let expect = match strategy {
            Strategy::Peel {
                max_layers: Some(k),
            } if k < 4 => run(b, &quads(k as usize), Strategy::ABuffer),
            // The first K quads exactly, the rest as hybrid's tail: the
            // tie order decides which quads are the exact ones.
            Strategy::Hybrid { k } if k < 4 => hybrid_expectation(b, &quads, k as usize),
            // MBOIT sees depths only: at one depth every fragment gets the
            // same transmittance, so the colour is the opacity-weighted
            // mean `sum(a c) / sum(a)` times the exact coverage (the
            // primitive-id tie order does not exist for it).
            Strategy::Mboit { .. } => {
                let layers: Vec<(Vec3, f32)> = [Vec3::X, Vec3::Y, Vec3::Z, Vec3::ONE]
                    .into_iter()
                    .enumerate()
                    .map(|(i, c)| (c, 0.3 + 0.1 * i as f32))
                    .collect();
                let sum_a: f32 = layers.iter().map(|l| l.1).sum();
                let mean = layers.iter().map(|(c, a)| *c * *a).sum::<Vec3>() / sum_a;
                let cover = 1.0 - layers.iter().map(|l| 1.0 - l.1).product::<f32>();
                let mut e = truth.clone();
                for p in &mut e.pixels {
                    *p = [mean.x * cover, mean.y * cover, mean.z * cover, cover];
                }
                e
            }
            _ => truth.clone(),
        };
        // Painters round differently (over vs under): an ulp of 1 per
        // layer, 4 ulps. Measured: 3.0e-8 on the CPU and on lavapipe
        // (was 1e-6). MBOIT's exp of summed logs and its ratio of sums
        // against the closed form: not measured here; bound 1e-5 as for
        // the same rounding in tests/mboit.rs (measured there <= 1.2e-6).
        let d = max_diff(&f, &expect);
        let bound = if matches!(strategy, Strategy::Mboit { .. }) {
            1e-5
        } else {
            4.0 * f32::EPSILON
        };
        assert!(d <= bound, "{} {strategy}: {d}", b.name());
    }
    // Red (prim 0, 1) is in front: the first layer's colour dominates.
    assert!(truth.pixels[0][0] > truth.pixels[0][1]);
}

/// `hybrid:k` on the first four quads of `quads` in closed form: each
/// quad's fragment from its A-buffer render alone over transparent black
/// (premultiplied colour, scalar opacity), the first `k` composited under,
/// the rest as the tail of `composite::hybrid`.
fn hybrid_expectation(b: Backend, quads: &dyn Fn(usize) -> Scene, k: usize) -> oit::Frame {
    use oit::composite::hybrid::Tail;
    let frags: Vec<Fragment> = (0..4)
        .map(|i| {
            let mut one = quads(i + 1);
            one.meshes.drain(..i);
            let p = run(b, &one, Strategy::ABuffer).pixels[0];
            Fragment {
                color: [p[0], p[1], p[2]],
                opacity: [p[3]; 3],
                depth: 0.5,
                prim: i as u32,
            }
        })
        .collect();
    let mut acc = frags[..k].iter().fold(Accum::CLEAR, under);
    let mut tail = Tail::default();
    frags[k..].iter().for_each(|f| tail.add(f));
    if let Some(f) = tail.fragment() {
        acc = under(acc, &f);
    }
    let mut f = run(b, &quads(4), Strategy::ABuffer);
    let px = oit::composite::finish(acc, [0.0; 4]);
    f.pixels.fill(px);
    f
}

/// The fixed-scene tests, as `scenes::cpu::..` and `scenes::gpu::..` (the
/// properties above hold `cpu` and `gpu` at the top).
mod scenes {
    use super::*;
    on_both_backends!(
        painters_are_wrong_on_cyclic_overlap,
        coplanar_layers_tie_break_identically,
    );
}

/// The CPU's peeling passes skip triangles they can prove irrelevant
/// (`cpu::peel`: the per-block cull, and within a pass the triangles behind
/// every nearest key so far, which only starts after 128 triangles of a
/// tile's list): on tiles crowded with hundreds of small overlapping
/// triangles, peeling, dual peeling and the hybrid must still be exact, and
/// `peel:K` must count as left out exactly the fragments behind each
/// pixel's K-th, as the depth-complexity histogram of `analyze` (counted
/// without peeling) says.
#[test]
fn peeling_a_crowded_tile_is_exact_and_counts_what_it_leaves() {
    let (w, h) = (40, 40);
    let mut s = Scene {
        camera: Some(camera()),
        ..Scene::default()
    };
    let mut r = 0x853c_49e6_748f_ea9bu64;
    let mut unit = || {
        r ^= r << 13;
        r ^= r >> 7;
        r ^= r << 17;
        (r >> 40) as f32 / (1u64 << 24) as f32
    };
    for _ in 0..900 {
        let (cx, cy, z) = (unit() * 2.0 - 1.0, unit() * 2.0 - 1.0, -1.2 - 1.6 * unit());
        let p = [(); 3].map(|_| {
            let (x, y) = (cx + (unit() - 0.5) * 0.8, cy + (unit() - 0.5) * 0.8);
            Vec3::new(x * -z, y * -z, z + (unit() - 0.5) * 0.2)
        });
        let color = Vec3::new(unit(), unit(), unit());
        push_triangle(&mut s, p, unlit(color, 0.05 + 0.3 * unit()));
    }
    let frame = |st: Strategy| render_on(Backend::Cpu, &s, &opts(st, w, h));
    let a = frame(Strategy::ABuffer);
    let dc = oit::pipeline::analysis::analyze(&s, &opts(Strategy::ABuffer, w, h))
        .unwrap()
        .depth_complexity;
    // Crowded: the skip within a pass has triangles to skip.
    assert!(
        dc.max >= 20 && a.stats.fragments > 10_000,
        "{} {}",
        dc.max,
        a.stats.fragments
    );
    let p = frame(Strategy::Peel { max_layers: None });
    assert!(a.pixels == p.pixels, "peel: max diff {}", max_diff(&a, &p));
    assert_eq!(
        (p.stats.fragments, p.stats.layers, p.stats.left_out),
        (a.stats.fragments, dc.max, 0)
    );
    for k in [1, 5, 17] {
        let p = frame(Strategy::Peel {
            max_layers: Some(k),
        });
        let behind: u64 = dc
            .histogram
            .iter()
            .enumerate()
            .map(|(j, &px)| px * (j as u64).saturating_sub(u64::from(k)))
            .sum();
        assert_eq!(p.stats.left_out, behind, "peel:{k}");
        assert_eq!(p.stats.layers, k.min(dc.max), "peel:{k}");
        let hy = frame(Strategy::Hybrid { k });
        assert_eq!(hy.stats.overflow, behind, "hybrid:{k}");
    }
    // Dual peeling rounds the back half differently: an ulp of 1 per layer
    // plus one for the join (tests/dualhybrid.rs), but takes every fragment.
    let d = frame(Strategy::DualPeel);
    assert_eq!(
        (d.stats.fragments, d.stats.layers),
        (a.stats.fragments, dc.max)
    );
    let bound = (dc.max + 1) as f32 * f32::EPSILON;
    assert!(
        max_diff(&a, &d) <= bound,
        "dualpeel: max diff {}",
        max_diff(&a, &d)
    );
}
