//! Closed-form images: results known from the compositing equations.

mod common;
use common::*;
use glam::Vec3;
use oit::{render, OpacityModel, Scene, Strategy};

const ALL: [Strategy; 5] = [
    Strategy::ABuffer,
    Strategy::PainterObject,
    Strategy::PainterTriangle,
    Strategy::Peel { max_layers: None },
    Strategy::Peel {
        max_layers: Some(1000),
    },
];

#[test]
fn n_full_screen_layers_cover_one_minus_one_minus_a_to_the_n() {
    for n in [1u32, 2, 5, 16, 100] {
        for a in [0.1f32, 0.45, 0.9] {
            let mut s = Scene {
                camera: Some(camera()),
                ..Scene::default()
            };
            for i in 0..n {
                // Quads of half-size 2|z| overfill the 90-degree view.
                let z = -1.0 - i as f32 * 0.05;
                push_quad(&mut s, z, -2.0 * z, unlit(Vec3::ONE, a));
            }
            let expect = 1.0 - (1.0 - a as f64).powi(n as i32);
            for st in ALL {
                let f = render(&s, &opts(st, 16, 16)).unwrap();
                for p in &f.pixels {
                    // Each layer's alpha passes ln_1p/expm1 (a few ulps) and each
                    // of the n compositing steps rounds once: 8 n ulps of 1.
                    let tol = 8.0 * n as f64 * f32::EPSILON as f64;
                    for c in p {
                        assert!(
                            (*c as f64 - expect).abs() <= tol,
                            "{st} n={n} a={a}: {p:?} vs {expect}"
                        );
                    }
                }
                assert_eq!(f.stats.fragments, 256 * n as u64, "{st}");
            }
        }
    }
}

#[test]
fn red_over_green_over_blue() {
    let mut s = Scene {
        camera: Some(camera()),
        ..Scene::default()
    };
    // Submitted back first, so painters and submission order disagree with depth order.
    push_quad(&mut s, -2.0, 4.0, unlit(Vec3::new(0.0, 1.0, 0.0), 0.45));
    push_quad(&mut s, -1.0, 2.0, unlit(Vec3::new(1.0, 0.0, 0.0), 0.45));
    for st in ALL {
        for model in [OpacityModel::Exact] {
            let o = oit::RenderOptions {
                opacity: model,
                background: [0.0, 0.0, 1.0, 1.0],
                ..opts(st, 8, 8)
            };
            let f = render(&s, &o).unwrap();
            for p in &f.pixels {
                let expect = [0.45, 0.2475, 0.3025, 1.0];
                for k in 0..4 {
                    // Two compositing steps and the alpha round trip: a few ulps.
                    assert!((p[k] - expect[k]).abs() < 1e-6, "{st}: {p:?}");
                }
            }
        }
    }
}

#[test]
fn linear_model_on_the_same_stack_uses_tau_not_alpha() {
    // alpha 0.45 is optical depth -ln(0.55) = 0.5978; the linearised opacity is that.
    let mut s = Scene {
        camera: Some(camera()),
        ..Scene::default()
    };
    push_quad(&mut s, -1.0, 2.0, unlit(Vec3::ONE, 0.45));
    let o = oit::RenderOptions {
        opacity: OpacityModel::Linear,
        ..opts(Strategy::ABuffer, 4, 4)
    };
    let f = render(&s, &o).unwrap();
    let tau = -(0.55f32).ln();
    assert!((f.pixels[0][0] - tau).abs() < 1e-6, "{:?}", f.pixels[0]);
}

#[test]
fn opaque_front_surface_hides_everything_behind() {
    let mut s = Scene {
        camera: Some(camera()),
        ..Scene::default()
    };
    for i in 0..4 {
        push_quad(
            &mut s,
            -2.0 - i as f32 * 0.1,
            6.0,
            unlit(Vec3::new(1.0, 0.2, 0.1), 0.5),
        );
    }
    let mut front = unlit(Vec3::new(0.2, 0.4, 0.6), 1.0);
    front.alpha_mode = oit::scene::AlphaMode::Opaque;
    push_quad(&mut s, -1.0, 3.0, front);
    for st in ALL {
        let f = render(&s, &opts(st, 8, 8)).unwrap();
        for p in &f.pixels {
            assert_eq!(*p, [0.2, 0.4, 0.6, 1.0], "{st}");
        }
        assert_eq!(
            f.stats.fragments, 0,
            "{st}: translucent fragments behind the opaque surface are hidden"
        );
    }
}
