//! Inputs the fuzz targets (`fuzz/`) found crashing, inlined, so that each
//! stays fixed without cargo-fuzz. Each test names the target, the finding
//! and the fix.

use glam::{Vec3, Vec4};
use oit::scene::{AlphaMode, Camera, Illumination, Light, Material, Mesh, Scene, ShadingMode};
use oit::{render, Backend, Error, OpacityModel, RenderOptions, Strategy};

/// What `scene_render` asserts: every strategy and opacity model renders
/// without a panic and without an invalid value, and peeling until done
/// equals the A-buffer bit for bit. `refused` are the strategies that must
/// refuse the scene (the z-buffer, where translucent fragments are in
/// view), with an error naming the reason `why`; every other render must
/// succeed (an `Err` there fails: a refusal is never accepted silently).
fn check_every_strategy(scene: &Scene, refused: &[Strategy], why: &str) {
    scene.validate().expect("the fuzzed scene is valid");
    for opacity in OpacityModel::ALL {
        let mut frames = Vec::new();
        for strategy in Strategy::EVERY_KIND {
            let opts = RenderOptions {
                width: 8,
                height: 8,
                strategy,
                opacity,
                threads: Some(1),
                ..RenderOptions::default()
            };
            match render(scene, &opts) {
                Ok(f) => {
                    assert!(
                        !refused.contains(&strategy),
                        "{strategy} / {opacity:?} rendered"
                    );
                    assert_eq!(f.count_invalid(), 0, "{strategy} / {opacity:?}");
                    frames.push((strategy, f));
                }
                Err(e) => {
                    let e = e.to_string();
                    assert!(
                        refused.contains(&strategy) && e.contains(why),
                        "{strategy} / {opacity:?}: {e}"
                    );
                }
            }
        }
        if refused.contains(&Strategy::ABuffer) {
            continue;
        }
        let get = |s: Strategy| frames.iter().find(|(k, _)| *k == s).map(|(_, f)| f);
        let (a, p) = (
            get(Strategy::ABuffer).expect("the A-buffer renders"),
            get(Strategy::Peel { max_layers: None }).expect("peel renders"),
        );
        let bits = |f: &oit::Frame| -> Vec<u32> {
            f.pixels.iter().flatten().map(|v| v.to_bits()).collect()
        };
        assert_eq!(bits(a), bits(p), "{opacity:?}");
    }
}

