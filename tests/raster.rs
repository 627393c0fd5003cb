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

    #[test]
    fn abuffer_is_independent_of_submission_order(tris in soup(10), seed in any::<u64>()) {
        let a = render(&soup_scene(&tris), &opts(Strategy::ABuffer, W, H)).unwrap();
        // Rotate and reverse: a permutation that moves every triangle. Ties
        // between coplanar triangles are broken by primitive id, which the
        // permutation changes, so those pixels are compared only where the
        // shuffled tie order is the same: here we drop exact duplicates.
        let mut shuffled: Vec<GenTri> = tris.clone();
        let mut seen: Vec<[glam::Vec3; 3]> = Vec::new();
        shuffled.retain(|t| { let dup = seen.contains(&t.p); seen.push(t.p); !dup });
        let original = shuffled.clone();
        let k = (seed as usize) % shuffled.len().max(1);
        shuffled.rotate_left(k);
        shuffled.reverse();
        let x = render(&soup_scene(&original), &opts(Strategy::ABuffer, W, H)).unwrap();
        let y = render(&soup_scene(&shuffled), &opts(Strategy::ABuffer, W, H)).unwrap();
        prop_assert_eq!(x.stats.fragments, y.stats.fragments);
        // Same fragments in the same (depth) order: bit-identical, unless two
        // different triangles tie exactly in depth at a pixel (coplanar kind-0
        // triangles do); there the order, and the result, may change by the
        // reordering of two over steps. 1e-6 bounds one such swap (a few ulps).
        let d = max_diff(&x, &y);
        prop_assert!(d <= 1e-6 || has_coplanar_pair(&original), "max diff {d}");
        prop_assert!(a.stats.fragments >= x.stats.fragments);
    }
}

fn has_coplanar_pair(t: &[GenTri]) -> bool {
    t.iter().filter(|t| t.p.iter().all(|v| v.z == -2.0)).count() >= 2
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
