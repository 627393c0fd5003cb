//! Coincident faces on both back ends. The exact strategies promise one
//! order, (depth, primitive id), and faces lying on each other differ in
//! depth only by the last bits of the arithmetic that computes it; with the
//! hardware's interpolated depth as the GPU's key the order of such faces
//! differed from the CPU's (issue 12: a CSG model, 8.6% of its pixels off
//! by more than 1/255 at 256x256). Since the GPU computes the key as the
//! CPU does (`src/gpu/shaders/key.wgsl`), the A-buffer and peeling agree
//! on every pixel here, at four sizes.
//!
//! The scene (`coincident_scene`): two boxes sharing a face, each
//! triangulating it along another diagonal; a hemisphere closed by a cap
//! whose fan lies on a disc of twice as many segments; a quad repeated with
//! its corners in another order and another material; a 5x5 grid lying on
//! a box face. Every material unlit, alpha 0.5, its own colour, so an
//! order flip changes a pixel by far more than 1/255.

#![cfg(feature = "gpu")]

mod common;
use common::gpu::{diff, gpu};
use common::unlit;

use glam::Vec3;
use oit::scene::{Camera, Mesh, Scene};
use oit::{Backend, RenderOptions, Strategy};

/// Appends a mesh of `quads` (corners counter-clockwise from outside) and
/// `tris` with a new material of colour `c`.
fn push_mesh(scene: &mut Scene, name: &str, quads: &[[Vec3; 4]], tris: &[[Vec3; 3]], c: Vec3) {
    let mut m = Mesh {
        name: name.into(),
        material: scene.materials.len(),
        ..Mesh::default()
    };
    let mut add = |p: &[Vec3], idx: &[[u32; 3]]| {
        let base = m.positions.len() as u32;
        let n = (p[1] - p[0]).cross(p[2] - p[0]).normalize_or_zero();
        m.positions.extend_from_slice(p);
        m.normals.extend(std::iter::repeat_n(n, p.len()));
        m.indices.extend(idx.iter().map(|t| t.map(|i| base + i)));
    };
    for q in quads {
        add(q, &[[0, 1, 2], [0, 2, 3]]);
    }
    for t in tris {
        add(t, &[[0, 1, 2]]);
    }
    scene.meshes.push(m);
    scene.materials.push(unlit(c, 0.5));
}

/// The six faces of the box `lo..hi`, counter-clockwise from outside;
/// `flip` starts each face's corners one later (its other diagonal).
fn box_faces(lo: Vec3, hi: Vec3, flip: bool) -> Vec<[Vec3; 4]> {
    let v = |i: u32| {
        Vec3::new(
            if i & 1 != 0 { hi.x } else { lo.x },
            if i & 2 != 0 { hi.y } else { lo.y },
            if i & 4 != 0 { hi.z } else { lo.z },
        )
    };
    let faces = [
        [0, 4, 6, 2],
        [1, 3, 7, 5],
        [0, 1, 5, 4],
        [2, 6, 7, 3],
        [0, 2, 3, 1],
        [4, 5, 7, 6],
    ];
    faces
        .iter()
        .map(|f| {
            let r = if flip { 1 } else { 0 };
            std::array::from_fn(|k| v(f[(k + r) % 4]))
        })
        .collect()
}

/// A point of the circle of radius `r` at height `y`, angle `a`.
fn on_circle(r: f32, y: f32, a: f32) -> Vec3 {
    Vec3::new(r * a.cos(), y, r * a.sin())
}

