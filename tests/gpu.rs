//! The GPU back end against the CPU back end, which is the reference.
//!
//! Every test is written once over the back end where it can be. GPU tests
//! print a skip reason when no adapter exists, and fail instead when
//! `OIT_REQUIRE_GPU=1` (CI sets it; lavapipe is there).
//!
//! Image tolerance (`assert_close`): RMSE over all channels <= 1e-3, and at
//! most 0.1% of pixels differing by more than 1/255 in some channel. Why
//! not bit equality:
//! * f32 evaluation order and FMA contraction differ between rustc (no
//!   contraction) and the shader compiler (llvmpipe contracts freely);
//! * `exp`, `log`, `pow`, `sqrt` on the GPU are within a few ULP, not
//!   correctly rounded, and `pow` amplifies its log's error by the exponent;
//! * the hardware interpolates barycentrics from float vertex positions,
//!   the CPU from snapped fixed-point ones in f64: attribute values differ
//!   in the last bits (the sort key's depth does not where the device has
//!   64-bit shader arithmetic, `shaders/key.wgsl`; elsewhere it is the
//!   hardware's, and where two surfaces cross the (depth, primitive id)
//!   order of a few pixels on the crossing line can flip, which changes
//!   their colour by far more than 1/255: hence a count of pixels rather
//!   than a maximum);
//! * a masked material's alpha test at its cutoff flips with those last
//!   bits (`tests/gpu_sizes.rs`);
//! * on another GPU than lavapipe, edge coverage can differ where a
//!   vertex's float screen position rounds to a different 1/256 sub-pixel
//!   step: the CPU rounds as lavapipe does (`coverage_matches`).

#![cfg(feature = "gpu")]

mod common;
use common::gpu::{diff, gpu, presets};
use common::lod_probe;

use glam::{Vec2, Vec3, Vec4};
use oit::gpu::layout::{ConformanceCase, BYTES_PER_FRAGMENT};
use oit::gpu::{conformance, GpuRenderer};
use oit::scene::{
    AlphaMode, Camera, Illumination, Light, Material, Mesh, Scene, ShadingMode, Texture, Wrap,
};
use oit::{Backend, Frame, OpacityModel, RenderOptions, Strategy};

/// The strategies of issues 2-12 that composite translucency (`zbuffer`
/// refuses it, `auto` runs one of these). The strategies of issues 13 and
/// 14 have their own CPU/GPU agreement tests over the same presets at
/// 64x64 (their files under tests/), so that CI's time stays bounded: this
/// file already takes five to six minutes on lavapipe.
const STRATEGIES: [Strategy; 5] = [
    Strategy::ABuffer,
    Strategy::PainterObject,
    Strategy::PainterTriangle,
    Strategy::Peel { max_layers: None },
    Strategy::Peel {
        max_layers: Some(2),
    },
];

/// `base` with some fields changed (`RenderOptions` is non-exhaustive).
fn tweak(base: RenderOptions, f: impl FnOnce(&mut RenderOptions)) -> RenderOptions {
    let mut o = base;
    f(&mut o);
    o
}

fn opts(strategy: Strategy, backend: Backend) -> RenderOptions {
    tweak(RenderOptions::default(), |o| {
        o.backend = backend;
        o.strategy = strategy;
        o.width = 128;
        o.height = 128;
    })
}

fn render(scene: &Scene, o: &RenderOptions) -> Frame {
    match o.backend {
        Backend::Gpu => gpu()
            .expect("checked by the caller")
            .render(scene, o)
            .unwrap_or_else(|e| panic!("GPU {}: {e}", o.strategy)),
        _ => oit::render(scene, o).unwrap_or_else(|e| panic!("CPU {}: {e}", o.strategy)),
    }
}

fn assert_close(what: &str, cpu: &Frame, gpu: &Frame) {
    let d = diff(cpu, gpu);
    let n = cpu.pixels.len();
    println!(
        "{what}: RMSE {:.2e}, {} of {n} pixels > 1/255, max {:.3e}",
        d.rmse, d.bad_pixels, d.max
    );
    assert_eq!(gpu.count_invalid(), 0, "{what}: NaN or negative values");
    // The reasons are the module doc's. Measured on lavapipe (llvmpipe,
    // LLVM 15) over every case of this file at 128x128: RMSE at most
    // 5.9e-4 (preset `spheres`, peel:2: a few pixels where two surfaces
    // cross swap order), so 1e-3 is a margin of 1.7; at most 6 of 16384
    // pixels (0.037%, preset `shading`, painter-object) above 1/255, so
    // 0.1% is a margin of 2.7. A NaN difference fails both (NaN <= x is
    // false; `diff` counts it as an infinite maximum).
    assert!(d.rmse <= 1e-3, "{what}: RMSE {:.3e} > 1e-3 ({d:?})", d.rmse);
    assert!(
        d.bad_pixels as f64 <= 0.001 * n as f64,
        "{what}: {} pixels > 1/255 ({d:?})",
        d.bad_pixels
    );
}

/// Compares every strategy on `scene`, CPU against GPU.
fn case(name: &str, scene: &Scene, base: &RenderOptions) {
    if gpu().is_none() {
        return;
    }
    for s in STRATEGIES {
        let o = tweak(base.clone(), |o| {
            o.strategy = s;
        });
        let cpu = render(
            scene,
            &tweak(o.clone(), |o| {
                o.backend = Backend::Cpu;
            }),
        );
        let g = render(
            scene,
            &tweak(o.clone(), |o| {
                o.backend = Backend::Gpu;
            }),
        );
        assert_close(&format!("{name} {s}"), &cpu, &g);
        assert_eq!(
            cpu.stats.fragments, g.stats.fragments,
            "{name} {s}: translucent fragment counts"
        );
        assert_eq!(cpu.stats.layers, g.stats.layers, "{name} {s}: layers");
        assert_eq!(cpu.stats.left_out, g.stats.left_out, "{name} {s}: left out");
        assert_eq!(
            cpu.stats.opaque_fragments, g.stats.opaque_fragments,
            "{name} {s}: opaque fragments"
        );
    }
}

// ---- hand-built scenes ----

fn mat(name: &str, rgba: Vec4, f: impl FnOnce(&mut Material)) -> Material {
    let mut m = Material {
        name: name.into(),
        base_color: rgba,
        alpha_mode: AlphaMode::Blend,
        ..Default::default()
    };
    if rgba.w >= 1.0 {
        m.alpha_mode = AlphaMode::Opaque;
    }
    f(&mut m);
    m
}

/// A quad in the plane through `c` spanned by `u` and `v`, with UVs.
fn quad(name: &str, c: Vec3, u: Vec3, v: Vec3, material: usize) -> Mesh {
    let positions = vec![c - u - v, c + u - v, c + u + v, c - u + v];
    let n = u.cross(v).normalize();
    Mesh {
        name: name.into(),
        positions,
        normals: vec![n; 4],
        uvs: Some(vec![
            Vec2::new(0.0, 1.0),
            Vec2::new(1.0, 1.0),
            Vec2::new(1.0, 0.0),
            Vec2::new(0.0, 0.0),
        ]),
        indices: vec![[0, 1, 2], [0, 2, 3]],
        material,
        ..Default::default()
    }
}

