//! Scene builders and back-end helpers shared by the integration tests: a
//! test written once over the back end (`on_both_backends!`,
//! `prop_on_both_backends!`) skips its GPU instance with a printed reason
//! when no adapter exists, unless `OIT_REQUIRE_GPU=1`.
#![allow(dead_code)]

use glam::{Vec2, Vec3};
use oit::scene::{AlphaMode, Camera, Material, Mesh, Scene, ShadingMode};
use oit::{Backend, Frame, RenderOptions, Strategy as Composite};
use proptest::prelude::*;

#[cfg(feature = "gpu")]
pub mod gpu;

/// A camera at the origin looking down -Z with a 90 degree field of view:
/// a square at depth d of half-size d fills a square viewport exactly.
pub fn camera() -> Camera {
    Camera {
        eye: Vec3::ZERO,
        target: -Vec3::Z,
        up: Vec3::Y,
        yfov: std::f32::consts::FRAC_PI_2,
        znear: 0.1,
        zfar: 100.0,
    }
}

/// An unlit translucent material of colour `c` and alpha `a`.
pub fn unlit(c: Vec3, a: f32) -> Material {
    Material {
        base_color: c.extend(a),
        unlit: true,
        alpha_mode: AlphaMode::Blend,
        double_sided: true,
        shading: ShadingMode::Flat,
        ..Material::default()
    }
}

/// One mesh of triangles, each with its own material, appended to `scene`.
pub fn push_triangle(scene: &mut Scene, p: [Vec3; 3], material: Material) {
    scene.materials.push(material);
    let n = (p[1] - p[0]).cross(p[2] - p[0]).normalize_or_zero();
    scene.meshes.push(Mesh {
        name: format!("triangle {}", scene.meshes.len()),
        positions: p.to_vec(),
        normals: vec![n; 3],
        uvs: Some(vec![Vec2::ZERO; 3]),
        indices: vec![[0, 1, 2]],
        material: scene.materials.len() - 1,
        ..Mesh::default()
    });
}

/// A quad at depth `z` (negative) of half-size `h`, centred on the view axis.
pub fn push_quad(scene: &mut Scene, z: f32, h: f32, material: Material) {
    scene.materials.push(material);
    let positions = vec![
        Vec3::new(-h, -h, z),
        Vec3::new(h, -h, z),
        Vec3::new(h, h, z),
        Vec3::new(-h, h, z),
    ];
    scene.meshes.push(Mesh {
        name: format!("quad {}", scene.meshes.len()),
        positions,
        normals: vec![Vec3::Z; 4],
        indices: vec![[0, 1, 2], [0, 2, 3]],
        material: scene.materials.len() - 1,
        ..Mesh::default()
    });
}

/// Options for a small test render.
pub fn opts(strategy: Composite, w: u32, h: u32) -> RenderOptions {
    RenderOptions {
        strategy,
        width: w,
        height: h,
        background: [0.0, 0.0, 0.0, 0.0],
        ..RenderOptions::default()
    }
}

/// Largest absolute difference between two frames; a NaN on either side
/// counts as an infinite difference (`f32::max` alone would drop it, and
/// two NaN would compare as equal).
pub fn max_diff(a: &Frame, b: &Frame) -> f32 {
    assert_eq!((a.width, a.height), (b.width, b.height), "frame sizes");
    a.pixels
        .iter()
        .flatten()
        .zip(b.pixels.iter().flatten())
        .map(|(x, y)| nan_is_infinite((x - y).abs()))
        .fold(0.0, f32::max)
}

/// `d`, or `+inf` where `d` is NaN: for maxima of differences.
pub fn nan_is_infinite(d: f32) -> f32 {
    if d.is_nan() {
        f32::INFINITY
    } else {
        d
    }
}