fn coincident_scene() -> Scene {
    let mut s = Scene {
        name: "coincident".into(),
        camera: Some(Camera {
            eye: Vec3::new(2.2, 2.6, 3.4),
            target: Vec3::new(0.0, 0.1, 0.0),
            up: Vec3::Y,
            yfov: 0.9,
            znear: 0.1,
            zfar: 20.0,
        }),
        ..Scene::default()
    };
    // Two boxes sharing the face x = 0, triangulated along other diagonals.
    let (a_lo, a_hi) = (Vec3::new(-1.0, -0.5, -0.5), Vec3::new(0.0, 0.5, 0.5));
    let (b_lo, b_hi) = (Vec3::new(0.0, -0.5, -0.5), Vec3::new(1.0, 0.5, 0.5));
    push_mesh(
        &mut s,
        "box a",
        &box_faces(a_lo, a_hi, false),
        &[],
        Vec3::new(0.9, 0.2, 0.1),
    );
    push_mesh(
        &mut s,
        "box b",
        &box_faces(b_lo, b_hi, true),
        &[],
        Vec3::new(0.1, 0.3, 0.9),
    );
    // A hemisphere on the top of box b, its cap a fan of 12 on the plane
    // y = 0.5, and a disc of 24 segments on the same plane.
    let (c, r, seg) = (Vec3::new(0.5, 0.5, 0.0), 0.45, 12u32);
    let step = std::f32::consts::TAU / seg as f32;
    let mut dome = Vec::new();
    let mut cap = Vec::new();
    for k in 0..seg {
        let (a0, a1) = (k as f32 * step, (k + 1) as f32 * step);
        for j in 0..4u32 {
            let (e0, e1) = (
                j as f32 * std::f32::consts::FRAC_PI_8,
                (j + 1) as f32 * std::f32::consts::FRAC_PI_8,
            );
            let p = |a: f32, e: f32| c + on_circle(r * e.cos(), r * e.sin(), a);
            dome.push([p(a0, e0), p(a0, e1), p(a1, e1), p(a1, e0)]);
        }
        cap.push([c, c + on_circle(r, 0.0, a1), c + on_circle(r, 0.0, a0)]);
    }
    push_mesh(&mut s, "dome", &dome, &cap, Vec3::new(0.2, 0.8, 0.3));
    let disc: Vec<[Vec3; 3]> = (0..2 * seg)
        .map(|k| {
            let (a0, a1) = (
                k as f32 * step / 2.0 + 0.1,
                (k + 1) as f32 * step / 2.0 + 0.1,
            );
            [c, c + on_circle(r, 0.0, a0), c + on_circle(r, 0.0, a1)]
        })
        .collect();
    push_mesh(&mut s, "disc", &[], &disc, Vec3::new(0.9, 0.8, 0.1));
    // A quad in front of the boxes, and the same quad from another corner
    // in another material.
    let q = [
        Vec3::new(-1.2, -0.7, 0.8),
        Vec3::new(1.1, -0.6, 0.9),
        Vec3::new(1.0, 0.9, 0.6),
        Vec3::new(-1.1, 0.8, 0.5),
    ];
    push_mesh(&mut s, "quad", &[q], &[], Vec3::new(0.8, 0.1, 0.8));
    push_mesh(
        &mut s,
        "quad again",
        &[[q[1], q[2], q[3], q[0]]],
        &[],
        Vec3::new(0.1, 0.9, 0.9),
    );
    // A 5x5 grid on box a's front face z = 0.5.
    let grid: Vec<[Vec3; 4]> = (0..25)
        .map(|i| {
            let (x, y) = ((i % 5) as f32 * 0.2 - 1.0, (i / 5) as f32 * 0.2 - 0.5);
            [
                Vec3::new(x, y, 0.5),
                Vec3::new(x + 0.2, y, 0.5),
                Vec3::new(x + 0.2, y + 0.2, 0.5),
                Vec3::new(x, y + 0.2, 0.5),
            ]
        })
        .collect();
    push_mesh(&mut s, "grid", &grid, &[], Vec3::new(0.95, 0.95, 0.95));
    s
}

#[test]
fn coincident_faces_composite_in_the_cpus_order() {
    let Some(g) = gpu() else { return };
    let scene = coincident_scene();
    let exact = g.exact_sort_key();
    if !exact {
        println!("the device lacks SHADER_F64/SHADER_INT64: the GPU sorts by the hardware's depth, results printed, not checked");
    }
    let mut worst = 0;
    for strategy in [Strategy::ABuffer, Strategy::Peel { max_layers: None }] {
        for size in [64, 128, 256, 512] {
            let o = RenderOptions {
                strategy,
                width: size,
                height: size,
                ..RenderOptions::default()
            };
            let cpu = oit::render(&scene, &o).unwrap();
            let gf = g
                .render(
                    &scene,
                    &RenderOptions {
                        backend: Backend::Gpu,
                        ..o
                    },
                )
                .unwrap();
            let d = diff(&cpu, &gf);
            println!(
                "coincident {strategy} {size}x{size}: RMSE {:.2e}, {} of {} pixels > 1/255, \
                 fragments {} / {} (max depth complexity {})",
                d.rmse,
                d.bad_pixels,
                size * size,
                cpu.stats.fragments,
                gf.stats.fragments,
                cpu.stats.layers
            );
            assert_eq!(cpu.stats.fragments, gf.stats.fragments, "{strategy} {size}");
            worst = worst.max(d.bad_pixels);
            // Keys equal bit for bit: a pixel can only differ by the shading
            // and compositing arithmetic of unlit colours, which is far
            // below 1/255.
            if exact {
                assert_eq!(d.bad_pixels, 0, "{strategy} {size}x{size}: {d:?}");
            }
        }
    }
    println!("worst: {worst} pixels > 1/255");
}