fn sphere(
    name: &str,
    c: Vec3,
    r: f32,
    rings: u32,
    segs: u32,
    material: usize,
    colored: bool,
) -> Mesh {
    let mut m = Mesh {
        name: name.into(),
        material,
        ..Default::default()
    };
    let mut uvs = Vec::new();
    let mut colors = Vec::new();
    for i in 0..=rings {
        let th = std::f32::consts::PI * i as f32 / rings as f32;
        for j in 0..=segs {
            let ph = 2.0 * std::f32::consts::PI * j as f32 / segs as f32;
            let n = Vec3::new(th.sin() * ph.cos(), th.cos(), th.sin() * ph.sin());
            m.positions.push(c + n * r);
            m.normals.push(n);
            uvs.push(Vec2::new(j as f32 / segs as f32, i as f32 / rings as f32));
            colors.push(Vec4::new(
                0.5 + 0.5 * n.x,
                0.5 + 0.5 * n.y,
                0.5 + 0.5 * n.z,
                1.0,
            ));
        }
    }
    for i in 0..rings {
        for j in 0..segs {
            let a = i * (segs + 1) + j;
            let b = a + segs + 1;
            if i != 0 {
                m.indices.push([a, a + 1, b]);
            }
            if i != rings - 1 {
                m.indices.push([a + 1, b + 1, b]);
            }
        }
    }
    m.uvs = Some(uvs);
    if colored {
        m.colors = Some(colors);
    }
    m
}

fn checker(name: &str, n: u32, wrap: Wrap, alpha: bool) -> Texture {
    let texels = (0..n * n)
        .map(|i| {
            let (x, y) = (i % n, i / n);
            let on = (x + y) % 2 == 0;
            let a = if alpha && on { 0.2 } else { 1.0 };
            if on {
                Vec4::new(0.9, 0.8, 0.2, a)
            } else {
                Vec4::new(0.1, 0.3, 0.7, a)
            }
        })
        .collect();
    Texture::new(name, n, n, texels, wrap, Wrap::MirroredRepeat)
}

/// Overlapping translucent quads over an opaque textured backdrop: every
/// opacity feature (coloured absorption, unlit, emission, a masked quad,
/// a double-sided quad seen from behind, a culled back face, coplanar
/// twins tied on depth).
fn layers_scene() -> Scene {
    let materials = vec![
        mat("backdrop", Vec4::ONE, |m| {
            m.base_color_texture = Some(0);
            m.illumination = Illumination::BlinnPhong {
                ka: 0.2,
                kd: 0.9,
                ks: 0.3,
                shininess: 40.0,
            };
        }),
        mat("red", Vec4::new(0.9, 0.1, 0.1, 0.45), |_| {}),
        mat("green", Vec4::new(0.1, 0.9, 0.2, 0.45), |m| {
            m.shading = ShadingMode::Flat
        }),
        mat("tinted", Vec4::new(0.8, 0.8, 0.9, 0.2), |m| {
            m.absorption = Vec3::new(0.2, 1.0, 3.0);
            m.thickness = 0.5;
            m.illumination = Illumination::CookTorrance {
                roughness: 0.3,
                f0: Vec3::new(0.04, 0.5, 0.9),
                kd: 0.7,
            };
        }),
        mat("unlit", Vec4::new(0.2, 0.4, 1.0, 0.6), |m| {
            m.unlit = true;
            m.emissive = Vec3::new(0.05, 0.0, 0.1);
        }),
        mat("mask", Vec4::ONE, |m| {
            m.alpha_mode = AlphaMode::Mask { cutoff: 0.5 };
            m.base_color_texture = Some(1);
        }),
        mat("backside", Vec4::new(0.9, 0.9, 0.2, 0.5), |m| {
            m.double_sided = true;
            m.shading = ShadingMode::Gouraud;
        }),
        mat("culled", Vec4::new(1.0, 0.0, 1.0, 0.9), |_| {}),
        mat("twin-a", Vec4::new(1.0, 0.5, 0.0, 0.5), |_| {}),
        mat("twin-b", Vec4::new(0.0, 0.5, 1.0, 0.5), |_| {}),
    ];
    let (x, y) = (Vec3::X, Vec3::Y);
    let meshes = vec![
        // Half extent 2: past the frame's edges (see
        // `shared_edge_past_the_viewport_is_watertight_on_both`).
        quad("backdrop", Vec3::new(0.0, 0.0, -1.0), x * 2.0, y * 2.0, 0),
        quad("red", Vec3::new(-0.3, 0.2, 0.0), x * 0.8, y * 0.6, 1),
        quad("green", Vec3::new(0.3, -0.1, 0.3), x * 0.7, y * 0.8, 2),
        quad(
            "tinted",
            Vec3::new(0.0, 0.0, 0.6),
            x * 0.5 + Vec3::Z * 0.3,
            y * 0.5,
            3,
        ),
        quad("unlit", Vec3::new(0.5, 0.5, -0.5), x * 0.6, y * 0.4, 4),
        quad("mask", Vec3::new(-0.6, -0.6, -0.3), x * 0.5, y * 0.5, 5),
        // Wound clockwise as seen from the camera: a back face.
        quad("backside", Vec3::new(-0.2, -0.5, 0.45), y * 0.3, x * 0.9, 6),
        quad("culled", Vec3::new(0.6, -0.6, 0.5), y * 0.3, x * 0.3, 7),
        quad("twin-a", Vec3::new(0.7, 0.1, 0.2), x * 0.3, y * 0.3, 8),
        quad("twin-b", Vec3::new(0.7, 0.1, 0.2), x * 0.3, y * 0.3, 9),
    ];
    Scene {
        name: "layers".into(),
        meshes,
        materials,
        textures: vec![
            checker("checker", 8, Wrap::Repeat, false),
            checker("holes", 4, Wrap::ClampToEdge, true),
        ],
        lights: vec![
            Light::Directional {
                direction: Vec3::new(0.3, -0.5, -1.0),
                irradiance: Vec3::splat(2.5),
            },
            Light::Point {
                position: Vec3::new(-1.0, 1.0, 2.0),
                intensity: Vec3::new(3.0, 2.5, 2.0),
            },
            Light::Ambient {
                radiance: Vec3::splat(0.2),
            },
        ],
        camera: Some(Camera {
            eye: Vec3::new(0.3, 0.4, 3.0),
            target: Vec3::ZERO,
            up: Vec3::Y,
            yfov: 0.9,
            znear: 0.5,
            zfar: 10.0,
        }),
    }
}

