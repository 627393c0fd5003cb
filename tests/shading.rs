//! Shading modes against each other where theory says they agree.

mod common;
use common::*;
use glam::Vec3;
use oit::scene::{Illumination, Light, Material, ShadingMode};
use oit::{render, RenderOptions, Scene, Strategy};

/// A flat, subdivided square facing the camera, lit by one directional light.
fn flat_mesh(illumination: Illumination) -> Scene {
    let mut s = Scene {
        camera: Some(camera()),
        ..Scene::default()
    };
    push_quad(
        &mut s,
        -2.0,
        3.0,
        Material {
            illumination,
            ..Material::default()
        },
    );
    s.lights = vec![Light::Directional {
        direction: Vec3::new(0.3, -0.2, -1.0),
        irradiance: Vec3::splat(3.0),
    }];
    s
}

#[test]
fn gouraud_equals_phong_on_a_flat_mesh_under_a_directional_diffuse_light() {
    let s = flat_mesh(Illumination::BlinnPhong {
        ka: 0.0,
        kd: 0.9,
        ks: 0.0,
        shininess: 1.0,
    });
    let r = |mode| {
        render(
            &s,
            &RenderOptions {
                shading: Some(mode),
                ..opts(Strategy::ABuffer, 32, 32)
            },
        )
        .unwrap()
    };
    let (f, g, p) = (
        r(ShadingMode::Flat),
        r(ShadingMode::Gouraud),
        r(ShadingMode::Phong),
    );
    // Constant normal and light: every mode computes the same n.l; the
    // interpolation of equal vertex values rounds by an ulp or two.
    assert!(max_diff(&g, &p) < 1e-6, "{}", max_diff(&g, &p));
    assert!(max_diff(&f, &p) < 1e-6, "{}", max_diff(&f, &p));
    assert!(p.pixels[0][0] > 0.1);
}

#[test]
fn specular_highlights_differ_between_modes() {
    // With a sharp specular lobe the modes must differ: they are not aliases.
    let s = oit::scene::presets::build("shading").unwrap();
    let r = |mode| {
        render(
            &s,
            &RenderOptions {
                shading: Some(mode),
                width: 96,
                height: 64,
                ..RenderOptions::default()
            },
        )
        .unwrap()
    };
    let (f, g, p) = (
        r(ShadingMode::Flat),
        r(ShadingMode::Gouraud),
        r(ShadingMode::Phong),
    );
    assert!(
        max_diff(&f, &g) > 0.05 && max_diff(&g, &p) > 0.05,
        "{} {}",
        max_diff(&f, &g),
        max_diff(&g, &p)
    );
    for x in [&f, &g, &p] {
        assert_eq!(x.count_invalid(), 0);
    }
}

#[test]
fn unlit_is_the_base_colour() {
    let mut s = Scene {
        camera: Some(camera()),
        ..Scene::default()
    };
    let mut m = unlit(Vec3::new(0.2, 0.5, 0.7), 1.0);
    m.alpha_mode = oit::scene::AlphaMode::Opaque;
    push_quad(&mut s, -2.0, 3.0, m);
    let f = render(&s, &opts(Strategy::ABuffer, 4, 4)).unwrap();
    assert_eq!(f.pixels[5], [0.2, 0.5, 0.7, 1.0]);
}

#[test]
fn mip_level_follows_the_screen_footprint() {
    for (k, lod) in [
        (0.5f32, 0.0f32),
        (1.0, 0.0),
        (2.0, 1.0),
        (3.0, 3f32.log2()),
        (8.0, 3.0),
        (40.0, 40f32.log2()),
        (1000.0, 6.0),
    ] {
        let f = render(&lod_probe(k), &opts(Strategy::ABuffer, 64, 64)).unwrap();
        for (i, p) in f.pixels.iter().enumerate() {
            // f32 cross products and log2: ~1e-6; the blend of two levels
            // adds an ulp of 1/8. 1e-5 is a margin of 10 over that (was
            // 1e-4); measured: exactly 0, every k.
            assert!(
                (p[0] * 8.0 - lod).abs() <= 1e-5 && p[3] == 1.0,
                "k = {k}, pixel {i}: lod {} (red {}), expected {lod}",
                p[0] * 8.0,
                p[0]
            );
        }
    }
}

