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
    /// and under then round differently, by at most an ulp of 1 per layer
    /// of the frame's depth complexity (was 1e-5; measured: 6e-8 at most).
    #[test]
    fn auto_equals_abuffer(tris in soup(12)) {
        let s = soup_scene(&tris);
        let a = render(&s, &opts(Strategy::ABuffer, 24, 24)).unwrap();
        let f = render(&s, &opts(Strategy::Auto, 24, 24)).unwrap();
        let choice = f.auto.clone().unwrap();
        let bound = a.stats.layers.max(1) as f32 * f32::EPSILON;
        prop_assert!(max_diff(&a, &f) <= bound, "{} ({}): {} > {bound}", choice.chosen, choice.explain, max_diff(&a, &f));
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
    // Depth complexity 2, no exact painter: the A-buffer, which measured
    // cheaper on the CPU than peeling and dual peeling at every depth
    // (`oit::cpu::peel_cost`; on `cyclic` at 1024x1024, warm, 24-32 ms
    // against peel's 26-34 and dual's 27-35).
    assert_eq!(pick("cyclic"), Strategy::ABuffer);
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
    // It names how many: the fragments the A-buffer composites there.
    let n = render(
        &s,
        &RenderOptions {
            strategy: Strategy::ABuffer,
            width: 32,
            height: 32,
            ..RenderOptions::default()
        },
    )
    .unwrap()
    .stats
    .fragments;
    assert!(n > 0);
    assert!(
        e.to_string()
            .contains(&format!("the {n} translucent fragments")),
        "{e}, A-buffer {n}"
    );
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

/// A GPU renderer, or `None` (with the reason printed) where there is no
/// adapter; a failure instead when `OIT_REQUIRE_GPU=1` (CI).
#[cfg(feature = "gpu")]
fn gpu() -> Option<oit::gpu::GpuRenderer> {
    match oit::gpu::GpuRenderer::new() {
        Ok(g) => Some(g),
        Err(e) if std::env::var("OIT_REQUIRE_GPU").as_deref() == Ok("1") => {
            panic!("OIT_REQUIRE_GPU=1 but {e}")
        }
        Err(e) => {
            eprintln!("skipping: {e}");
            None
        }
    }
}

/// On the GPU too, auto picks by the GPU's cost model and matches the A-buffer.
#[cfg(feature = "gpu")]
#[test]
fn gpu_auto_matches_gpu_abuffer() {
    let Some(g) = gpu() else { return };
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
        // Painters round differently from the A-buffer (over vs under): an
        // ulp of 1 per layer (was 1e-5). Measured on lavapipe: 6e-8
        // (`stack`), 0 (`cyclic`, `spheres`).
        let bound = a.stats.layers.max(1) as f32 * f32::EPSILON;
        assert!(
            max_diff(&a, &f) <= bound,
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
    // No compositing storage at all: no counts, offsets or fragment list.
    assert_eq!(f.stats.peak_bytes, 0);
    let a = g
        .render(
            &s,
            &RenderOptions {
                strategy: Strategy::ABuffer,
                backend: oit::Backend::Gpu,
                width: 64,
                height: 64,
                ..RenderOptions::default()
            },
        )
        .unwrap();
    assert!(a.pixels == f.pixels, "GPU zbuffer differs from GPU abuffer");
    // With translucent fragments in view, zbuffer refuses rather than drop them.
    let e = g
        .render(
            &presets::build("stack").unwrap(),
            &RenderOptions {
                strategy: Strategy::ZBuffer,
                backend: oit::Backend::Gpu,
                width: 32,
                height: 32,
                ..RenderOptions::default()
            },
        )
        .unwrap_err();
    assert!(e.to_string().contains("translucent fragments"), "{e}");
}

/// The GPU compiles a shader variant with only the models a scene uses
/// (the Cook-Torrance code is absent when no material uses it), once: a
/// second frame of the same scene, with any strategy, compiles nothing.
#[cfg(feature = "gpu")]
#[test]
fn gpu_compiles_only_the_variant_a_scene_uses_and_only_once() {
    use oit::gpu::variants::ShaderFeatures;
    use oit::scene::Illumination;
    let Some(g) = gpu() else { return };
    assert!(
        g.compiled_variants().is_empty(),
        "nothing compiled before a frame"
    );
    let mut phong = presets::build("spheres:count=4,segments=6").unwrap();
    for m in &mut phong.materials {
        m.unlit = false;
        m.illumination = Illumination::Phong {
            ka: 0.1,
            kd: 0.7,
            ks: 0.3,
            shininess: 20.0,
        };
    }
    let o = |strategy| RenderOptions {
        strategy,
        backend: oit::Backend::Gpu,
        width: 32,
        height: 32,
        ..RenderOptions::default()
    };
    let only_phong = ShaderFeatures {
        phong: true,
        ..ShaderFeatures::NONE
    };
    assert_eq!(oit::gpu::GpuRenderer::shader_features(&phong), only_phong);
    g.render(&phong, &o(Strategy::ABuffer)).unwrap();
    assert_eq!(g.compiled_variants(), [only_phong]);
    g.render(&phong, &o(Strategy::ABuffer)).unwrap();
    g.render(&phong, &o(Strategy::Peel { max_layers: None }))
        .unwrap();
    assert_eq!(
        g.compiled_variants(),
        [only_phong],
        "a second frame compiled again"
    );
    // The shading preset uses every model: a second variant, with Cook-Torrance.
    let all = presets::build("shading:segments=6").unwrap();
    g.render(&all, &o(Strategy::ABuffer)).unwrap();
    let v = g.compiled_variants();
    assert_eq!(v.len(), 2);
    assert!(v[1].cook_torrance && v[1].ashikhmin_shirley, "{v:?}");
}