/// Interpenetrating translucent spheres with every illumination model and
/// shading mode, over an opaque sphere; default lights and framing camera.
fn spheres_scene() -> Scene {
    let materials = vec![
        mat("phong", Vec4::new(0.9, 0.3, 0.2, 0.4), |m| {
            m.illumination = Illumination::Phong {
                ka: 0.1,
                kd: 0.8,
                ks: 0.5,
                shininess: 20.0,
            };
            m.shading = ShadingMode::Phong;
        }),
        mat("cook", Vec4::new(0.2, 0.8, 0.3, 0.5), |m| {
            m.illumination = Illumination::CookTorrance {
                roughness: 0.25,
                f0: Vec3::splat(0.04),
                kd: 0.8,
            };
            m.shading = ShadingMode::Gouraud;
            m.double_sided = true;
        }),
        mat("ashikhmin", Vec4::new(0.3, 0.4, 0.9, 0.35), |m| {
            m.illumination = Illumination::AshikhminShirley {
                nu: 10.0,
                nv: 200.0,
                rs: Vec3::splat(0.3),
                rd: 0.8,
            };
            m.shading = ShadingMode::Phong;
            m.base_color_texture = Some(0);
        }),
        mat("flat", Vec4::new(0.9, 0.9, 0.9, 0.3), |m| {
            m.shading = ShadingMode::Flat;
            m.absorption = Vec3::new(2.0, 0.5, 0.1);
            m.thickness = 0.4;
        }),
        mat("core", Vec4::new(0.8, 0.7, 0.5, 1.0), |m| {
            m.illumination = Illumination::BlinnPhong {
                ka: 0.2,
                kd: 0.9,
                ks: 0.4,
                shininess: 64.0,
            };
        }),
    ];
    let meshes = vec![
        sphere("core", Vec3::new(0.0, -0.2, -0.6), 0.35, 12, 20, 4, false),
        sphere("phong", Vec3::new(-0.4, 0.0, 0.0), 0.6, 14, 24, 0, true),
        sphere("cook", Vec3::new(0.35, 0.15, 0.1), 0.55, 12, 20, 1, false),
        sphere(
            "ashikhmin",
            Vec3::new(0.0, -0.35, 0.35),
            0.45,
            12,
            22,
            2,
            false,
        ),
        sphere("flat", Vec3::new(0.2, 0.5, -0.3), 0.4, 8, 12, 3, false),
    ];
    Scene {
        name: "hand-spheres".into(),
        meshes,
        materials,
        textures: vec![checker("checker", 16, Wrap::Repeat, false)],
        lights: Vec::new(),
        camera: None,
    }
}

#[test]
fn strategies_agree_on_layers() {
    case(
        "layers",
        &layers_scene(),
        &opts(Strategy::ABuffer, Backend::Gpu),
    );
}

#[test]
fn strategies_agree_on_spheres() {
    case(
        "spheres",
        &spheres_scene(),
        &opts(Strategy::ABuffer, Backend::Gpu),
    );
}

#[test]
fn strategies_agree_linear_grazing_and_overrides() {
    let mut o = opts(Strategy::ABuffer, Backend::Gpu);
    o.opacity = OpacityModel::Linear;
    o.grazing = true;
    o.background = [0.1, 0.1, 0.2, 1.0];
    case("spheres linear grazing", &spheres_scene(), &o);
    for mode in ShadingMode::ALL {
        let o = tweak(o.clone(), |o| {
            o.shading = Some(mode);
            o.opacity = OpacityModel::Exact;
            o.grazing = false;
            o.background = [0.0, 0.0, 0.0, 0.0];
        });
        case(&format!("layers {}", mode.name()), &layers_scene(), &o);
    }
}

// ---- clipped triangles: the A-buffer re-shades them as the CPU clips them ----

/// Three translucent triangles with per-vertex colours and normals, each
/// clipped by the CPU's setup: one crossing the near plane (a vertex behind
/// the eye), one crossing the far plane, one reaching far past the frame's
/// edges (40 units wide at depth 2.5: past any guard band).
fn clipped_scene() -> Scene {
    let colors = vec![
        Vec4::new(1.0, 0.1, 0.1, 1.0),
        Vec4::new(0.1, 1.0, 0.1, 1.0),
        Vec4::new(0.1, 0.1, 1.0, 1.0),
    ];
    let normals = vec![Vec3::Z, Vec3::new(0.6, 0.0, 0.8), Vec3::new(0.0, 0.6, 0.8)];
    let tri = |name: &str, p: [Vec3; 3], material: usize| Mesh {
        name: name.into(),
        positions: p.to_vec(),
        normals: normals.clone(),
        colors: Some(colors.clone()),
        uvs: Some(vec![Vec2::ZERO, Vec2::X, Vec2::Y]),
        indices: vec![[0, 1, 2]],
        material,
        ..Default::default()
    };
    let m = |name: &str| {
        mat(name, Vec4::new(1.0, 1.0, 1.0, 0.5), |m| {
            m.shading = ShadingMode::Gouraud;
            m.double_sided = true;
        })
    };
    Scene {
        name: "clipped".into(),
        meshes: vec![
            tri(
                "near",
                [
                    Vec3::new(-1.5, -1.0, -3.0),
                    Vec3::new(1.5, -1.0, -3.0),
                    Vec3::new(0.3, 0.8, 1.0),
                ],
                0,
            ),
            tri(
                "far",
                [
                    Vec3::new(-3.0, -2.0, -4.0),
                    Vec3::new(3.0, -2.0, -4.0),
                    Vec3::new(0.0, 2.0, -30.0),
                ],
                1,
            ),
            tri(
                "past the edges",
                [
                    Vec3::new(-40.0, -1.2, -2.5),
                    Vec3::new(40.0, -1.5, -2.6),
                    Vec3::new(0.0, 30.0, -6.0),
                ],
                2,
            ),
        ],
        materials: vec![m("near"), m("far"), m("past the edges")],
        camera: Some(Camera {
            eye: Vec3::ZERO,
            target: -Vec3::Z,
            up: Vec3::Y,
            yfov: 0.8,
            znear: 0.5,
            zfar: 10.0,
        }),
        ..Default::default()
    }
}