/// Whether tests on `backend` can run here. The CPU always can; the GPU
/// when an adapter exists. Without one the GPU test prints why and
/// passes as a skip, unless `OIT_REQUIRE_GPU=1` (CI, where lavapipe is
/// installed), which turns the skip into a failure.
pub fn backend_ready(backend: Backend) -> bool {
    match backend {
        Backend::Cpu => true,
        _ => gpu_ready(),
    }
}

fn gpu_ready() -> bool {
    // Asked once per test binary, so the skip reason prints once.
    static WHY: std::sync::OnceLock<Option<String>> = std::sync::OnceLock::new();
    let why = WHY.get_or_init(|| {
        let why = gpu_missing_reason();
        if let Some(why) = &why {
            // Straight to stderr: libtest captures `eprintln!` of passing
            // tests, and a skip must be seen.
            use std::io::Write;
            let _ = writeln!(std::io::stderr(), "skipping GPU tests: {why}");
        }
        why
    });
    if let Some(why) = why {
        if std::env::var("OIT_REQUIRE_GPU").is_ok_and(|v| v == "1") {
            panic!("OIT_REQUIRE_GPU=1 but {why}");
        }
    }
    why.is_none()
}

#[cfg(feature = "gpu")]
fn gpu_missing_reason() -> Option<String> {
    oit::shared_gpu().err().map(|e| e.to_string())
}

#[cfg(not(feature = "gpu"))]
fn gpu_missing_reason() -> Option<String> {
    Some("built without the `gpu` feature".into())
}

/// Renders `scene` with `o` on `backend`, panicking with the back end and
/// strategy on an error (the tests render only valid scenes).
pub fn render_on(backend: Backend, scene: &Scene, o: &RenderOptions) -> Frame {
    let o = RenderOptions {
        backend,
        ..o.clone()
    };
    oit::render(scene, &o).unwrap_or_else(|e| panic!("{} {}: {e}", backend.name(), o.strategy))
}

/// Instantiates each `fn case(backend: Backend)` named as two tests,
/// `cpu::case` and `gpu::case` (vello's `property.rs` pattern); the GPU
/// one skips as [`backend_ready`] says.
#[macro_export]
macro_rules! on_both_backends {
    ($($case:ident),+ $(,)?) => {
        mod cpu {
            $(#[test]
            fn $case() {
                super::$case(oit::Backend::Cpu)
            })+
        }
        mod gpu {
            $(#[test]
            fn $case() {
                if $crate::common::backend_ready(oit::Backend::Gpu) {
                    super::$case(oit::Backend::Gpu)
                }
            })+
        }
    };
}

/// A generated triangle: corners in view space in front of the camera,
/// colour and alpha.
#[derive(Clone, Debug)]
pub struct GenTri {
    pub p: [Vec3; 3],
    pub color: Vec3,
    pub alpha: f32,
}

fn corner() -> impl Strategy<Value = Vec3> {
    (-1.2f32..1.2, -1.2f32..1.2, -3.0f32..-1.0).prop_map(|(x, y, z)| Vec3::new(x, y, z))
}

fn color() -> impl Strategy<Value = Vec3> {
    (0.0f32..1.0, 0.0f32..1.0, 0.0f32..1.0).prop_map(|(r, g, b)| Vec3::new(r, g, b))
}

fn non_degenerate(p: &[Vec3; 3]) -> bool {
    (p[1] - p[0]).cross(p[2] - p[0]).length() > 1e-3
}

/// A triangle soup with coplanar (shared plane z = -2) and duplicated
/// triangles mixed in.
pub fn soup(max: usize) -> impl Strategy<Value = Vec<GenTri>> {
    let tri = (
        proptest::array::uniform3(corner()),
        color(),
        0.05f32..1.0,
        0u8..4,
    )
        .prop_map(|(mut p, color, alpha, kind)| {
            if kind == 0 {
                // Coplanar with every other kind-0 triangle.
                for v in &mut p {
                    v.z = -2.0;
                }
            }
            GenTri { p, color, alpha }
        })
        .prop_filter("non-degenerate", |t| non_degenerate(&t.p));
    proptest::collection::vec(tri, 1..max).prop_flat_map(|tris| {
        let n = tris.len();
        (Just(tris), proptest::collection::vec((0..n, color()), 0..3)).prop_map(
            |(mut tris, dups)| {
                for (i, c) in dups {
                    let mut d = tris[i].clone();
                    d.color = c;
                    tris.push(d);
                }
                tris
            },
        )
    })
}

