//! Rasterizer properties: watertight shared edges, no double coverage,
//! determinism across thread counts, order independence of the A-buffer.

mod common;
use common::*;
use oit::cpu::raster::{snap, ScreenTri};
use oit::{render, RenderOptions, Strategy};
use proptest::prelude::*;

const W: u32 = 24;
const H: u32 = 24;

/// A jittered grid of vertices reaching beyond the viewport, triangulated
/// with random diagonals (jitter below a quarter step keeps every quad
/// convex, so either diagonal splits it without overlap): it partitions a region containing every pixel
/// centre, so each pixel must be covered exactly once.
fn grid_coverage(n: usize, jitter: &[(f32, f32)], diag: &[bool]) -> Vec<u32> {
    let step_x = (W as f32 + 4.0) / n as f32;
    let step_y = (H as f32 + 4.0) / n as f32;
    let vx = |i: usize, j: usize| {
        let interior = i > 0 && i < n && j > 0 && j < n;
        let (jx, jy) = if interior {
            jitter[j * (n + 1) + i]
        } else {
            (0.0, 0.0)
        };
        (
            snap(-2.0 + (i as f32 + jx * 0.25) * step_x),
            snap(-2.0 + (j as f32 + jy * 0.25) * step_y),
        )
    };
    let mut cover = vec![0u32; (W * H) as usize];
    for j in 0..n {
        for i in 0..n {
            let q = [vx(i, j), vx(i + 1, j), vx(i + 1, j + 1), vx(i, j + 1)];
            let tris = if diag[j * n + i] {
                [[0, 1, 2], [0, 2, 3]]
            } else {
                [[0, 1, 3], [1, 2, 3]]
            };
            for t in tris {
                if let Some((tri, _, _)) =
                    ScreenTri::new(t.map(|k| q[k].0), t.map(|k| q[k].1), W, H)
                {
                    tri.raster(0, 0, W - 1, H - 1, |x, y, _| {
                        cover[(y * W + x) as usize] += 1
                    });
                }
            }
        }
    }
    cover
}

proptest! {
    #![proptest_config(ProptestConfig::with_cases(200))]

    #[test]
    fn shared_edges_are_watertight_and_never_double_covered(
        n in 2usize..7,
        jitter in proptest::collection::vec((-1.0f32..1.0, -1.0f32..1.0), 64),
        diag in proptest::collection::vec(any::<bool>(), 49),
    ) {
        let cover = grid_coverage(n, &jitter, &diag);
        let bad: Vec<_> = cover.iter().enumerate().filter(|(_, c)| **c != 1).map(|(i, c)| (i as u32 % W, i as u32 / W, *c)).collect();
        prop_assert!(bad.is_empty(), "pixels (x, y, times covered): {bad:?}");
    }
}

proptest! {
    #![proptest_config(ProptestConfig::with_cases(48))]

    /// The A-buffer sorts by (depth, primitive id): permuting the triangles
    /// changes the ids, so it may change the order only of fragments that
    /// tie exactly in depth. Checked per pixel, in every case:
    /// * a permutation that keeps every exactly tied pair (the census
    ///   below) in its relative order gives a bit-identical frame;
    /// * an arbitrary permutation (rotate and reverse) gives a bit-identical
    ///   frame at every pixel without a tie, and at a tie pixel differs by
    ///   at most what reordering the tied group can change (`tie_bound`).
    #[test]
    fn abuffer_is_independent_of_submission_order(tris in soup(10), seed in any::<u64>()) {
        let n = tris.len();
        let ties = tie_census(&tris);
        let k = (seed as usize) % n;
        let identity: Vec<usize> = (0..n).collect();
        let mut any = identity.clone();
        any.rotate_left(k);
        any.reverse();
        if n > 1 && any == identity {
            // Two triangles rotated by one and reversed: swap them instead,
            // so that every case of two or more triangles permutes them.
            any.swap(0, 1);
        }
        let keeping = keep_tied_order(&any, &ties);
        let x = render(&soup_scene(&tris), &opts(Strategy::ABuffer, W, H)).unwrap();
        let y = render(&soup_scene(&permuted(&tris, &any)), &opts(Strategy::ABuffer, W, H)).unwrap();
        let z = render(&soup_scene(&permuted(&tris, &keeping)), &opts(Strategy::ABuffer, W, H)).unwrap();
        prop_assert_eq!(x.stats.fragments, y.stats.fragments);
        prop_assert_eq!(x.stats.fragments, z.stats.fragments);
        prop_assert!(x.pixels == z.pixels, "tie order kept, yet max diff {}", max_diff(&x, &z));
        for (p, (a, b)) in x.pixels.iter().zip(&y.pixels).enumerate() {
            let tied = &ties.at[p];
            if tied.is_empty() {
                prop_assert!(a == b, "pixel {p} has no tie: {a:?} vs {b:?}");
            } else {
                let bound = tie_bound(&tris, tied);
                for c in 0..4 {
                    let d = nan_is_infinite((a[c] - b[c]).abs());
                    prop_assert!(d <= bound[c], "pixel {p} (ties {tied:?}) channel {c}: {d} > {}", bound[c]);
                }
            }
        }
    }
}