/// Triangles crossing the near plane, the far plane and the frame's edges.
/// The A-buffer rebuilds barycentrics from the key (clipping as the CPU
/// does, with its screen weights per piece); the raster passes do the same
/// for clipped Gouraud triangles (`raster_fragment` in refragment.wgsl),
/// since the hardware's screen-affine weights on its own clipped pieces
/// differ. Every strategy is held to the usual tolerance. Measured on
/// lavapipe (llvmpipe, LLVM 15) at 128x128, the CPU clipping at the view
/// volume: RMSE at most 6.3e-9 (Gouraud) and 3.0e-6 (Phong; A-buffer
/// 1.3e-7) over every strategy, no pixel > 1/255; peel with the hardware's
/// interpolation was RMSE 1.3e-1, 14515 pixels > 1/255 (Gouraud).
#[test]
fn abuffer_reshades_clipped_triangles_as_the_cpu() {
    if gpu().is_none() {
        return;
    }
    let scene = clipped_scene();
    for mode in [None, Some(ShadingMode::Phong)] {
        let base = tweak(opts(Strategy::ABuffer, Backend::Gpu), |o| o.shading = mode);
        // Every strategy: the raster passes rebuild a clipped Gouraud
        // triangle's fragments as the A-buffer resolve does
        // (`raster_fragment`); with the hardware's own interpolation peel
        // measured RMSE 1.3e-1 here, 14,515 of 16,384 pixels off.
        for s in STRATEGIES {
            let o = tweak(base.clone(), |o| o.strategy = s);
            let cpu = cpu_full(&scene, &o);
            let g = render(&scene, &o);
            let what = format!("clipped {} {s}", mode.map_or("gouraud", |m| m.name()));
            assert_close(&what, &cpu, &g);
            assert_eq!(cpu.stats.fragments, g.stats.fragments, "{what}");
        }
    }
}

// ---- test 4: the A-buffer never drops a fragment ----

#[test]
fn abuffer_tiles_instead_of_dropping() {
    if gpu().is_none() {
        return;
    }
    // Sixteen full-screen translucent layers: 16 fragments per pixel.
    let mut scene = Scene {
        name: "deep".into(),
        ..Default::default()
    };
    for i in 0..16 {
        let c = Vec4::new(
            (i % 3) as f32 * 0.4,
            (i % 5) as f32 * 0.2,
            (i % 7) as f32 * 0.15,
            0.15,
        );
        scene
            .materials
            .push(mat(&format!("layer {i}"), c, |m| m.unlit = true));
        let z = -(i as f32) * 0.1;
        scene.meshes.push(quad(
            &format!("layer {i}"),
            Vec3::new(0.0, 0.0, z),
            Vec3::X * 3.0,
            Vec3::Y * 3.0,
            i,
        ));
    }
    scene.camera = Some(Camera {
        eye: Vec3::new(0.0, 0.0, 2.0),
        target: Vec3::ZERO,
        up: Vec3::Y,
        yfov: 0.8,
        znear: 0.5,
        zfar: 10.0,
    });
    let o = opts(Strategy::ABuffer, Backend::Gpu);
    let cpu = render(
        &scene,
        &tweak(o.clone(), |o| {
            o.backend = Backend::Cpu;
        }),
    );
    let total = cpu.stats.fragments;
    assert_eq!(total, 16 * 128 * 128);
    // A fragment buffer of a seventh of the frame's fragments: at least seven tiles.
    let mut small = GpuRenderer::new().expect("an adapter exists");
    small.set_fragment_buffer_limit(total / 7 * BYTES_PER_FRAGMENT);
    let g = small.render(&scene, &o).expect("tiled A-buffer");
    assert_eq!(g.stats.fragments, total, "fragment counts");
    assert!(
        g.stats.peak_bytes < total * BYTES_PER_FRAGMENT,
        "the fragment buffer was not limited: {} bytes",
        g.stats.peak_bytes
    );
    assert_close("deep abuffer tiled", &cpu, &g);
    // And a limit of one pixel's fragments: row runs of a few pixels each.
    small.set_fragment_buffer_limit(16 * BYTES_PER_FRAGMENT * 40);
    let g = small
        .render(
            &scene,
            &tweak(o.clone(), |o| {
                o.width = 64;
                o.height = 16;
            }),
        )
        .expect("tiny tiles");
    let cpu = render(
        &scene,
        &tweak(o.clone(), |o| {
            o.backend = Backend::Cpu;
            o.width = 64;
            o.height = 16;
        }),
    );
    assert_eq!(g.stats.fragments, cpu.stats.fragments);
    assert_close("deep abuffer tiny tiles", &cpu, &g);
    // The memory budget also tiles, where the CPU would refuse.
    let budget = tweak(o.clone(), |o| {
        o.max_memory = 128 * 128 * 64 + total * BYTES_PER_FRAGMENT / 3;
    });
    let g = gpu()
        .unwrap()
        .render(&scene, &budget)
        .expect("budget-tiled A-buffer");
    assert!(g.stats.peak_bytes <= budget.max_memory);
    assert_close("deep abuffer budget", &cpu_full(&scene, &o), &g);
}

fn cpu_full(scene: &Scene, o: &RenderOptions) -> Frame {
    render(
        scene,
        &tweak(o.clone(), |o| {
            o.backend = Backend::Cpu;
        }),
    )
}

// ---- test 5: no adapter ----

#[test]
fn no_adapter_is_a_clear_error_and_auto_falls_back() {
    match GpuRenderer::with_backends(wgpu::Backends::empty()) {
        Err(oit::Error::GpuUnavailable(msg)) => assert!(msg.starts_with("no adapter"), "{msg}"),
        Err(e) => panic!("wrong error: {e}"),
        Ok(_) => panic!("an adapter without back ends"),
    }
    assert_eq!(
        oit::resolve_backend_with(Backend::Auto, false),
        Backend::Cpu
    );
    assert_eq!(oit::resolve_backend_with(Backend::Auto, true), Backend::Gpu);
    assert_eq!(oit::resolve_backend_with(Backend::Gpu, false), Backend::Gpu);
    // Auto renders on whatever exists, and agrees with the CPU.
    let scene = layers_scene();
    let o = tweak(RenderOptions::default(), |o| {
        o.width = 32;
        o.height = 32;
        o.backend = Backend::Auto;
    });
    let auto = oit::render(&scene, &o).expect("auto renders");
    let cpu = oit::render(
        &scene,
        &tweak(o.clone(), |o| {
            o.backend = Backend::Cpu;
        }),
    )
    .unwrap();
    assert_close("auto", &cpu, &auto);
    if !oit::gpu_available() {
        assert!(matches!(
            oit::render(
                &scene,
                &tweak(o, |o| {
                    o.backend = Backend::Gpu;
                })
            ),
            Err(oit::Error::GpuUnavailable(_))
        ));
    }
}

// ---- test 2: coverage ----

