//! `--strategy auto` and the work skipped for what a scene does not need.

mod common;
use common::*;
use oit::cpu::setup::{Lighting, Prepared};
use oit::scene::{presets, AlphaMode, ShadingMode};
use oit::{render, RenderOptions, Strategy};
use proptest::prelude::*;

proptest! {
    #![proptest_config(ProptestConfig::with_cases(64))]

    /// Auto is never less exact than the A-buffer. It may pick a painter
    /// only where the painter's order was checked exact at every pixel; over
    /// and under then round differently, by at most 1e-5 for a dozen layers.
    #[test]
    fn auto_equals_abuffer(tris in soup(12)) {
        let s = soup_scene(&tris);
        let a = render(&s, &opts(Strategy::ABuffer, 24, 24)).unwrap();
        let f = render(&s, &opts(Strategy::Auto, 24, 24)).unwrap();
        let choice = f.auto.clone().unwrap();
        prop_assert!(max_diff(&a, &f) <= 1e-5, "{} ({}): {}", choice.chosen, choice.explain, max_diff(&a, &f));
        prop_assert_eq!(f.stats.left_out, 0);
    }
}

#[test]
fn auto_picks_by_scene() {
    let pick = |spec: &str| {
        let f = render(
            &presets::build(spec).unwrap(),
            &RenderOptions {
                strategy: Strategy::Auto,
                width: 128,
                height: 128,
                ..RenderOptions::default()
            },
        )
        .unwrap();
        f.auto.unwrap().chosen
    };
    assert_eq!(pick("stack"), Strategy::PainterObject);
    assert_eq!(
        pick("cyclic"),
        Strategy::Peel {
            max_layers: Some(2)
        }
    );
    assert_eq!(pick("spheres:count=27,segments=8"), Strategy::ABuffer);
}

#[test]
fn opaque_scene_allocates_no_fragment_storage() {
    let mut s = presets::build("shading").unwrap();
    for m in &mut s.materials {
        m.alpha_mode = AlphaMode::Opaque;
    }
    let f = render(
        &s,
        &RenderOptions {
            strategy: Strategy::Auto,
            width: 64,
            height: 64,
            ..RenderOptions::default()
        },
    )
    .unwrap();
    assert_eq!(f.auto.as_ref().unwrap().chosen, Strategy::ZBuffer);
    assert_eq!(f.stats.peak_bytes, 0);
    assert_eq!(f.stats.fragments, 0);
    let a = render(
        &s,
        &RenderOptions {
            strategy: Strategy::ABuffer,
            width: 64,
            height: 64,
            ..RenderOptions::default()
        },
    )
    .unwrap();
    assert!(a.pixels == f.pixels);
}

#[test]
fn zbuffer_refuses_translucent_fragments_rather_than_drop_them() {
    let s = presets::build("stack").unwrap();
    let e = render(
        &s,
        &RenderOptions {
            strategy: Strategy::ZBuffer,
            width: 32,
            height: 32,
            ..RenderOptions::default()
        },
    )
    .unwrap_err();
    assert!(e.to_string().contains("translucent fragments"), "{e}");
}

#[test]
fn tangents_only_for_anisotropic_materials() {
    let s = presets::build("stack").unwrap();
    assert!(Prepared::new(&s, 16, 16, None)
        .tangents
        .iter()
        .all(Option::is_none));
    let s = presets::build("spheres:count=8,segments=6").unwrap();
    let p = Prepared::new(&s, 16, 16, None);
    for (m, t) in s.meshes.iter().zip(&p.tangents) {
        assert_eq!(
            t.is_some(),
            s.materials[m.material].illumination.is_anisotropic()
        );
    }
}

#[test]
fn flat_shading_lights_once_per_triangle_and_unlit_not_at_all() {
    let s = presets::build("shading:segments=6").unwrap();
    let p = Prepared::new(&s, 64, 64, Some(ShadingMode::Flat));
    assert!(p
        .tris
        .iter()
        .flatten()
        .all(|t| matches!(t.lighting, Lighting::Flat(_))));
    let s = presets::build("stack").unwrap();
    let p = Prepared::new(&s, 64, 64, None);
    assert!(p
        .tris
        .iter()
        .flatten()
        .all(|t| matches!(t.lighting, Lighting::None)));
}

/// On the GPU too, auto picks by the GPU's cost model and matches the A-buffer.
#[cfg(feature = "gpu")]
#[test]
fn gpu_auto_matches_gpu_abuffer() {
    let g = match oit::gpu::GpuRenderer::new() {
        Ok(g) => g,
        Err(e) if std::env::var("OIT_REQUIRE_GPU").as_deref() == Ok("1") => {
            panic!("OIT_REQUIRE_GPU=1 but {e}")
        }
        Err(e) => return eprintln!("skipping: {e}"),
    };
    for spec in ["stack", "cyclic", "spheres:count=8,segments=8"] {
        let s = presets::build(spec).unwrap();
        let o = |strategy| RenderOptions {
            strategy,
            backend: oit::Backend::Gpu,
            width: 64,
            height: 64,
            ..RenderOptions::default()
        };
        let a = g.render(&s, &o(Strategy::ABuffer)).unwrap();
        let f = g.render(&s, &o(Strategy::Auto)).unwrap();
        // Painters round differently from the A-buffer (over vs under): 1e-5.
        assert!(
            max_diff(&a, &f) <= 1e-5,
            "{spec}: {:?} {}",
            f.auto,
            max_diff(&a, &f)
        );
    }
    let mut s = presets::build("shading:segments=8").unwrap();
    for m in &mut s.materials {
        m.alpha_mode = AlphaMode::Opaque;
    }
    let f = g
        .render(
            &s,
            &RenderOptions {
                strategy: Strategy::Auto,
                backend: oit::Backend::Gpu,
                width: 64,
                height: 64,
                ..RenderOptions::default()
            },
        )
        .unwrap();
    assert_eq!(f.auto.unwrap().chosen, Strategy::ZBuffer);
    assert_eq!(f.stats.fragments, 0);
    println!("GPU zbuffer peak bytes: {}", f.stats.peak_bytes);
}