/// Phong shading interpolates vertex normals with perspective-correct
/// weights. A triangle receding from depth 1.1 to 8 with three distinct
/// vertex normals, lit head-on (`l = +z`, irradiance pi, `kd = 1`, no
/// specular): each pixel is `max(n.z, 0)` of the normal interpolated with
/// the weights of the point its centre's ray hits, computed here by
/// ray-plane intersection in f64. Screen-space weights put the far vertex's
/// normal where the near ones belong (0.46 off here).
#[test]
fn phong_normals_use_perspective_correct_weights() {
    use glam::DVec3;
    const N: u32 = 16;
    let p = [
        Vec3::new(-1.0, -1.0, -1.1),
        Vec3::new(1.0, -1.0, -1.1),
        Vec3::new(0.0, 6.0, -8.0),
    ];
    let normals = [
        Vec3::new(0.8, 0.0, 0.6),
        Vec3::new(-0.8, 0.0, 0.6),
        Vec3::new(0.0, 0.98, 0.2).normalize(),
    ];
    let mut s = Scene {
        camera: Some(camera()),
        lights: vec![Light::Directional {
            direction: -Vec3::Z,
            irradiance: Vec3::splat(std::f32::consts::PI),
        }],
        ..Scene::default()
    };
    let material = Material {
        illumination: Illumination::BlinnPhong {
            ka: 0.0,
            kd: 1.0,
            ks: 0.0,
            shininess: 1.0,
        },
        shading: ShadingMode::Phong,
        ..Material::default()
    };
    push_triangle(&mut s, p, material);
    s.meshes[0].normals = normals.to_vec();
    let f = render(&s, &opts(Strategy::ABuffer, N, N)).unwrap();
    let [a, b, c] = p.map(|v| v.as_dvec3());
    let face = (b - a).cross(c - a);
    let (mut checked, mut worst) = (0, 0.0f64);
    for y in 0..N {
        for x in 0..N {
            // The pixel centre's ray (90 degree field of view, square).
            let d = DVec3::new(
                2.0 * (x as f64 + 0.5) / N as f64 - 1.0,
                1.0 - 2.0 * (y as f64 + 0.5) / N as f64,
                -1.0,
            );
            let hit = d * (face.dot(a) / face.dot(d));
            let area = |u: DVec3, v: DVec3, w: DVec3| (v - u).cross(w - u).dot(face);
            let w = [area(hit, b, c), area(a, hit, c), area(a, b, hit)].map(|k| k / face.dot(face));
            // Well inside only: coverage along the edges is the rasterizer's.
            if w.iter().any(|&k| k < 0.03) {
                continue;
            }
            let n = (0..3)
                .map(|k| normals[k].as_dvec3() * w[k])
                .sum::<DVec3>()
                .normalize();
            let got = f.pixels[(y * N + x) as usize];
            let e = (got[0] as f64 - n.z.max(0.0)).abs();
            worst = worst.max(e);
            checked += 1;
        }
    }
    println!("worst {worst} over {checked} pixels");
    assert!(checked >= 40, "only {checked} pixels inside");
    // The renderer's weights come from vertices snapped to 1/256 pixel and
    // f32 arithmetic: measured below 2e-5 here; 2e-4 leaves a margin of 10
    // and is far below screen-space weights' 0.46.
    assert!(worst <= 2e-4, "worst {worst} over {checked} pixels");
}