/// Random triangles, unlit opaque white on black, one per frame so that
/// overlaps cannot hide a difference: the covered masks must be equal.
/// Three sets: triangles mostly inside the frame, triangles reaching far
/// past its edges (clipped at the view volume's x and y planes), and
/// triangles crossing the camera plane (clipped at the near plane too).
/// Where a clipped vertex lands is f32 rounding that Vulkan leaves to the
/// implementation: `cpu/setup.rs` rounds as lavapipe does (module docs).
#[test]
fn coverage_matches() {
    let Some(g) = gpu() else { return };
    let mut rng = 0x2545_f491_4f6c_dd1du64;
    let mut next = move || {
        rng ^= rng << 13;
        rng ^= rng >> 7;
        rng ^= rng << 17;
        (rng >> 40) as f32 / (1u64 << 24) as f32
    };
    let white = mat("white", Vec4::ONE, |m| {
        m.unlit = true;
        m.double_sided = true;
    });
    let cam = Camera {
        eye: Vec3::new(0.0, 0.0, 3.0),
        target: Vec3::ZERO,
        up: Vec3::Y,
        yfov: 1.0,
        znear: 0.1,
        zfar: 10.0,
    };
    // (name, triangles, half extent in x and y, z range); the eye is at z = 3.
    let sets = [
        ("inside", 40, 1.5, (-1.0, 1.0)),
        ("past the edges", 120, 8.0, (-2.0, 2.0)),
        ("across the camera plane", 120, 4.0, (-3.0, 6.0)),
    ];
    let mut total = 0;
    for (set, count, extent, (z0, z1)) in sets {
        let (mut mismatched, mut covered, mut scenes) = (0usize, 0usize, 0);
        while scenes < count {
            let mut p = || {
                Vec3::new(
                    (next() * 2.0 - 1.0) * extent,
                    (next() * 2.0 - 1.0) * extent,
                    z0 + next() * (z1 - z0),
                )
            };
            let (a, b, c) = (p(), p(), p());
            if (b - a).cross(c - a).length() < 1e-3 {
                continue;
            }
            scenes += 1;
            let mesh = Mesh {
                name: "tri".into(),
                positions: vec![a, b, c],
                normals: vec![Vec3::Z; 3],
                indices: vec![[0, 1, 2]],
                material: 0,
                ..Default::default()
            };
            let scene = Scene {
                name: "tri".into(),
                meshes: vec![mesh],
                materials: vec![white.clone()],
                camera: Some(cam),
                ..Default::default()
            };
            let o = tweak(RenderOptions::default(), |o| {
                o.width = 97;
                o.height = 61;
            });
            let cpu = oit::render(&scene, &o).unwrap();
            let gf = g
                .render(
                    &scene,
                    &tweak(o, |o| {
                        o.backend = Backend::Gpu;
                    }),
                )
                .unwrap();
            for (p, q) in cpu.pixels.iter().zip(&gf.pixels) {
                let (pc, qc) = (p[0] > 0.5, q[0] > 0.5);
                covered += pc as usize;
                mismatched += (pc != qc) as usize;
            }
        }
        println!(
            "coverage, {set}: {mismatched} pixels differ out of {covered} covered \
             ({count} random triangles, 97x61)"
        );
        total += mismatched;
    }
    assert_eq!(total, 0);
}

/// A quad reaching past the frame's left edge, split along its diagonal:
/// both back ends cover each pixel of the diagonal once. Before the CPU
/// clipped at the view volume as lavapipe does (it clipped at a guard band
/// 4x the viewport), the two disagreed on one pixel of it at 128x128
/// ((3, 38), uncovered on the GPU, whose clipped vertices the CPU did not
/// reproduce), so the layers scene had avoided this exact geometry.
#[test]
fn shared_edge_past_the_viewport_is_watertight_on_both() {
    let Some(g) = gpu() else { return };
    let mut scene = layers_scene();
    scene.meshes.truncate(1);
    let o = opts(Strategy::ABuffer, Backend::Gpu);
    let cpu = render(&scene, &tweak(o.clone(), |o| o.backend = Backend::Cpu));
    let gf = g.render(&scene, &o).unwrap();
    let d = diff(&cpu, &gf);
    println!(
        "shared edge past the viewport: {} pixels differ by more than 1/255 ({d:?})",
        d.bad_pixels
    );
    assert_eq!(d.bad_pixels, 0, "{d:?}");
    assert_eq!(cpu.stats.opaque_fragments, gf.stats.opaque_fragments);
}

// ---- test 3: WGSL shading conformance ----

fn ulp_diff(a: f32, b: f32) -> u32 {
    if a == b {
        return 0;
    }
    if a.is_nan() || b.is_nan() {
        return u32::MAX;
    }
    let key = |x: f32| {
        let i = x.to_bits() as i32;
        if i < 0 {
            i32::MIN.wrapping_sub(i) as i64
        } else {
            i as i64
        }
    };
    (key(a) - key(b)).unsigned_abs().min(u32::MAX as u64) as u32
}