/// `scene_render`, crash-1a96d355: a camera with `znear = 2.4e-38` and a
/// vertex at the eye. Clipping against the near plane made a vertex whose
/// `w` rounded to a subnormal, `1 / w` overflowed to infinity, and the
/// snapped coordinate (`i64::MAX`) overflowed the edge function
/// (`cpu/raster.rs`, "attempt to subtract with overflow"). Fixed in
/// `cpu/setup.rs`: NDC is clamped, and a triangle whose clipped `w` rounds
/// to zero or below is refused with an error naming it (never dropped
/// silently).
///
/// Since the CPU clips at the view volume in Mesa's plane order (x and y
/// before near), the side planes cut off everything behind the eye first
/// and this input's near-clipped vertices get a normal `w`: the triangle is
/// drawn, and covers nothing, as it must: its plane passes through the eye,
/// so it is seen edge-on. (200,000 random triangles through or near the eye
/// with this near plane found no unplaceable vertex either; the refusal
/// stays for overflow, `overflowing_clip_coordinates_are_refused`.)
///
/// The panic needs overflow checks, which `--release` turns off (without
/// the fix the render then passes: the wrapped edge function happens to
/// reject the triangle); the fuzz build has them, and replays the input
/// (`fuzz/`: `cargo fuzz run scene_render -s none <artifact>`). So the
/// render keeps the invariants (no panic, no invalid value, peel equal to
/// the A-buffer), and [`the_fix_holds_without_overflow_checks`] checks the
/// fix itself, which fails without it under `--release` too.
#[test]
fn vertex_at_the_eye_with_a_tiny_near_plane() {
    let scene = Scene {
        name: "fuzz".into(),
        meshes: vec![Mesh {
            name: "fuzz mesh 0".into(),
            positions: vec![
                Vec3::new(0.0625, 0.0625, 0.0625),
                Vec3::new(0.0625, 30.11621, 31.62207),
                Vec3::new(-30.621094, -29.115234, -26.609375),
            ],
            normals: vec![Vec3::new(0.08882506, -0.7213101, 0.6868929); 3],
            indices: vec![[1, 2, 0]],
            material: 0,
            ..Mesh::default()
        }],
        materials: vec![Material {
            name: "fuzz material 0".into(),
            base_color: Vec4::splat(0.0625),
            emissive: Vec3::splat(0.0625),
            illumination: Illumination::BlinnPhong {
                ka: 5.3125,
                kd: 5.3125,
                ks: 0.0625,
                shininess: 3.6183906e-38,
            },
            shading: ShadingMode::Flat,
            alpha_mode: AlphaMode::Opaque,
            absorption: Vec3::splat(0.0625),
            thickness: 0.0625,
            double_sided: true,
            unlit: true,
            ..Material::default()
        }],
        lights: vec![Light::Directional {
            direction: Vec3::new(0.5, 0.14550781, 0.0),
            irradiance: Vec3::ZERO,
        }],
        camera: Some(Camera {
            eye: Vec3::splat(0.0625),
            target: Vec3::splat(5.3125),
            up: Vec3::new(5.3125, 29.083008, 28.367188),
            yfov: 0.3701172,
            znear: 2.369447e-38,
            zfar: 0.0625,
        }),
        ..Scene::default()
    };
    check_every_strategy(&scene, &[], "");
    let f = render(
        &scene,
        &RenderOptions {
            width: 8,
            height: 8,
            ..RenderOptions::default()
        },
    )
    .unwrap();
    assert_eq!(
        f.stats.opaque_fragments, 0,
        "an edge-on triangle covers nothing"
    );
    // The same view with the material translucent goes through every
    // compositor, not only the opaque pass.
    let mut translucent = scene.clone();
    translucent.materials[0].alpha_mode = AlphaMode::Blend;
    check_every_strategy(&translucent, &[], "");
}

/// The fix of crash-1a96d355, checked where it acts rather than through
/// an overflow only a debug build sees: a vertex whose `w` is subnormal
/// (1e-39: `1 / w` is infinite in f32) makes its triangle unplaceable
/// (`clip_triangle` answers `Err(w)`, which the render turns into the
/// error), and a window coordinate from such a `w` is clamped to
/// `NDC_BOUND`, finite, so the snapped fixed-point vertex and the edge
/// functions over it stay far inside i64 (the area equals its i128 value,
/// whose reciprocal the screen triangle keeps).
#[test]
fn the_fix_holds_without_overflow_checks() {
    use oit::cpu::raster::{snap, ScreenTri};
    use oit::vertex::clip::{clip_triangle, window_xy, NDC_BOUND};
    let tiny = 1e-39f32;
    assert!(tiny > 0.0 && !(1.0 / tiny).is_finite());
    let clip = [
        Vec4::new(0.0, 0.0, 0.0, tiny),
        Vec4::new(1.0, 0.0, 0.5, 1.0),
        Vec4::new(0.0, 1.0, 0.5, 1.0),
    ];
    assert_eq!(clip_triangle(clip).err(), Some(tiny));
    let (x, y, _) = window_xy(Vec4::new(1.0, -1.0, 0.0, tiny), 8, 8, true);
    assert_eq!((x, y), (4.0 + 4.0 * NDC_BOUND, 4.0 + 4.0 * NDC_BOUND));
    let (sx, sy) = (
        [snap(x), snap(-4.0), snap(x)],
        [snap(y), snap(y), snap(-4.0)],
    );
    let (t, _, _) = ScreenTri::new(sx, sy, 8, 8).expect("covers the viewport");
    let wide = |i: usize| (sx[i] as i128, sy[i] as i128);
    let ((ax, ay), (bx, by), (cx, cy)) = (wide(0), wide(1), wide(2));
    let area = ((cx - ax) * (by - ay) - (cy - ay) * (bx - ax)).abs();
    assert_eq!(t.inv_area, 1.0 / area as f64);
}