/// Where triangles of a soup tie exactly in depth.
struct Ties {
    /// Per pixel, the triangles (indices into the soup) that tie with
    /// another there; empty where none does.
    at: Vec<Vec<usize>>,
    /// Every pair `(i, j)`, `i < j`, that ties at some pixel.
    pairs: Vec<(usize, usize)>,
}

/// A census of exact depth ties, pair by pair, through the renderer's own
/// depth arithmetic: triangles `i` and `j` alone, opaque and of different
/// colours, rendered by the z-buffer (which keeps the least (depth,
/// primitive id) key) in both submission orders. Where their depths differ
/// the nearer wins in both; where both cover a pixel at exactly the same
/// depth the first submitted wins, so the colour changes with the order.
/// A triangle's depth depends only on its own corners and the camera, so
/// the ties are those of the whole soup.
fn tie_census(tris: &[GenTri]) -> Ties {
    let mut ties = Ties {
        at: vec![Vec::new(); (W * H) as usize],
        pairs: Vec::new(),
    };
    let opaque = |c: glam::Vec3| {
        let mut m = unlit(c, 1.0);
        m.alpha_mode = oit::scene::AlphaMode::Opaque;
        m
    };
    // `i` red, `j` green, submitted in either order.
    let pair = |i: &GenTri, j: &GenTri, i_first: bool| {
        let mut s = soup_scene(&[]);
        let (red, green) = ((i.p, opaque(glam::Vec3::X)), (j.p, opaque(glam::Vec3::Y)));
        let [a, b] = if i_first { [red, green] } else { [green, red] };
        push_triangle(&mut s, a.0, a.1);
        push_triangle(&mut s, b.0, b.1);
        render(&s, &opts(Strategy::ZBuffer, W, H)).unwrap()
    };
    for i in 0..tris.len() {
        for j in i + 1..tris.len() {
            let a = pair(&tris[i], &tris[j], true);
            let b = pair(&tris[i], &tris[j], false);
            let mut found = false;
            for (p, (u, v)) in a.pixels.iter().zip(&b.pixels).enumerate() {
                // A tie shows the first submitted: red in `a`, green in `b`.
                if u[0] == 1.0 && v[1] == 1.0 {
                    for t in [i, j] {
                        if !ties.at[p].contains(&t) {
                            ties.at[p].push(t);
                        }
                    }
                    found = true;
                }
            }
            if found {
                ties.pairs.push((i, j));
            }
        }
    }
    ties
}

/// `order` (a permutation of soup indices) changed so that every tied pair
/// keeps its original relative order: the places of the triangles that
/// tie with any other are refilled with them in ascending index.
fn keep_tied_order(order: &[usize], ties: &Ties) -> Vec<usize> {
    let tied = |t: usize| ties.pairs.iter().any(|&(i, j)| i == t || j == t);
    let mut sorted: Vec<usize> = order.iter().copied().filter(|&t| tied(t)).collect();
    sorted.sort_unstable();
    let mut next = sorted.into_iter();
    order
        .iter()
        .map(|&t| if tied(t) { next.next().unwrap() } else { t })
        .collect()
}

fn permuted(tris: &[GenTri], order: &[usize]) -> Vec<GenTri> {
    order.iter().map(|&i| tris[i].clone()).collect()
}

