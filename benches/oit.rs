//! Criterion benchmarks: the rasterizer, the fragment stage, the A-buffer
//! resolve and each strategy's whole frame on a small preset.
//! `cargo bench --bench oit`; timings, not assertions.

use criterion::{criterion_group, criterion_main, Criterion};
use oit::composite::abuffer::resolve;
use oit::cpu::raster::{snap, ScreenTri};
use oit::cpu::setup::Prepared;
use oit::cpu::shade::{shade, ShadeParams};
use oit::scene::presets;
use oit::{Fragment, OpacityModel, RenderOptions, Strategy};
use std::hint::black_box;

fn rasterizer(c: &mut Criterion) {
    // 1000 triangles of about 200 pixels each in a 256x256 viewport.
    let mut tris = Vec::new();
    let mut s = 12345u32;
    let mut r = || {
        s = s.wrapping_mul(1_664_525).wrapping_add(1_013_904_223);
        (s >> 8) as f32 / (1 << 24) as f32
    };
    for _ in 0..1000 {
        let (cx, cy) = (r() * 236.0 + 10.0, r() * 236.0 + 10.0);
        let x = [cx, cx + 20.0 * r(), cx - 20.0 * r()].map(snap);
        let y = [cy - 20.0 * r(), cy + 20.0 * r(), cy + 20.0 * r()].map(snap);
        if let Some((t, _, _)) = ScreenTri::new(x, y, 256, 256) {
            tris.push(t);
        }
    }
    c.bench_function("rasterizer/1000 triangles", |b| {
        b.iter(|| {
            let mut n = 0u64;
            for t in &tris {
                t.raster(0, 0, 255, 255, |_, _, e| n += e[0] as u64 & 1);
            }
            black_box(n)
        })
    });
}

fn fragment_stage(c: &mut Criterion) {
    let scene = presets::build("shading:segments=16").unwrap();
    let prep = Prepared::new(&scene, 256, 256, None);
    // Sample (screen triangle, pixel) pairs across the frame.
    let samples: Vec<(usize, u32, u32)> = prep
        .subs
        .ids()
        .map(|id| (id as usize, &prep.subs[id as usize]))
        .filter_map(|(i, s)| {
            let mut hit = None;
            s.tri
                .raster(s.tri.x0, s.tri.y0, s.tri.x1, s.tri.y1, |x, y, _| {
                    hit.get_or_insert((i, x, y));
                });
            hit
        })
        .take(1000)
        .collect();
    let params = ShadeParams {
        opacity: OpacityModel::Exact,
        grazing: false,
    };
    c.bench_function("fragment stage/1000 fragments, all models", |b| {
        b.iter(|| {
            for &(i, x, y) in &samples {
                black_box(shade(&prep, &prep.subs[i], x, y, params));
            }
        })
    });
}

fn abuffer_resolve(c: &mut Criterion) {
    // 16 fragments per pixel, 1024 pixels, keys in random order.
    let mut s = 99u64;
    let keys: Vec<u64> = (0..16 * 1024)
        .map(|i| {
            s ^= s << 13;
            s ^= s >> 7;
            s ^= s << 17;
            ((s >> 34) << 32) | i as u64
        })
        .collect();
    let frag = Fragment {
        color: [0.1, 0.2, 0.3],
        opacity: [0.2; 3],
        depth: 0.5,
        prim: 0,
    };
    c.bench_function("abuffer resolve/1024 pixels x 16 fragments", |b| {
        b.iter(|| {
            let mut k = keys.clone();
            for px in k.chunks_mut(16) {
                black_box(resolve(px, |_| frag));
            }
        })
    });
}

fn strategies(c: &mut Criterion) {
    let scene = presets::build("spheres:count=27,segments=12").unwrap();
    let renderer = oit::cpu::CpuRenderer::new(None).unwrap();
    let mut g = c.benchmark_group("frame/spheres:count=27 256x256");
    g.sample_size(20);
    // Every strategy of the table's checks but the z-buffer (which
    // refuses this scene), with peeling capped at 2 as well as unlimited.
    for strategy in Strategy::EVERY_KIND
        .into_iter()
        .filter(|s| *s != Strategy::ZBuffer)
    {
        let opts = RenderOptions {
            strategy,
            width: 256,
            height: 256,
            ..RenderOptions::default()
        };
        g.bench_function(strategy.label(), |b| {
            b.iter(|| black_box(renderer.render(&scene, &opts).unwrap()))
        });
    }
    g.finish();
}

criterion_group!(
    benches,
    rasterizer,
    fragment_stage,
    abuffer_resolve,
    strategies
);
criterion_main!(benches);