/// A masked material discards fragments whose alpha is below the cutoff:
/// an unlit white quad filling an 8x8 view, textured with an 8x8
/// checkerboard of alpha 0.2 and 0.9 (one texel per pixel, sampled at its
/// centre) and cut off at 0.5, leaves the background (transparent black)
/// on the 0.2 squares and opaque white on the others.
#[test]
fn mask_discards_the_pixels_below_the_cutoff() {
    use glam::{Vec2, Vec4};
    use oit::scene::{AlphaMode, Texture, Wrap};
    const N: u32 = 8;
    let low = |x: u32, y: u32| (x + y) % 2 == 0;
    let texels = (0..N * N)
        .map(|i| {
            let a = if low(i % N, i / N) { 0.2 } else { 0.9 };
            Vec4::new(1.0, 1.0, 1.0, a)
        })
        .collect();
    let mut s = Scene {
        camera: Some(camera()),
        textures: vec![Texture::base_only(
            "checker",
            N,
            N,
            texels,
            Wrap::Repeat,
            Wrap::Repeat,
        )],
        ..Scene::default()
    };
    let material = Material {
        unlit: true,
        alpha_mode: AlphaMode::Mask { cutoff: 0.5 },
        base_color_texture: Some(0),
        ..Material::default()
    };
    push_quad(&mut s, -1.0, 1.0, material);
    s.meshes[0].uvs = Some(vec![
        Vec2::new(0.0, 1.0),
        Vec2::new(1.0, 1.0),
        Vec2::new(1.0, 0.0),
        Vec2::ZERO,
    ]);
    // Every strategy: a masked material is opaque, drawn by the opaque pass
    // whatever composites the translucent ones (a painter that took it for
    // translucent would blend the discarded squares at alpha 0.2).
    for strategy in Strategy::EVERY_KIND {
        let f = render(&s, &opts(strategy, N, N)).unwrap();
        for y in 0..N {
            for x in 0..N {
                let got = f.pixels[(y * N + x) as usize];
                let want = if low(x, y) { [0.0; 4] } else { [1.0; 4] };
                assert_eq!(got, want, "{strategy}: pixel ({x}, {y})");
            }
        }
    }
}

/// Cook-Torrance at a grazing view, against a value computed by hand:
/// `n = z`, `l = (0.6, 0, 0.8)`, `v = (-0.96, 0, 0.28)`, so
/// `h = (-1, 0, 3) / sqrt(10)`, `n.h = 3 / sqrt(10)`, `v.h = 1.8 / sqrt(10)`,
/// and the geometric term `min(1, 2 n.h n.v / v.h, 2 n.h n.l / v.h)` is
/// `2 * 3 * 0.28 / 1.8 = 14/15`, below 1 (masking by the V-cavities).
#[test]
fn cook_torrance_at_a_grazing_angle_has_its_geometric_term() {
    use oit::shading::illumination::brdf;
    let (m, f0, kd) = (0.5f64, [0.04f64, 0.5, 0.9], 0.7f64);
    let model = Illumination::CookTorrance {
        roughness: m as f32,
        f0: Vec3::new(0.04, 0.5, 0.9),
        kd: kd as f32,
    };
    let (l, v) = (Vec3::new(0.6, 0.0, 0.8), Vec3::new(-0.96, 0.0, 0.28));
    let r = brdf(&model, Vec3::Z, Vec3::X, Vec3::Y, l, v);
    let (nl, nv) = (0.8f64, 0.28f64);
    let nh = 3.0 / 10f64.sqrt();
    let vh = 1.8 / 10f64.sqrt();
    let g = 14.0 / 15.0;
    assert!((2.0 * nh * nv / vh - g).abs() < 1e-12);
    // Beckmann: tan^2 = (1 - c^2) / c^2 = 1/9.
    let (c2, m2) = (nh * nh, m * m);
    let d = (-(1.0 / 9.0) / m2).exp() / (std::f64::consts::PI * m2 * c2 * c2);
    for (k, f0) in f0.into_iter().enumerate() {
        let fresnel = f0 + (1.0 - f0) * (1.0 - vh).powi(5);
        let want = fresnel * d * g / (4.0 * nl * nv);
        let got = r.specular[k] as f64;
        // f32 evaluation (exp, the normalised half vector, a division by
        // the small 4 n.l n.v): a few ulps each; 1e-5 relative leaves a
        // wide margin and is far below the 1/14 a missing G would add.
        assert!(
            (got - want).abs() <= 1e-5 * want,
            "channel {k}: {got} against {want}"
        );
    }
    assert!((r.diffuse.x as f64 - kd / std::f64::consts::PI).abs() < 1e-7);
}

/// A fragment's bits, for comparisons that must be exact (and see NaN).
type FragmentBits = ([u32; 3], [u32; 3], u32, u32);
fn fragment_bits(f: &oit::Fragment) -> FragmentBits {
    (
        f.color.map(f32::to_bits),
        f.opacity.map(f32::to_bits),
        f.depth.to_bits(),
        f.prim,
    )
}