/// How far a pixel may change when the triangles `tied` (which tie there)
/// are composited in another order, per channel. Everything in front of
/// the tied group is the same fragments in the same order, so it is the
/// group's composite, seen through the transmittance in front (at most 1),
/// that changes: for colours in [0, 1] that composite lies in
/// `[0, 1 - prod(1 - a)]` in any order, so it moves by at most that. The
/// transmittance (and the alpha channel) is a product of the same factors
/// in another order: rounding only, at most one ulp of 1 per fragment of
/// the pixel; 16 ulps covers the soup's at most 12 triangles, and the same
/// 16 ulps are added to the colour bound for its rounding. Measured over
/// 48 cases: the alpha channel never moved (0 ulps), the colour by at most
/// 0.76 of its bound; 38 of them had ties, 25 a pixel that changed.
fn tie_bound(tris: &[GenTri], tied: &[usize]) -> [f32; 4] {
    let rounding = 16.0 * f32::EPSILON;
    let kept: f32 = tied.iter().map(|&t| 1.0 - tris[t].alpha).product();
    let colour = 1.0 - kept + rounding;
    [colour, colour, colour, rounding]
}

#[test]
fn tie_census_finds_coplanar_overlap_and_nothing_else() {
    use glam::Vec3;
    let t = |z: f32, dx: f32| GenTri {
        p: [
            Vec3::new(-1.0 + dx, -1.0, z),
            Vec3::new(1.0 + dx, -1.0, z),
            Vec3::new(dx, 1.0, z),
        ],
        color: Vec3::ONE,
        alpha: 0.5,
    };
    // 0 and 1 coplanar and overlapping; 2 behind both; 3 coplanar with
    // 0 and 1 but off to the side, overlapping 1 only.
    let ties = tie_census(&[t(-2.0, 0.0), t(-2.0, 0.5), t(-2.5, 0.0), t(-2.0, 1.9)]);
    assert_eq!(ties.pairs, vec![(0, 1), (1, 3)]);
    let both = ties.at.iter().filter(|v| v.len() >= 2).count();
    assert!(both > 20, "{both} tie pixels");
    assert_eq!(keep_tied_order(&[3, 2, 1, 0], &ties), vec![0, 2, 1, 3]);
}

#[test]
fn frame_is_bit_identical_whatever_the_thread_count() {
    let scene = oit::scene::presets::build("spheres:count=27,segments=10").unwrap();
    for strategy in Strategy::DEFAULT_SET {
        let run = |threads| {
            render(
                &scene,
                &RenderOptions {
                    threads: Some(threads),
                    strategy,
                    width: 96,
                    height: 80,
                    ..RenderOptions::default()
                },
            )
            .unwrap()
        };
        let one = run(1);
        for t in [2, 3, 7] {
            let f = run(t);
            assert!(
                f.pixels == one.pixels,
                "{strategy}: {t} threads differ from 1"
            );
            assert_eq!(f.stats.fragments, one.stats.fragments);
        }
    }
}

#[test]
fn triangle_crossing_the_camera_plane_renders() {
    // One vertex behind the eye: the near-plane clip must keep the visible part.
    let mut s = oit::Scene {
        camera: Some(camera()),
        ..oit::Scene::default()
    };
    push_triangle(
        &mut s,
        [
            glam::Vec3::new(-1.0, -1.0, -2.0),
            glam::Vec3::new(1.0, -1.0, -2.0),
            glam::Vec3::new(0.0, 0.5, 3.0),
        ],
        unlit(glam::Vec3::ONE, 0.5),
    );
    let f = render(&s, &opts(Strategy::ABuffer, 32, 32)).unwrap();
    assert!(f.stats.fragments > 100, "{}", f.stats.fragments);
    assert_eq!(f.count_invalid(), 0);
}

