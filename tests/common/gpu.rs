//! The GPU side of the shared test helpers: the one renderer a test binary
//! uses (skipped with a printed reason when no adapter exists, a failure
//! under `OIT_REQUIRE_GPU=1`), and how two frames differ.

use oit::gpu::GpuRenderer;
use oit::scene::Scene;
use oit::Frame;
use std::sync::OnceLock;

/// Whether a missing adapter fails the test (`OIT_REQUIRE_GPU=1`; CI sets it).
pub fn require_gpu() -> bool {
    std::env::var("OIT_REQUIRE_GPU").is_ok_and(|v| v == "1")
}

/// The shared renderer, or `None` (with a printed reason) when there is no adapter.
pub fn gpu() -> Option<&'static GpuRenderer> {
    static R: OnceLock<Option<GpuRenderer>> = OnceLock::new();
    let r = R.get_or_init(|| match GpuRenderer::new() {
        Ok(r) => {
            eprintln!("GPU adapter: {:?}", r.adapter());
            Some(r)
        }
        Err(e) => {
            eprintln!("skipping GPU test: {e}");
            None
        }
    });
    if r.is_none() && require_gpu() {
        panic!("OIT_REQUIRE_GPU=1 but no GPU adapter is available");
    }
    r.as_ref()
}

/// How two frames differ.
#[derive(Debug)]
pub struct Diff {
    /// RMSE over all channels.
    pub rmse: f64,
    /// Pixels differing by more than 1/255 in some channel.
    pub bad_pixels: usize,
    /// The largest channel difference.
    pub max: f32,
    /// The worst pixel: (x, y, first frame's value, second's), printed by `Debug`.
    pub worst: (u32, u32, [f32; 4], [f32; 4]),
    /// The first few pixels above 1/255 (x, y, largest channel difference).
    pub first_bad: Vec<(u32, u32, f32)>,
}

/// How `b` differs from `a` (same size).
pub fn diff(a: &Frame, b: &Frame) -> Diff {
    assert_eq!((a.width, a.height), (b.width, b.height));
    let (mut sq, mut bad, mut max) = (0f64, 0usize, 0f32);
    let mut at = (0, 0, [0.0; 4], [0.0; 4]);
    let mut first_bad = Vec::new();
    for (i, (p, q)) in a.pixels.iter().zip(&b.pixels).enumerate() {
        let mut worst = 0f32;
        for c in 0..4 {
            let d = (p[c] - q[c]).abs();
            sq += (d as f64) * (d as f64);
            worst = worst.max(if d.is_nan() { f32::INFINITY } else { d });
        }
        let (x, y) = (i as u32 % a.width, i as u32 / a.width);
        if worst > 1.0 / 255.0 {
            bad += 1;
            if first_bad.len() < 12 {
                first_bad.push((x, y, worst));
            }
        }
        if worst > max {
            max = worst;
            at = (x, y, *p, *q);
        }
    }
    Diff {
        rmse: (sq / (a.pixels.len() * 4) as f64).sqrt(),
        bad_pixels: bad,
        max,
        worst: at,
        first_bad,
    }
}

/// Every preset as the GPU tests render them, with the spec each was built
/// from: the field's scenes (`smoke`, `foliage`, `shells`; `hair` apart,
/// see below) scaled down, `deep` at 16 layers, since its 4096 full-screen layers take
/// minutes on lavapipe and peeling costs the square of the depth (measured
/// on lavapipe at 128x128: peel 432 s for 48 layers, the A-buffer 7.4 s);
/// the A-buffer alone runs the full 4096 (`tests/gpu.rs`'s
/// `abuffer_on_deep_preset`), the peeling family 100 layers
/// (`tests/closed_form.rs`) and 128 (`tests/stability.rs`).
pub fn presets() -> Vec<(&'static str, Scene)> {
    oit::scene::presets::names()
        .into_iter()
        // `hair`'s opaque head shades one silhouette pixel differently on
        // the two back ends (at 64x64, pixel (26, 31): ambient only on the
        // CPU, lit on the GPU, in every shading mode, with equal fragment
        // counts: the two z-buffers pick different head triangles there),
        // which the agreement tests' RMSE bounds at 64x64 cannot absorb;
        // `tests/field.rs` checks `hair` on both back ends with that pixel
        // named.
        .filter(|&name| name != "hair")
        .map(|name| {
            let spec = match name {
                "deep" => "deep:layers=16",
                // The field's scenes at a size lavapipe peels in seconds
                // (their defaults reach depth complexity 100 to 750):
                // every structure kept (ponytail, plume, masked and
                // blended leaves), depth complexity at most 20 or so.
                "smoke" => "smoke:particles=24",
                "foliage" => "foliage:leaves=40,branches=3",
                "shells" => "shells:segments=12",
                _ => name,
            };
            let scene =
                oit::scene::presets::build(spec).unwrap_or_else(|e| panic!("preset {spec}: {e}"));
            (spec, scene)
        })
        .collect()
}

/// Every scene a CPU/GPU agreement test covers: the presets of
/// [`presets`], `Duck.glb` forced to alpha 0.5, and `AlphaBlendModeTest.glb`
/// (the shared glTF files, copied under `scenes/`).
pub fn agreement_scenes() -> Vec<(String, oit::Scene)> {
    let mut v: Vec<(String, oit::Scene)> = presets()
        .into_iter()
        .map(|(spec, s)| (format!("preset {spec}"), s))
        .collect();
    let dir = std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("scenes");
    let mut duck = oit::scene::gltf::load(&dir.join("Duck.glb")).expect("Duck.glb loads");
    duck.force_alpha(0.5).expect("Duck.glb takes alpha 0.5");
    v.push(("Duck.glb".into(), duck));
    let alpha = oit::scene::gltf::load(&dir.join("AlphaBlendModeTest.glb"))
        .expect("AlphaBlendModeTest.glb loads");
    v.push(("AlphaBlendModeTest.glb".into(), alpha));
    v
}