/// The CPU fragment stage's fast paths against the reference path that
/// does every interpolation (`shade_reference`), bit for bit, on every
/// fragment of scenes with unlit, flat, Gouraud and Phong surfaces, all
/// four illumination models, directional, point and ambient lights,
/// textures, a mask, vertex colours, both opacity models and the grazing
/// factor on and off: `shade` (a colour constant over the triangle needs
/// only the depth) fragment by fragment, and `shade_lanes` (the A-buffer's
/// batches: the sum over lights eight fragments at a time) over each
/// triangle's fragments in batches of every size from 1 to 8, on every
/// instruction set this CPU runs (`shading::simd::Isa`). Equality is
/// exact because the fast paths evaluate the reference's expressions in
/// the reference's order.
#[test]
fn the_fast_path_matches_the_reference_bit_for_bit() {
    use oit::cpu::setup::Prepared;
    use oit::cpu::shade::{shade, shade_lanes_with, shade_reference, ShadeParams};
    use oit::shading::simd::Isa;
    // Every instruction set this CPU runs (the scalar loops, SSE2 and
    // AVX2 on the x86-64 machines this suite runs on).
    let isas: Vec<Isa> = Isa::ALL.into_iter().filter(|i| i.available()).collect();
    eprintln!("instruction sets: {isas:?}");
    use oit::shading::opacity::OpacityModel;
    let dir = concat!(env!("CARGO_MANIFEST_DIR"), "/scenes/");
    let mut scenes: Vec<(String, Scene)> = [
        "stack",
        "shading:segments=8",
        "spheres:count=4,segments=12",
        "cyclic",
    ]
    .iter()
    .map(|n| (n.to_string(), oit::scene::presets::build(n).unwrap()))
    .collect();
    for f in ["AlphaBlendModeTest.glb", "Duck.glb"] {
        let path = format!("{dir}{f}");
        scenes.push((
            f.into(),
            oit::scene::load_with_alpha(&path, Some(0.5)).unwrap(),
        ));
    }
    // Vertex colours on one preset, so that the fast path must step aside.
    let mut coloured = oit::scene::presets::build("stack").unwrap();
    for m in &mut coloured.meshes {
        m.colors = Some(vec![
            glam::Vec4::new(0.5, 1.0, 0.25, 0.8);
            m.positions.len()
        ]);
    }
    scenes.push(("stack with vertex colours".into(), coloured));
    // Tangents from the file, of both handednesses (w = -1 on every other
    // vertex), on the anisotropic spheres: the lane-wise tangent frame's
    // interpolated path. (The handedness flips the bitangent, which
    // Ashikhmin-Shirley, the one model that reads the frame, only squares.)
    let mut tangled = oit::scene::presets::build("spheres:count=4,segments=12").unwrap();
    for m in &mut tangled.meshes {
        let t = m
            .normals
            .iter()
            .enumerate()
            .map(|(i, n)| {
                let t = n.any_orthonormal_vector() + *n * 0.3;
                t.extend(if i % 2 == 0 { 1.0 } else { -1.0 })
            })
            .collect();
        m.tangents = Some(t);
    }
    scenes.push(("spheres with tangents of both signs".into(), tangled));
    // No texture coordinates and no tangents: frames generated per fragment
    // from the normal (`orthonormal_tangent`).
    let mut untangled = oit::scene::presets::build("spheres:count=4,segments=12").unwrap();
    for m in &mut untangled.meshes {
        m.uvs = None;
        m.tangents = None;
    }
    scenes.push(("spheres without texture coordinates".into(), untangled));
    let bits = fragment_bits;
    let mut compared = 0u64;
    let mut batches = [0u64; 9];
    for (name, scene) in &scenes {
        for shading in [
            None,
            Some(ShadingMode::Flat),
            Some(ShadingMode::Gouraud),
            Some(ShadingMode::Phong),
        ] {
            let prep = Prepared::new(scene, 64, 48, shading);
            for opacity in OpacityModel::ALL {
                for grazing in [false, true] {
                    let params = ShadeParams { opacity, grazing };
                    for id in prep.subs.ids() {
                        let sub = &prep.subs[id as usize];
                        let mut at = Vec::new();
                        let mut want = Vec::new();
                        sub.tri.raster(0, 0, 63, 47, |x, y, _| {
                            let (a, b) = (
                                shade(&prep, sub, x, y, params),
                                shade_reference(&prep, sub, x, y, params),
                            );
                            assert_eq!(
                                bits(&a),
                                bits(&b),
                                "{name} {shading:?} {params:?} at ({x}, {y})"
                            );
                            compared += 1;
                            at.push((x, y));
                            want.push(b);
                        });
                        // Batches of 1, 2, ..., 8, 1, 2, ... fragments.
                        let (mut start, mut size) = (0, 1);
                        while start < at.len() {
                            let end = (start + size).min(at.len());
                            for isa in isas.iter().copied() {
                                let mut got = vec![oit::Fragment::default(); end - start];
                                shade_lanes_with(
                                    isa,
                                    &prep,
                                    sub,
                                    &at[start..end],
                                    params,
                                    &mut got,
                                );
                                for (k, (g, w)) in got.iter().zip(&want[start..end]).enumerate() {
                                    assert_eq!(
                                        bits(g),
                                        bits(w),
                                        "{name} {shading:?} {params:?} {isa:?} at {:?}, lane {k} of {}",
                                        at[start + k],
                                        end - start
                                    );
                                }
                            }
                            batches[end - start] += 1;
                            start = end;
                            size = size % 8 + 1;
                        }
                    }
                }
            }
        }
    }
    assert!(compared > 100_000, "{compared} fragments compared");
    assert!(
        batches[1..].iter().all(|&b| b > 100),
        "batches by size: {batches:?}"
    );
}