/// A triangle whose clip-space coordinates overflow f32 (vertices at
/// 3e38, finite and so valid) cannot be placed: the render is refused with
/// an error naming the triangle and the overflow, never drawn from NaN
/// window coordinates nor dropped silently; the GPU back end refuses it
/// with the same error (lavapipe's clipper would discard it silently).
#[test]
fn overflowing_clip_coordinates_are_refused() {
    let scene = Scene {
        name: "overflow".into(),
        meshes: vec![Mesh {
            name: "huge".into(),
            positions: vec![
                Vec3::new(3e38, 0.0, -3e38),
                Vec3::new(-3e38, 1.0, -3e38),
                Vec3::new(0.0, 3e38, -1.0),
            ],
            normals: vec![Vec3::Z; 3],
            indices: vec![[0, 1, 2]],
            material: 0,
            ..Mesh::default()
        }],
        materials: vec![Material {
            name: "white".into(),
            base_color: Vec4::ONE,
            unlit: true,
            double_sided: true,
            ..Material::default()
        }],
        camera: far_camera(),
        ..Scene::default()
    };
    scene.validate().expect("finite coordinates are valid");
    // The CPU's own set-up refuses it too, not only the pipeline's check
    // before it (which a caller of `Prepared` does not pass through).
    let prep = oit::cpu::setup::Prepared::new(&scene, 8, 8, None);
    assert_eq!(prep.unplaceable.len(), 1);
    let e = prep.check_placeable().unwrap_err().to_string();
    assert!(
        e.contains("triangle 0 (primitive 0)") && e.contains("overflow f32"),
        "{e}"
    );
    check_every_strategy(
        &scene,
        &Strategy::EVERY_KIND,
        "cannot be placed on screen in f32",
    );
    let opts = RenderOptions {
        width: 8,
        height: 8,
        ..RenderOptions::default()
    };
    let e = render(&scene, &opts).unwrap_err().to_string();
    assert!(
        e.contains("mesh 0 (\"huge\") triangle 0 (primitive 0)")
            && e.contains("cannot be placed on screen in f32")
            && e.contains("overflow f32"),
        "{e}"
    );
    let gpu = RenderOptions {
        backend: Backend::Gpu,
        ..opts
    };
    match render(&scene, &gpu) {
        Err(Error::GpuUnavailable(why))
            if std::env::var("OIT_REQUIRE_GPU").map_or(true, |v| v != "1") =>
        {
            eprintln!("skipping the GPU half: {why}")
        }
        r => assert_eq!(r.unwrap_err().to_string(), e, "the GPU refuses it alike"),
    }
}

/// Looking down -z with a far plane near f32's largest value.
fn far_camera() -> Option<Camera> {
    Some(Camera {
        eye: Vec3::ZERO,
        target: Vec3::new(0.0, 0.0, -1.0),
        up: Vec3::Y,
        yfov: 1.0,
        znear: 0.1,
        zfar: 3.4e38,
    })
}