#[test]
fn wgsl_shading_conforms() {
    use conformance::op;
    use oit::shading::{illumination, interpolate, opacity};
    let Some(g) = gpu() else { return };
    let taus = [
        0.0f32,
        1e-30,
        1e-8,
        1e-3,
        0.1,
        0.4999,
        0.5,
        1.0,
        3.0,
        88.0,
        1e4,
        f32::INFINITY,
    ];
    let mut cases = Vec::new();
    let c1 = |op: u32, x: f32| ConformanceCase {
        op,
        a: [x, 0.0, 0.0, 0.0],
        ..Default::default()
    };
    for &t in &taus {
        cases.push(c1(op::EXPM1, -t));
        cases.push(c1(op::EXACT_OPACITY, t));
        cases.push(c1(op::LINEAR_OPACITY, t));
        cases.push(c1(op::TRANSMITTANCE, t));
    }
    for a in [0.0f32, 1e-7, 1e-3, 0.1, 0.45, 0.9, 0.999_999, 1.0] {
        cases.push(c1(op::ALPHA_ROUND_TRIP, a));
        cases.push(c1(op::LOG1P, -a));
    }
    let unit = |th: f32, ph: f32| Vec3::new(th.sin() * ph.cos(), th.sin() * ph.sin(), th.cos());
    let models: Vec<(u32, [f32; 4], [f32; 4])> = vec![
        (0, [0.1, 0.8, 0.5, 20.0], [0.0; 4]),
        (0, [0.1, 0.8, 0.5, 0.0], [0.0; 4]),
        (1, [0.1, 0.8, 0.5, 60.0], [0.0; 4]),
        (1, [0.1, 0.8, 0.5, 2000.0], [0.0; 4]),
        (2, [0.3, 0.7, 0.0, 0.0], [0.04, 0.5, 0.9, 0.0]),
        (2, [1e-3, 0.7, 0.0, 0.0], [0.04, 0.04, 0.04, 0.0]),
        (2, [1e3, 0.7, 0.0, 0.0], [0.9, 0.9, 0.9, 0.0]),
        (3, [10.0, 400.0, 0.8, 0.0], [0.3, 0.3, 0.3, 0.0]),
        (3, [0.0, 0.0, 0.8, 0.0], [0.3, 0.3, 0.3, 0.0]),
    ];
    // (l, v): general, mirror (n.h = 1), grazing (1.5707: just under pi/2 on
    // purpose), below the horizon, opposite.
    #[allow(clippy::approx_constant)]
    let dirs = [
        (unit(0.6, 0.3), unit(0.4, 2.5)),
        (unit(0.5, 0.0), unit(0.5, std::f32::consts::PI)),
        (Vec3::Z, Vec3::Z),
        (unit(1.5707, 0.2), unit(0.3, 1.0)),
        (unit(0.3, 1.0), unit(1.5707, 4.0)),
        (Vec3::new(1.0, 0.0, 1e-7).normalize(), Vec3::Z),
        (unit(2.0, 0.0), unit(0.2, 0.0)),
        (Vec3::X, -Vec3::X),
    ];
    for &(model, p, s) in &models {
        for &(l, v) in &dirs {
            cases.push(ConformanceCase {
                op: op::BRDF,
                model,
                a: p,
                b: s,
                c: l.extend(0.0).to_array(),
                d: v.extend(0.0).to_array(),
                ..Default::default()
            });
        }
    }
    for (nh, m, nv, nl, vh) in [
        (1.0f32, 0.3f32, 0.5f32, 0.7f32, 0.9f32),
        (0.0, 0.3, 0.2, 0.2, 0.0),
        (0.7, 1e-3, 1.0, 1.0, 1e-13),
        (0.99, 1e3, 0.1, 0.9, 0.5),
    ] {
        cases.push(ConformanceCase {
            op: op::TERMS,
            a: [nh, m, nv, nl],
            b: [vh, 0.3, 0.4, 10.0],
            c: [400.0, 0.0, 0.0, 0.0],
            d: [0.04, 0.5, 1.0, vh],
            ..Default::default()
        });
    }
    // h = n exactly (h.t = h.b = 0): the mean exponent; n.h = 0 and v.h = 0 guards.
    cases.push(ConformanceCase {
        op: op::TERMS,
        a: [0.0, 0.3, 0.0, 0.0],
        b: [0.0, 0.0, 0.0, 10.0],
        c: [400.0; 4],
        ..Default::default()
    });
    for n in [
        Vec3::Z,
        -Vec3::Z,
        Vec3::X,
        Vec3::new(1.0, 2.0, -3.0).normalize(),
        Vec3::new(0.0, 0.0, -0.0),
    ] {
        let w = Vec3::new(0.2, 0.3, 0.5);
        cases.push(ConformanceCase {
            op: op::FRAMES,
            a: n.extend(0.0).to_array(),
            b: w.extend(0.0).to_array(),
            c: n.extend(0.0).to_array(),
            ..Default::default()
        });
    }
    let out = conformance::run(g, &cases).expect("conformance kernel runs");
    // Bounds: ULP for the opacity functions (series and exp paths), relative
    // for BRDFs, whose pow/exp with large exponents amplify the GPU's
    // few-ULP log2/exp2 errors (the exponent times 2^-22 or so). Measured
    // on lavapipe: at most 2 ULP (opacity), relative 1.7e-5 (specular),
    // 2.8e-8 (terms), exactly 0 (diffuse, Fresnel, frames).
    let mut worst_ulp = 0u32;
    let mut worst_rel = 0f32;
    // GPUs may flush subnormal results to zero (Vulkan allows it; lavapipe
    // does): a difference below f32::MIN_POSITIVE counts as equal.
    let check_ulp = |what: String, got: f32, want: f32, bound: u32, worst: &mut u32| {
        // Two NaN with the same bits would be 0 ULP apart: none is allowed.
        assert!(
            !got.is_nan() && !want.is_nan(),
            "{what}: GPU {got}, CPU {want}"
        );
        let u = if (got - want).abs() < f32::MIN_POSITIVE {
            0
        } else {
            ulp_diff(got, want)
        };
        *worst = (*worst).max(u);
        assert!(
            u <= bound,
            "{what}: GPU {got:e}, CPU {want:e}, {u} ULP > {bound}"
        );
    };
    let check_rel = |what: String, got: [f32; 3], want: [f32; 3], rel: f32, worst: &mut f32| {
        for k in 0..3 {
            let (g, w) = (got[k], want[k]);
            assert!(g.is_finite() && g >= 0.0, "{what}: GPU {g}");
            let e = (g - w).abs() / w.abs().max(1e-6);
            *worst = worst.max(e);
            assert!(
                e <= rel,
                "{what}[{k}]: GPU {g:e}, CPU {w:e}, relative {e:e} > {rel:e}"
            );
        }
    };
    for (c, (r0, r1)) in cases.iter().zip(&out) {
        let x = c.a[0];
        match c.op {
            op::EXPM1 => check_ulp(format!("expm1({x})"), r0[0], x.exp_m1(), 4, &mut worst_ulp),
            op::EXACT_OPACITY => check_ulp(
                format!("exact_opacity({x})"),
                r0[0],
                opacity::exact_opacity(x),
                4,
                &mut worst_ulp,
            ),
            op::LINEAR_OPACITY => check_ulp(
                format!("linear_opacity({x})"),
                r0[0],
                opacity::linear_opacity(x),
                0,
                &mut worst_ulp,
            ),
            op::TRANSMITTANCE => check_ulp(
                format!("transmittance({x})"),
                r0[0],
                opacity::transmittance(x),
                4,
                &mut worst_ulp,
            ),
            op::ALPHA_ROUND_TRIP => {
                let want = opacity::exact_opacity(opacity::alpha_optical_depth(x));
                check_ulp(
                    format!("opacity(depth({x}))"),
                    r0[0],
                    want,
                    8,
                    &mut worst_ulp,
                )
            }
            op::LOG1P => check_ulp(format!("log1p({x})"), r0[0], x.ln_1p(), 4, &mut worst_ulp),
            op::BRDF => {
                let (p, s) = (c.a, Vec3::new(c.b[0], c.b[1], c.b[2]));
                let m = match c.model {
                    0 => Illumination::Phong {
                        ka: p[0],
                        kd: p[1],
                        ks: p[2],
                        shininess: p[3],
                    },
                    1 => Illumination::BlinnPhong {
                        ka: p[0],
                        kd: p[1],
                        ks: p[2],
                        shininess: p[3],
                    },
                    2 => Illumination::CookTorrance {
                        roughness: p[0],
                        kd: p[1],
                        f0: s,
                    },
                    _ => Illumination::AshikhminShirley {
                        nu: p[0],
                        nv: p[1],
                        rd: p[2],
                        rs: s,
                    },
                };
                let (l, v) = (
                    Vec3::new(c.c[0], c.c[1], c.c[2]),
                    Vec3::new(c.d[0], c.d[1], c.d[2]),
                );
                let f = illumination::brdf(&m, Vec3::Z, Vec3::X, Vec3::Y, l, v);
                // Diffuse: products and sums only, a few ulps (1e-5 is ~80);
                // measured 0 on lavapipe.
                check_rel(
                    format!("{} {l} {v} diffuse", m.name()),
                    [r0[0], r0[1], r0[2]],
                    f.diffuse.to_array(),
                    1e-5,
                    &mut worst_rel,
                );
                check_rel(
                    format!("{} {l} {v} specular", m.name()),
                    [r1[0], r1[1], r1[2]],
                    f.specular.to_array(),
                    // pow with shininess up to 2000 times lavapipe's log2
                    // error near 1: measured 1.7e-5 relative; 1e-4 is a
                    // margin of 6 (was 1e-3). A GPU whose log2 is off by
                    // 3 ulp (Vulkan's allowance) could need 2000 * 3 *
                    // 2^-23 = 7e-4: raise it there, naming the GPU.
                    1e-4,
                    &mut worst_rel,
                );
            }
            op::TERMS => {
                let b = illumination::beckmann(c.a[0], c.a[1]);
                let ga = illumination::geometric_attenuation(c.a[0], c.a[2], c.a[3], c.b[0]);
                let ae = illumination::ashikhmin_exponent(c.b[1], c.b[2], c.b[3], c.c[0]);
                let fr = illumination::fresnel_schlick(Vec3::new(c.d[0], c.d[1], c.d[2]), c.d[3]);
                check_rel(
                    format!("terms {c:?}"),
                    [r0[0], r0[1], r0[2]],
                    [b, ga, ae],
                    // exp and pow of moderate arguments: a few ulps
                    // relative. Measured 2.8e-8 on lavapipe; 1e-6 (8 ulps)
                    // is a margin of 35 (was 1e-5).
                    1e-6,
                    &mut worst_rel,
                );
                check_rel(
                    format!("fresnel {c:?}"),
                    [r1[0], r1[1], r1[2]],
                    fr.to_array(),
                    // (1 - c)^5 by multiplication: a few ulps (1e-6 is 8);
                    // measured 0 on lavapipe.
                    1e-6,
                    &mut worst_rel,
                );
            }
            op::FRAMES => {
                let n = Vec3::new(c.a[0], c.a[1], c.a[2]);
                let t = interpolate::orthonormal_tangent(n);
                let w = Vec3::new(c.b[0], c.b[1], c.b[2]);
                let pn = interpolate::phong_normal(w, Vec3::X, Vec3::Y, n, Vec3::Z);
                // Unit vectors from a cross product and a normalisation:
                // a few ulps of 1 (1e-6 is 8); measured 0 on lavapipe.
                for k in 0..3 {
                    assert!(
                        (r0[k] - t[k]).abs() <= 1e-6,
                        "orthonormal_tangent({n}): GPU {r0:?}, CPU {t}"
                    );
                    assert!(
                        (r1[k] - pn[k]).abs() <= 1e-6,
                        "phong_normal({n}): GPU {r1:?}, CPU {pn}"
                    );
                }
            }
            _ => unreachable!(),
        }
    }
    println!("conformance: {} cases, worst {worst_ulp} ULP (opacity), worst relative {worst_rel:.2e} (BRDF terms)", cases.len());
}