/// The CPU A-buffer, with its per-tile memo of constant colours and its
/// keys numbered by list position, equals the A-buffer's definition
/// computed here from the reference fragment stage: every fragment of
/// every screen triangle (`shade_reference`), sorted by (depth, primitive)
/// per pixel, composited front to back over the background. Bit for bit,
/// on scenes without opaque geometry: unlit layers, coplanar ties, lit
/// Phong spheres (the memo does not apply), a cycle, and spheres every
/// other one unlit (tiles with both kinds of fragment).
#[test]
fn the_abuffer_is_its_definition_over_the_reference_fragments() {
    use oit::composite::{abuffer::resolve_fragments, finish};
    use oit::cpu::setup::Prepared;
    use oit::cpu::shade::{shade_reference, ShadeParams};
    let (w, h) = (72u32, 40u32);
    let mut scenes: Vec<(String, Scene)> = ["stack", "coplanar", "spheres:count=2", "cyclic"]
        .iter()
        .map(|n| (n.to_string(), oit::scene::presets::build(n).unwrap()))
        .collect();
    // Tiles that hold triangles of constant colour (unlit) and lit ones:
    // both kinds of fragment in one tile's raster order.
    let mut mixed = oit::scene::presets::build("spheres:count=8").unwrap();
    for m in mixed.materials.iter_mut().step_by(2) {
        m.unlit = true;
    }
    scenes.push(("spheres:count=8, every other one unlit".into(), mixed));
    for (name, scene) in &scenes {
        let o = RenderOptions {
            backend: oit::Backend::Cpu,
            ..opts(Strategy::ABuffer, w, h)
        };
        let frame = render(scene, &o).unwrap();
        let prep = Prepared::new(scene, w, h, None);
        let params = ShadeParams {
            opacity: o.opacity,
            grazing: o.grazing,
        };
        let mut per_pixel = vec![Vec::new(); (w * h) as usize];
        for id in prep.subs.ids() {
            let sub = &prep.subs[id as usize];
            assert!(
                prep.is_translucent(sub),
                "{name}: the definition here has no opaque pass"
            );
            sub.tri.raster(0, 0, w - 1, h - 1, |x, y, _| {
                per_pixel[(y * w + x) as usize].push(shade_reference(&prep, sub, x, y, params));
            });
        }
        let mut differ = 0;
        for (i, frags) in per_pixel.iter_mut().enumerate() {
            let want = finish(resolve_fragments(frags), o.background);
            if want.map(f32::to_bits) != frame.pixels[i].map(f32::to_bits) {
                differ += 1;
            }
        }
        assert_eq!(differ, 0, "{name}: pixels differing from the definition");
        assert!(frame.stats.fragments > 200, "{name}: {:?}", frame.stats);
    }
}