/// The unplaceable triangle of a later mesh, after placeable ones: the
/// error counts its triangle within its own mesh and its primitive across
/// the scene (mesh 1's second triangle is primitive 3).
#[test]
fn an_unplaceable_triangle_is_named_within_its_mesh() {
    let mut scene = Scene {
        name: "overflow, second mesh".into(),
        camera: far_camera(),
        ..Scene::default()
    };
    scene.materials.push(Material {
        name: "white".into(),
        base_color: Vec4::ONE,
        unlit: true,
        double_sided: true,
        ..Material::default()
    });
    let quad = [
        Vec3::new(-1.0, -1.0, -3.0),
        Vec3::new(1.0, -1.0, -3.0),
        Vec3::new(1.0, 1.0, -3.0),
        Vec3::new(-1.0, 1.0, -3.0),
    ];
    scene.meshes.push(Mesh {
        name: "fine".into(),
        positions: quad.to_vec(),
        normals: vec![Vec3::Z; 4],
        indices: vec![[0, 1, 2], [0, 2, 3]],
        material: 0,
        ..Mesh::default()
    });
    let mut positions = quad.to_vec();
    positions.extend([
        Vec3::new(3e38, 0.0, -3e38),
        Vec3::new(-3e38, 1.0, -3e38),
        Vec3::new(0.0, 3e38, -1.0),
    ]);
    scene.meshes.push(Mesh {
        name: "huge".into(),
        normals: vec![Vec3::Z; positions.len()],
        positions,
        indices: vec![[0, 1, 2], [4, 5, 6]],
        material: 0,
        ..Mesh::default()
    });
    scene.validate().expect("finite coordinates are valid");
    let prep = oit::cpu::setup::Prepared::new(&scene, 8, 8, None);
    let e = prep.check_placeable().unwrap_err().to_string();
    assert!(
        e.contains("mesh 1 (\"huge\") triangle 1 (primitive 3)")
            && e.contains("1 triangle(s) in all"),
        "{e}"
    );
}

/// `scene_render`, crash-c1c68366: Gouraud shading of a vertex normal
/// `(-1.5e29, -4, 0)` (validation asks normals to be finite, not unit).
/// Gouraud lit with the raw normal: the Phong reflection vector
/// `2 (n.l) n - l` overflowed and `r.v` was `inf - inf = NaN`, 9 NaN values
/// in the A-buffer frame. Fixed in `cpu/setup.rs`: Gouraud renormalises the
/// vertex normal (falling back to the face normal), as Phong shading does.
#[test]
fn gouraud_with_a_huge_vertex_normal() {
    let scene = Scene {
        name: "fuzz".into(),
        meshes: vec![
            Mesh {
                name: "fuzz mesh 0".into(),
                positions: vec![
                    Vec3::new(0.0625, 0.0625, 0.0625),
                    Vec3::new(-0.0625, 1.8125, 2.125),
                    Vec3::new(2.6875, 2.8125, 2.9375),
                ],
                normals: vec![
                    Vec3::new(-4.370689e-19, -23.592773, 0.0625),
                    Vec3::new(-1.4851396e29, -4.0166016, 0.0),
                    Vec3::new(0.0, 0.0, 1.0),
                ],
                indices: vec![[2, 0, 1], [0, 1, 2], [1, 2, 0], [0, 2, 1]],
                material: 0,
                ..Mesh::default()
            },
            Mesh {
                name: "fuzz mesh 2".into(),
                positions: vec![Vec3::ZERO],
                normals: vec![Vec3::Z],
                indices: vec![],
                material: 1,
                ..Mesh::default()
            },
        ],
        materials: vec![
            Material {
                name: "fuzz material 0".into(),
                base_color: Vec4::ZERO,
                illumination: Illumination::Phong {
                    ka: 2.375,
                    kd: 2.4375,
                    ks: 2.8125,
                    shininess: 3.125,
                },
                shading: ShadingMode::Gouraud,
                alpha_mode: AlphaMode::Blend,
                absorption: Vec3::new(0.0, 0.0, 2.125),
                thickness: 2.4375,
                double_sided: true,
                unlit: false,
                ..Material::default()
            },
            Material {
                name: "fuzz material 2".into(),
                base_color: Vec4::ZERO,
                illumination: Illumination::Phong {
                    ka: 0.0,
                    kd: 0.0,
                    ks: 0.0,
                    shininess: 0.0,
                },
                shading: ShadingMode::Flat,
                alpha_mode: AlphaMode::Opaque,
                double_sided: false,
                ..Material::default()
            },
        ],
        ..Scene::default()
    };
    check_every_strategy(&scene, &[Strategy::ZBuffer], "zbuffer cannot composite");
}