/// The A-buffer's per-pixel sort (`sort_keys` in `shaders/abuffer.wgsl`)
/// orders keys by depth, then primitive id, as the CPU does. No render on
/// lavapipe can show the tie-break (its fragments of equal depth arrive in
/// primitive order, already sorted), so the kernel sorts hand-made lists:
/// equal depths in descending primitive order, alone and interleaved with
/// other depths, short (insertion sort, up to 16 keys) and long (heap sort).
#[test]
fn abuffer_sort_breaks_depth_ties_by_primitive_id() {
    let Some(g) = gpu() else { return };
    let half = 0.5f32.to_bits();
    for n in [2u32, 5, 16, 17, 40] {
        let tied: Vec<[u32; 2]> = (0..n).map(|i| [half, n - 1 - i]).collect();
        // Three depths (0.5 and the floats on either side), each group's
        // ids descending, the groups interleaved.
        let mixed: Vec<[u32; 2]> = (0..n).map(|i| [half + 1 - i % 3, n - 1 - i]).collect();
        for keys in [tied, mixed] {
            let mut want = keys.clone();
            want.sort_unstable(); // (depth bits, primitive id), lexicographic
            let got = conformance::sort_keys(g, &keys).unwrap();
            assert_eq!(got, want, "{n} keys {keys:?}");
        }
    }
}

// ---- frames and caching ----

/// A renderer compiles a shader variant once: a fresh renderer's second
/// frame of the same scene finds the first frame's pipelines in its cache
/// (one variant compiled, not two) and draws the same image (the GPU back
/// end is deterministic); with timestamp queries, the frame is timed.
#[test]
fn second_frame_reuses_pipelines_and_reports_timing() {
    if gpu().is_none() {
        return;
    }
    // A renderer of its own: the shared one's cache holds other tests' variants.
    let g = GpuRenderer::new().expect("an adapter exists (gpu() found one)");
    let scene = spheres_scene();
    let o = tweak(opts(Strategy::ABuffer, Backend::Gpu), |o| {
        o.width = 16;
        o.height = 16;
    });
    let a = g.render(&scene, &o).unwrap();
    assert_eq!(
        g.compiled_variants().len(),
        1,
        "the first frame compiles its variant"
    );
    let families = g.compiled_families(&GpuRenderer::shader_features(&scene));
    let b = g.render(&scene, &o).unwrap();
    assert_eq!(
        g.compiled_variants().len(),
        1,
        "the second frame compiled its variant again"
    );
    assert_eq!(
        g.compiled_families(&GpuRenderer::shader_features(&scene)),
        families
    );
    assert_eq!(a.pixels, b.pixels, "the GPU back end is deterministic");
    println!(
        "wall {:.1} ms, gpu {:?} ms",
        b.timing.wall_ms, b.timing.gpu_ms
    );
    if g.adapter().timestamp_query {
        assert!(b.timing.gpu_ms.is_some_and(|t| t > 0.0));
    }
}

/// A renderer compiles only the pipelines of the strategies it draws:
/// the opaque pass and WBOIT's for a `wboit` frame, then MLAB's and the
/// A-buffer's (whose lists it replays) for an `mlab` frame; the peeling
/// passes never.
#[test]
fn pipelines_compile_per_strategy_on_first_use() {
    if gpu().is_none() {
        return;
    }
    let g = GpuRenderer::new().expect("an adapter exists (gpu() found one)");
    let scene = spheres_scene();
    let features = GpuRenderer::shader_features(&scene);
    assert!(g.compiled_families(&features).is_empty());
    let small = |s| {
        tweak(opts(s, Backend::Gpu), |o| {
            o.width = 16;
            o.height = 16;
        })
    };
    g.render(
        &scene,
        &small(Strategy::Wboit {
            weight: oit::strategy::WboitWeight::Eq7,
            // Rgba16Float blends everywhere; fp32 needs FLOAT32_BLENDABLE.
            fp16: true,
        }),
    )
    .unwrap();
    assert_eq!(g.compiled_families(&features), ["opaque", "wboit"]);
    g.render(&scene, &small(Strategy::Mlab { k: 2 })).unwrap();
    assert_eq!(
        g.compiled_families(&features),
        ["opaque", "abuffer", "mlab", "wboit"]
    );
}

// ---- presets and glTF files (from main) ----

