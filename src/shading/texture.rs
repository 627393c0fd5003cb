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