/// A floor mesh (y = -1) that runs from behind the camera to far in front,
/// jittered and triangulated with random diagonals: its edges cross the
/// near plane, so clipping cuts triangles along edges they share. The
/// clipper interpolates each edge from its outside vertex (whichever way a
/// triangle walks it), so the pieces still meet exactly: with one
/// translucent layer of alpha 0.5, every pixel is covered at most once,
/// and pixels whose ray meets the floor well inside its extent exactly once.
fn floor_coverage(n: usize, jitter: &[(f32, f32)], diag: &[bool], eye_y: f32) -> (u32, u32, u32) {
    let (x0, x1, z0, z1) = (-40.0f32, 40.0f32, 6.0f32, -30.0f32);
    let mut positions = Vec::new();
    for j in 0..=n {
        for i in 0..=n {
            let interior = i > 0 && i < n && j > 0 && j < n;
            let (jx, jz) = if interior {
                jitter[j * (n + 1) + i]
            } else {
                (0.0, 0.0)
            };
            let u = (i as f32 + 0.25 * jx) / n as f32;
            let v = (j as f32 + 0.25 * jz) / n as f32;
            positions.push(glam::Vec3::new(
                x0 + u * (x1 - x0),
                -1.0,
                z0 + v * (z1 - z0),
            ));
        }
    }
    let k = |i: usize, j: usize| (j * (n + 1) + i) as u32;
    let mut indices = Vec::new();
    for j in 0..n {
        for i in 0..n {
            let q = [k(i, j), k(i + 1, j), k(i + 1, j + 1), k(i, j + 1)];
            if diag[j * n + i] {
                indices.push([q[0], q[1], q[2]]);
                indices.push([q[0], q[2], q[3]]);
            } else {
                indices.push([q[0], q[1], q[3]]);
                indices.push([q[1], q[2], q[3]]);
            }
        }
    }
    let mut scene = oit::scene::Scene {
        materials: vec![unlit(glam::Vec3::ONE, 0.5)],
        camera: Some(oit::scene::Camera {
            eye: glam::Vec3::new(0.0, eye_y, 0.0),
            target: glam::Vec3::new(0.0, eye_y - 0.3, -1.0),
            ..camera()
        }),
        ..Default::default()
    };
    scene.meshes.push(oit::scene::Mesh {
        name: "floor".into(),
        normals: vec![glam::Vec3::Y; positions.len()],
        positions,
        indices,
        material: 0,
        ..Default::default()
    });
    let f = render(&scene, &opts(Strategy::ABuffer, W, H)).unwrap();
    let cam = scene.camera.unwrap();
    let view = cam.view();
    let proj = cam.projection(W as f32 / H as f32);
    let inv = (proj * view).inverse();
    let (mut doubled, mut holes, mut checked) = (0, 0, 0);
    for y in 0..H {
        for x in 0..W {
            let a = f.pixels[(y * W + x) as usize][3];
            let layers = if a == 0.0 {
                0
            } else if (a - 0.5).abs() < 1e-6 {
                // One layer gives alpha 0.5 (exactly, up to an ulp), two
                // give 0.75: 1e-6 only separates them.
                1
            } else {
                2
            };
            doubled += (layers > 1) as u32;
            // Where the pixel centre's ray meets the floor.
            let ndc = glam::Vec2::new(
                (x as f32 + 0.5) / W as f32 * 2.0 - 1.0,
                1.0 - (y as f32 + 0.5) / H as f32 * 2.0,
            );
            let p = inv.project_point3(ndc.extend(0.5));
            let d = (p - cam.eye).normalize();
            // Rays at or above the horizon never meet the floor (and those
            // within 1e-3 of it meet it past its far edge): not checked.
            if d.y >= -1e-3 {
                continue;
            }
            let hit = cam.eye + d * ((-1.0 - cam.eye.y) / d.y);
            let inside =
                hit.x > x0 + 1.0 && hit.x < x1 - 1.0 && hit.z < z0 - 1.0 && hit.z > z1 + 1.0;
            holes += (inside && layers == 0) as u32;
            checked += inside as u32;
        }
    }
    (doubled, holes, checked)
}

proptest! {
    #![proptest_config(ProptestConfig::with_cases(64))]

    #[test]
    fn near_clipped_shared_edges_stay_watertight(
        n in 2usize..7,
        jitter in prop::collection::vec((-1.0f32..1.0, -1.0f32..1.0), 64),
        diag in prop::collection::vec(any::<bool>(), 49),
        eye_y in 0.05f32..2.0,
    ) {
        let (doubled, holes, checked) = floor_coverage(n, &jitter, &diag, eye_y);
        prop_assert_eq!((doubled, holes), (0, 0));
        // The floor fills the lower part of the view: the hole check saw pixels.
        prop_assert!(checked > 50, "only {} pixels checked", checked);
    }
}