#[test]
fn strategies_agree_on_every_preset() {
    if gpu().is_none() {
        return;
    }
    for (spec, scene) in presets() {
        case(
            &format!("preset {spec}"),
            &scene,
            &opts(Strategy::ABuffer, Backend::Gpu),
        );
    }
}

#[test]
fn abuffer_on_deep_preset() {
    if gpu().is_none() {
        return;
    }
    let scene = oit::scene::presets::build("deep").unwrap();
    // 4096 full-screen layers: 24x24 keeps lavapipe's part near 20 s (each
    // fragment costs about 9 us there: 7.4 s for 48 layers at 128x128),
    // and every pixel still sorts and composites a 4096-long list.
    let o = tweak(opts(Strategy::ABuffer, Backend::Gpu), |o| {
        o.width = 24;
        o.height = 24;
    });
    let cpu = cpu_full(&scene, &o);
    let g = render(&scene, &o);
    assert_close("preset deep (4096 layers) abuffer", &cpu, &g);
    assert_eq!(cpu.stats.fragments, g.stats.fragments);
}

/// Both shared glTF files, every strategy. AlphaBlendModeTest was the one
/// that missed the tolerance (RMSE 8.1e-3 before mipmapping, 6.5e-3 after,
/// from one coverage tie at (95, 90) on an edge whose far vertex is off
/// screen) until the CPU clipped at the view volume as lavapipe does; the
/// fragment counts `case` compares show both back ends now cover the same
/// pixels.
#[test]
fn strategies_agree_on_gltf_files() {
    if gpu().is_none() {
        return;
    }
    let dir = std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("scenes");
    let mut duck = oit::scene::gltf::load(&dir.join("Duck.glb")).unwrap();
    duck.force_alpha(0.5).unwrap();
    case("Duck.glb", &duck, &opts(Strategy::ABuffer, Backend::Gpu));
    let alpha = oit::scene::gltf::load(&dir.join("AlphaBlendModeTest.glb")).unwrap();
    case(
        "AlphaBlendModeTest.glb",
        &alpha,
        &opts(Strategy::ABuffer, Backend::Gpu),
    );
}

/// The level of detail from the analytic uv derivatives is the same on both
/// back ends and is `log2` of the footprint.
#[test]
fn mip_level_follows_the_footprint_on_both_back_ends() {
    let Some(g) = gpu() else { return };
    for k in [0.5f32, 2.0, 3.0, 40.0, 1000.0] {
        let scene = lod_probe(k);
        let o = tweak(opts(Strategy::ABuffer, Backend::Gpu), |o| {
            o.width = 64;
            o.height = 64;
        });
        let f = g.render(&scene, &o).unwrap();
        let c = render(&scene, &tweak(o.clone(), |o| o.backend = Backend::Cpu));
        let lod = k.log2().clamp(0.0, 6.0);
        for (i, p) in f.pixels.iter().enumerate() {
            // f32 cross products, FMA contraction and the GPU's log2 (a few
            // ulps): ~1e-6 in lod; 1e-5 is a margin of 10 over that (was
            // 1e-4). Measured: exactly 0 on lavapipe, every k.
            assert!(
                (p[0] * 8.0 - lod).abs() <= 1e-5,
                "k = {k}, pixel {i}: GPU lod {}, expected {lod}",
                p[0] * 8.0
            );
        }
        assert_close(&format!("lod probe k = {k}"), &c, &f);
    }
}

/// A finely checkered floor receding to the horizon under a translucent,
/// alpha-checkered wall seen at a slant: the level of detail varies across
/// the image, and trilinear filtering must agree where it does.
#[test]
fn strategies_agree_on_a_minified_floor() {
    let floor = Mesh {
        // 8 repeats of 64 texels over 40 units: magnified near the camera
        // (about 0.2 texels per pixel), minified to the 1x1 level far off.
        uvs: Some(vec![
            Vec2::new(0.0, 8.0),
            Vec2::new(8.0, 8.0),
            Vec2::new(8.0, 0.0),
            Vec2::new(0.0, 0.0),
        ]),
        ..quad(
            "floor",
            Vec3::new(0.0, -1.0, -20.0),
            Vec3::X * 20.0,
            Vec3::new(0.0, 0.0, -20.0),
            0,
        )
    };
    let mut wall = quad(
        "wall",
        Vec3::new(0.3, 0.2, -3.0),
        Vec3::new(1.2, 0.0, -0.9),
        Vec3::Y,
        1,
    );
    wall.uvs = wall
        .uvs
        .map(|u| u.into_iter().map(|uv| uv * 12.0).collect());
    let scene = Scene {
        name: "minified floor".into(),
        meshes: vec![floor, wall],
        materials: vec![
            mat("floor", Vec4::ONE, |m| m.base_color_texture = Some(0)),
            mat("wall", Vec4::new(1.0, 1.0, 1.0, 0.7), |m| {
                m.base_color_texture = Some(1);
                m.double_sided = true;
            }),
        ],
        textures: vec![
            checker("fine", 64, Wrap::Repeat, false),
            checker("alpha", 32, Wrap::MirroredRepeat, true),
        ],
        lights: Vec::new(),
        camera: Some(Camera {
            eye: Vec3::new(0.0, 0.5, 1.0),
            target: Vec3::new(0.0, -0.5, -10.0),
            up: Vec3::Y,
            yfov: 1.0,
            znear: 0.1,
            zfar: 100.0,
        }),
    };
    case(
        "minified floor",
        &scene,
        &opts(Strategy::ABuffer, Backend::Gpu),
    );
}

/// Timings for the report: `cargo test --release --test gpu timing -- --ignored --nocapture`.
/// Ignored: 1024x1024 on lavapipe takes minutes. It prints the timings and
/// holds each frame to the CPU's within [`assert_close`]'s bound.
#[test]
#[ignore]
fn timing_spheres_1024() {
    let Some(g) = gpu() else { return };
    let scene = oit::scene::presets::build("spheres").unwrap();
    for s in STRATEGIES {
        let o = tweak(opts(s, Backend::Gpu), |o| {
            o.width = 1024;
            o.height = 1024;
        });
        let _warm = g.render(&scene, &o).unwrap();
        let f = g.render(&scene, &o).unwrap();
        let c = cpu_full(&scene, &o);
        let d = diff(&c, &f);
        println!(
            "spheres 1024x1024 {s}: GPU wall {:.0} ms, GPU timestamps {:.0} ms; CPU wall {:.0} ms; RMSE {:.2e}, {} px > 1/255",
            f.timing.wall_ms,
            f.timing.gpu_ms.unwrap_or(f64::NAN),
            c.timing.wall_ms,
            d.rmse,
            d.bad_pixels
        );
        // The timings are the report's; the frames they time must still be
        // right (the file's agreement bound), and timed.
        assert_close(&format!("spheres 1024x1024 {s}"), &c, &f);
        assert!(f.timing.wall_ms > 0.0 && c.timing.wall_ms > 0.0);
    }
}
