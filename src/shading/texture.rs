//! Texture sampling: bilinear, texel centres at +0.5, wrap modes per axis.
//! No mipmapping (minified textures alias; documented in the README).
//!
//! Mirrored in `gpu/shaders/texture.wgsl`.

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

/// Bilinear sample at texture coordinate `uv` ((0, 0) is the top-left
/// corner of the image, as in glTF). Non-finite coordinates sample texel 0.
pub fn sample_bilinear(tex: &Texture, uv: Vec2) -> Vec4 {
    let uv = if uv.is_finite() { uv } else { Vec2::ZERO };
    // Reduce the coordinate by the wrap's period first, so that huge
    // coordinates keep their fraction and the integer texel fits an i64.
    let reduce = |c: f32, mode: Wrap| match mode {
        Wrap::Repeat => (c as f64).rem_euclid(1.0),
        Wrap::MirroredRepeat => (c as f64).rem_euclid(2.0),
        Wrap::ClampToEdge => (c as f64).clamp(-1.0, 2.0),
    };
    let x = reduce(uv.x, tex.wrap_u) * tex.width as f64 - 0.5;
    let y = reduce(uv.y, tex.wrap_v) * tex.height as f64 - 0.5;
    let (x0, y0) = (x.floor(), y.floor());
    let (fx, fy) = ((x - x0) as f32, (y - y0) as f32);
    let (x0, y0) = (x0 as i64, y0 as i64);
    let at = |xi: i64, yi: i64| {
        let xi = wrap(xi, tex.width, tex.wrap_u);
        let yi = wrap(yi, tex.height, tex.wrap_v);
        tex.texels[yi * tex.width as usize + xi]
    };
    let top = at(x0, y0).lerp(at(x0 + 1, y0), fx);
    let bottom = at(x0, y0 + 1).lerp(at(x0 + 1, y0 + 1), fx);
    top.lerp(bottom, fy)
}