/// Builds the scene of a soup, one mesh per triangle.
pub fn soup_scene(tris: &[GenTri]) -> Scene {
    let mut s = Scene {
        camera: Some(camera()),
        ..Scene::default()
    };
    for t in tris {
        push_triangle(&mut s, t.p, unlit(t.color, t.alpha));
    }
    s
}

/// A fronto-parallel quad filling a 64x64 viewport exactly (`camera()`, a
/// quad of half-size 1 at depth 1), its uv spanning `[0, k]` on both axes,
/// textured with a 64x64 probe whose mip level `j` holds the constant
/// `j / 8` in red (level 0 is 0): each pixel reads `8 * red = lod`, and the
/// footprint is `k` texels per pixel, so `lod = log2(k)` for `k >= 1`, 0
/// below (magnified), clamped to the coarsest level (6). Used by
/// tests/shading.rs (CPU) and tests/gpu.rs (both back ends).
pub fn lod_probe(k: f32) -> Scene {
    use glam::Vec4;
    use oit::scene::{Texture, Wrap};
    let n = 64;
    let mut t = Texture::new(
        "lod probe",
        n,
        n,
        vec![Vec4::new(0.0, 0.0, 0.0, 1.0); (n * n) as usize],
        Wrap::Repeat,
        Wrap::Repeat,
    );
    for (j, l) in t.mips.iter_mut().enumerate() {
        l.texels
            .fill(Vec4::new((j + 1) as f32 / 8.0, 0.0, 0.0, 1.0));
    }
    let mut s = Scene {
        camera: Some(camera()),
        textures: vec![t],
        ..Scene::default()
    };
    push_quad(
        &mut s,
        -1.0,
        1.0,
        Material {
            unlit: true,
            base_color_texture: Some(0),
            ..Material::default()
        },
    );
    s.meshes[0].uvs = Some(vec![
        Vec2::new(0.0, k),
        Vec2::new(k, k),
        Vec2::new(k, 0.0),
        Vec2::ZERO,
    ]);
    s
}

/// [`on_both_backends!`] for property tests: each
/// `fn case(arg in strategy, ..)` names a function
/// `case(backend, arg, ..) -> Result<(), TestCaseError>`, run by proptest as
/// `cpu::case` with `$cpu` cases and `gpu::case` with `$gpu` cases (fewer
/// where lavapipe is slow; the skip is decided before any case runs).
#[macro_export]
macro_rules! prop_on_both_backends {
    (cases($cpu:expr, $gpu:expr); $(fn $case:ident($($arg:ident in $strategy:expr),+ $(,)?);)+) => {
        mod cpu {
            use super::*;
            proptest::proptest! {
                #![proptest_config(proptest::prelude::ProptestConfig::with_cases($cpu))]
                $(#[test]
                fn $case($($arg in $strategy),+) {
                    super::$case(oit::Backend::Cpu, $($arg),+)?;
                })+
            }
        }
        mod gpu {
            use super::*;
            $(#[test]
            fn $case() {
                if !$crate::common::backend_ready(oit::Backend::Gpu) {
                    return;
                }
                proptest::proptest!(
                    proptest::prelude::ProptestConfig::with_cases($gpu),
                    |($($arg in $strategy),+)| {
                        super::$case(oit::Backend::Gpu, $($arg),+)?;
                    }
                );
            })+
        }
    };
}