/// A double-sided surface seen from behind is lit as the side facing the
/// viewer: its face and vertex normals turn round. The same lit quad with
/// its winding reversed and its normals negated (so the camera sees its
/// back) must render as the front-facing original in every shading mode.
/// Without the turn the normals point away from the light and the quad
/// shows only its ambient term.
#[test]
fn a_double_sided_back_face_is_lit_as_the_side_facing_the_viewer() {
    let front = {
        let mut s = flat_mesh(Illumination::BlinnPhong {
            ka: 0.05,
            kd: 0.8,
            ks: 0.4,
            shininess: 20.0,
        });
        s.materials[0].double_sided = true;
        s
    };
    let mut back = front.clone();
    for t in &mut back.meshes[0].indices {
        t.swap(1, 2);
    }
    for n in &mut back.meshes[0].normals {
        *n = -*n;
    }
    for mode in [ShadingMode::Flat, ShadingMode::Gouraud, ShadingMode::Phong] {
        let r = |s: &Scene| {
            render(
                s,
                &RenderOptions {
                    shading: Some(mode),
                    ..opts(Strategy::ABuffer, 32, 32)
                },
            )
            .unwrap()
        };
        let (f, b) = (r(&front), r(&back));
        assert!(
            f.pixels[16 * 32 + 16][0] > 0.3,
            "{mode:?}: the front is lit"
        );
        // The same triangles with their vertices in another order: the
        // same pixels, whose interpolation weights may round differently
        // by an ulp or two; an unlit side would differ by about 0.5.
        let d = max_diff(&f, &b);
        assert!(d < 1e-5, "{mode:?}: {d}");
    }
}

/// How WBOIT, MBOIT, MLAB and the painters shade on the CPU
/// (`for_each_shaded_in_front`: constant colours once per triangle and
/// tile, the rest in batches of eight) hands on the very fragments that
/// `for_each_in_front` followed by `shade` gives, in the same order (the
/// order their per-pixel sums and insertions depend on), bit for bit: over
/// opaque, masked, textured and Phong-lit scenes and every tile of a frame
/// that cuts triangles at tile borders.
#[test]
fn batched_shading_in_front_is_per_fragment_shading_in_order() {
    use oit::cpu::opaque::opaque_tile;
    use oit::cpu::setup::Prepared;
    use oit::cpu::shade::{shade, ShadeParams};
    use oit::cpu::tiles::grid;
    let dir = concat!(env!("CARGO_MANIFEST_DIR"), "/scenes/");
    let mut scenes: Vec<(String, Scene)> = [
        "shading:segments=8",
        "spheres:count=4,segments=12",
        "foliage:leaves=40,branches=3",
        "stack",
    ]
    .iter()
    .map(|n| (n.to_string(), oit::scene::presets::build(n).unwrap()))
    .collect();
    scenes.push((
        "Duck.glb".into(),
        oit::scene::load_with_alpha(&format!("{dir}Duck.glb"), Some(0.5)).unwrap(),
    ));
    let (w, h) = (200u32, 130u32);
    let bits = fragment_bits;
    let mut compared = 0usize;
    for (name, scene) in &scenes {
        let prep = Prepared::new(scene, w, h, None);
        let (opaque, translucent): (Vec<u32>, Vec<u32>) = prep
            .subs
            .ids()
            .partition(|&id| !prep.is_translucent(&prep.subs[id as usize]));
        let (_, tiles) = grid(w, h);
        assert!(tiles.len() > 1, "{name}: a frame of several tiles");
        // Without the grazing factor unlit surfaces take the constant path.
        for (tile, grazing) in tiles.iter().flat_map(|t| [(t, false), (t, true)]) {
            let params = ShadeParams {
                opacity: oit::OpacityModel::Exact,
                grazing,
            };
            let o = opaque_tile(&prep, tile, &opaque, params, [0.0; 4]);
            let mut want = Vec::new();
            o.for_each_in_front(&prep, tile, &translucent, |i, x, y, sub, k| {
                want.push((i, k, bits(&shade(&prep, sub, x, y, params))))
            });
            let mut got = Vec::new();
            o.for_each_shaded_in_front(&prep, tile, &translucent, params, |i, k, f| {
                got.push((i, k, bits(f)))
            });
            assert_eq!(got, want, "{name}, tile {}", tile.index);
            compared += want.len();
        }
    }
    assert!(compared > 20_000, "{compared} fragments compared");
}
