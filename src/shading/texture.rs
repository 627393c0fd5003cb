//! Texture sampling: trilinear over the mip chain, bilinear within a level,
//! texel centres at +0.5, wrap modes per axis.
//!
//! Mirrored in `gpu/shaders/texture.wgsl`.
//!
//! 1. The level of detail comes from the analytic screen derivatives of the
//!    texture coordinate at the pixel centre
//!    ([`uv_derivatives`](super::interpolate::uv_derivatives)), never from
//!    differences between neighbouring pixels, so that both back ends (and
//!    a GPU pass that re-shades a stored fragment) compute it alike:
//!    `lod = log2(max(|duv/dx * size|, |duv/dy * size|))`, `size` the base
//!    level's, clamped to `[0, levels - 1]`. An infinite or NaN footprint
//!    samples the coarsest level.
//! 2. Trilinear: the two levels around `lod`, each bilinear, blended by its
//!    fraction; a whole `lod` reads one level.
//! 3. A texture without a mip chain (`Texture::mips` empty) is sampled
//!    bilinearly from the base level whatever the footprint: minified, it
//!    aliases.

use super::interpolate::UvDerivatives;
use crate::scene::{Texture, Wrap};
use glam::{Vec2, Vec4};

fn wrap(i: i64, n: u32, mode: Wrap) -> usize {
    let n = n as i64;
    let r = match mode {
        Wrap::Repeat => i.rem_euclid(n),
        Wrap::ClampToEdge => i.clamp(0, n - 1),
        Wrap::MirroredRepeat => {
            let p = i.rem_euclid(2 * n);
            if p < n {
                p
            } else {
                2 * n - 1 - p
            }
        }
    };
    r as usize
}

/// Bilinear sample of level `level` at texture coordinate `uv` ((0, 0) is
/// the top-left corner of the image, as in glTF). Non-finite coordinates
/// sample texel 0. `level` must be below `tex.level_count()`.
pub fn sample_bilinear(tex: &Texture, level: usize, uv: Vec2) -> Vec4 {
    let (width, height, texels) = tex.level(level);
    let uv = if uv.is_finite() { uv } else { Vec2::ZERO };
    // Reduce the coordinate by the wrap's period first, so that huge
    // coordinates keep their fraction and the integer texel fits an i64.
    let reduce = |c: f32, mode: Wrap| match mode {
        Wrap::Repeat => (c as f64).rem_euclid(1.0),
        Wrap::MirroredRepeat => (c as f64).rem_euclid(2.0),
        Wrap::ClampToEdge => (c as f64).clamp(-1.0, 2.0),
    };
    let x = reduce(uv.x, tex.wrap_u) * width as f64 - 0.5;
    let y = reduce(uv.y, tex.wrap_v) * height as f64 - 0.5;
    let (x0, y0) = (x.floor(), y.floor());
    let (fx, fy) = ((x - x0) as f32, (y - y0) as f32);
    let (x0, y0) = (x0 as i64, y0 as i64);
    let at = |xi: i64, yi: i64| {
        let xi = wrap(xi, width, tex.wrap_u);
        let yi = wrap(yi, height, tex.wrap_v);
        texels[yi * width as usize + xi]
    };
    let top = at(x0, y0).lerp(at(x0 + 1, y0), fx);
    let bottom = at(x0, y0 + 1).lerp(at(x0 + 1, y0 + 1), fx);
    top.lerp(bottom, fy)
}

/// Level of detail of a pixel whose texture coordinate has screen
/// derivatives `d` (rule 1).
pub fn texture_lod(tex: &Texture, d: UvDerivatives) -> f32 {
    let size = Vec2::new(tex.width as f32, tex.height as f32);
    let (ex, ey) = (d.dx * size, d.dy * size);
    let lx = ex.dot(ex).sqrt();
    let ly = ey.dot(ey).sqrt();
    let max_lod = (tex.level_count() - 1) as f32;
    if !(lx.is_finite() && ly.is_finite()) {
        return max_lod;
    }
    let rho = lx.max(ly);
    if rho > 1.0 {
        rho.log2().min(max_lod)
    } else {
        0.0
    }
}

