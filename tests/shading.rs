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