/// Trilinear sample at `uv` for a pixel whose texture coordinate has
/// screen derivatives `d` (rules 1 to 3).
pub fn sample_trilinear(tex: &Texture, uv: Vec2, d: UvDerivatives) -> Vec4 {
    if tex.mips.is_empty() {
        return sample_bilinear(tex, 0, uv);
    }
    let lod = texture_lod(tex, d);
    let l0 = lod.floor();
    let f = lod - l0;
    let k = l0 as usize;
    let a = sample_bilinear(tex, k, uv);
    if f > 0.0 {
        a.lerp(sample_bilinear(tex, k + 1, uv), f)
    } else {
        a
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::scene::MipLevel;

    /// A 2x2 texture of four distinct texels: t0 t1 / t2 t3.
    fn two_by_two(wrap_u: Wrap, wrap_v: Wrap) -> Texture {
        let texels = vec![
            Vec4::new(1.0, 0.0, 0.0, 1.0),
            Vec4::new(0.0, 1.0, 0.0, 0.5),
            Vec4::new(0.0, 0.0, 1.0, 0.25),
            Vec4::new(1.0, 1.0, 1.0, 0.0),
        ];
        Texture::base_only("t", 2, 2, texels, wrap_u, wrap_v)
    }

    fn near(a: Vec4, b: Vec4) -> bool {
        // 1e-6: each weight is a dyadic fraction (0.25, 0.5, 0.75) of texels
        // in {0, 0.25, 0.5, 1}, so the lerps are exact but for the last
        // rounding of a product; a wrong weight is off by 0.06 at least.
        (a - b).abs().max_element() <= 1e-6
    }

    #[test]
    fn wrap_modes_fold_indices_as_gltf_says() {
        // Repeat: modulo; clamp: to the edge; mirrored: 0 1 2 3 | 3 2 1 0 | 0 1.
        let cases: [(i64, [usize; 3]); 8] = [
            (-5, [3, 0, 3]),
            (-1, [3, 0, 0]),
            (0, [0, 0, 0]),
            (3, [3, 3, 3]),
            (4, [0, 3, 3]),
            (5, [1, 3, 2]),
            (7, [3, 3, 0]),
            (8, [0, 3, 0]),
        ];
        for (i, [r, c, m]) in cases {
            assert_eq!(wrap(i, 4, Wrap::Repeat), r, "repeat {i}");
            assert_eq!(wrap(i, 4, Wrap::ClampToEdge), c, "clamp {i}");
            assert_eq!(wrap(i, 4, Wrap::MirroredRepeat), m, "mirrored {i}");
        }
    }

    #[test]
    fn bilinear_weights_are_the_distances_to_texel_centres() {
        let t = two_by_two(Wrap::ClampToEdge, Wrap::ClampToEdge);
        let [t0, t1, t2, t3] = [t.texels[0], t.texels[1], t.texels[2], t.texels[3]];
        // Texel centres at (i + 0.5) / size: a centre reads its texel alone.
        assert!(near(sample_bilinear(&t, 0, Vec2::new(0.25, 0.25)), t0));
        assert!(near(sample_bilinear(&t, 0, Vec2::new(0.75, 0.25)), t1));
        assert!(near(sample_bilinear(&t, 0, Vec2::new(0.25, 0.75)), t2));
        // A quarter of the way from t0's centre to t1's, along u only, then v only.
        let u = sample_bilinear(&t, 0, Vec2::new(0.375, 0.25));
        assert!(near(u, 0.75 * t0 + 0.25 * t1), "{u}");
        let v = sample_bilinear(&t, 0, Vec2::new(0.25, 0.375));
        assert!(near(v, 0.75 * t0 + 0.25 * t2), "{v}");
        // Both: the product of the two weights.
        let uv = sample_bilinear(&t, 0, Vec2::new(0.375, 0.625));
        let expect = 0.75 * 0.25 * t0 + 0.25 * 0.25 * t1 + 0.75 * 0.75 * t2 + 0.25 * 0.75 * t3;
        assert!(near(uv, expect), "{uv} vs {expect}");
        // Clamped: the edge texel beyond the last centre.
        assert!(near(sample_bilinear(&t, 0, Vec2::new(0.0, 0.0)), t0));
        assert!(near(sample_bilinear(&t, 0, Vec2::new(1.0, 0.25)), t1));
        assert!(near(sample_bilinear(&t, 0, Vec2::new(-7.0, 0.25)), t0));
    }

    #[test]
    fn bilinear_wraps_each_axis_by_its_own_mode() {
        let [t0, t1, t2, _] = two_by_two(Wrap::Repeat, Wrap::Repeat).texels[..] else {
            unreachable!()
        };
        // Repeat along u: u = 0 lies halfway between the last texel and the first.
        let r = two_by_two(Wrap::Repeat, Wrap::ClampToEdge);
        assert!(near(
            sample_bilinear(&r, 0, Vec2::new(0.0, 0.25)),
            0.5 * (t0 + t1)
        ));
        // A whole period away is the same sample, even far out (huge
        // coordinates keep their fraction: 1e6 + 0.25 is exact in f32).
        let far = sample_bilinear(&r, 0, Vec2::new(1.0e6 + 0.25, 0.25));
        assert!(near(far, t0), "{far}");
        // Clamp along v of the same texture: v = 0 is the top row alone.
        assert!(near(sample_bilinear(&r, 0, Vec2::new(0.25, 0.0)), t0));
        // Mirrored along v: -0.25 mirrors 0.25, and 1.25 mirrors 0.75.
        let m = two_by_two(Wrap::ClampToEdge, Wrap::MirroredRepeat);
        assert!(near(sample_bilinear(&m, 0, Vec2::new(0.25, -0.25)), t0));
        assert!(near(sample_bilinear(&m, 0, Vec2::new(0.25, 1.25)), t2));
        // Mirrored, at v = 1 the edge is its own mirror: the bottom row.
        assert!(near(sample_bilinear(&m, 0, Vec2::new(0.25, 1.0)), t2));
        // A non-finite coordinate samples as (0, 0).
        for bad in [f32::NAN, f32::INFINITY, f32::NEG_INFINITY] {
            let s = sample_bilinear(&r, 0, Vec2::new(bad, 0.75));
            assert!(near(s, sample_bilinear(&r, 0, Vec2::ZERO)), "{bad}: {s}");
        }
    }

    /// An 8x8 texture whose levels are constant colours, one per level
    /// (level k's red channel is k), so a sample names the levels it read.
    fn levels() -> Texture {
        let mut t = Texture::base_only(
            "levels",
            8,
            8,
            vec![Vec4::new(0.0, 1.0, 0.0, 1.0); 64],
            Wrap::Repeat,
            Wrap::Repeat,
        );
        t.mips = (1..4)
            .map(|k| {
                let n = 8 >> k;
                MipLevel {
                    width: n,
                    height: n,
                    texels: vec![Vec4::new(k as f32, 1.0, 0.0, 1.0); (n * n) as usize],
                }
            })
            .collect();
        t
    }

    fn d(dx: Vec2, dy: Vec2) -> UvDerivatives {
        UvDerivatives { dx, dy }
    }

    #[test]
    fn lod_is_log2_of_the_longer_footprint_in_texels() {
        let t = levels();
        let lod = |dx: Vec2, dy: Vec2| texture_lod(&t, d(dx, dy));
        // One texel per pixel or less: the base level.
        assert_eq!(lod(Vec2::new(1.0 / 8.0, 0.0), Vec2::ZERO), 0.0);
        assert_eq!(lod(Vec2::new(0.01, 0.0), Vec2::new(0.0, 0.02)), 0.0);
        // Two texels along x: level 1; four along y wins over one along x.
        assert_eq!(lod(Vec2::new(2.0 / 8.0, 0.0), Vec2::ZERO), 1.0);
        assert_eq!(lod(Vec2::new(1.0 / 8.0, 0.0), Vec2::new(0.0, 0.5)), 2.0);
        assert_eq!(lod(Vec2::ZERO, Vec2::new(0.5, 0.0)), 2.0);
        // The footprint's length, not a component: (3, 4) texels is 5.
        let l = lod(Vec2::new(3.0 / 8.0, 4.0 / 8.0), Vec2::ZERO);
        assert!((l - 5f32.log2()).abs() <= 1e-6, "{l}");
        let l = lod(Vec2::ZERO, Vec2::new(-3.0 / 8.0, -4.0 / 8.0));
        assert!((l - 5f32.log2()).abs() <= 1e-6, "{l}");
        // Past the coarsest level, and non-finite footprints: the coarsest.
        assert_eq!(lod(Vec2::new(100.0, 0.0), Vec2::ZERO), 3.0);
        assert_eq!(lod(Vec2::new(f32::INFINITY, 0.0), Vec2::ZERO), 3.0);
        assert_eq!(lod(Vec2::ZERO, Vec2::new(0.0, f32::NAN)), 3.0);
    }

    #[test]
    fn trilinear_blends_the_two_levels_around_the_lod() {
        let t = levels();
        let uv = Vec2::new(0.3, 0.6);
        let red = |dx: Vec2| sample_trilinear(&t, uv, d(dx, Vec2::ZERO)).x;
        // Whole levels read one level.
        assert_eq!(red(Vec2::new(1.0 / 8.0, 0.0)), 0.0);
        assert_eq!(red(Vec2::new(2.0 / 8.0, 0.0)), 1.0);
        assert_eq!(red(Vec2::new(8.0 / 8.0, 0.0)), 3.0);
        // lod 1.5 (2^1.5 texels): halfway between levels 1 and 2.
        let r = red(Vec2::new(2f32.powf(1.5) / 8.0, 0.0));
        assert!((r - 1.5).abs() <= 1e-5, "{r}");
        // lod log2(3) = 1.585: 58.5% of the way to level 2.
        let r = red(Vec2::new(3.0 / 8.0, 0.0));
        assert!((r - 3f32.log2()).abs() <= 1e-5, "{r}");
        // Without a chain, the base level whatever the footprint.
        let mut base = t.clone();
        base.mips.clear();
        let s = sample_trilinear(&base, uv, d(Vec2::new(100.0, 0.0), Vec2::ZERO));
        assert_eq!(s, Vec4::new(0.0, 1.0, 0.0, 1.0));
    }
}
