//! The over and under operators on premultiplied colour with per-channel
//! opacity: one line each. Plain multiply and add, not `mul_add`: without
//! an FMA target feature `mul_add` is a slow library call, and the GPU is
//! free to fuse either way (the CPU/GPU tolerance covers it).

use crate::fragment::Fragment;
use glam::Vec3;

/// A pixel being composited: premultiplied colour so far and the
/// per-channel transmittance of everything composited.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Accum {
    /// Premultiplied colour.
    pub color: Vec3,
    /// Per-channel transmittance in [0, 1].
    pub transmittance: Vec3,
}

impl Accum {
    /// Nothing composited yet.
    pub const CLEAR: Accum = Accum {
        color: Vec3::ZERO,
        transmittance: Vec3::ONE,
    };

    /// Whether nothing behind can show any more (transmittance exactly 0).
    #[inline]
    pub fn is_opaque(&self) -> bool {
        self.transmittance == Vec3::ZERO
    }
}

/// Front to back: `acc.color += acc.T * f.color; acc.T *= 1 - f.opacity`.
#[inline]
pub fn under(acc: Accum, f: &Fragment) -> Accum {
    let (c, a) = (Vec3::from(f.color), Vec3::from(f.opacity));
    Accum {
        color: acc.transmittance * c + acc.color,
        transmittance: acc.transmittance * (Vec3::ONE - a),
    }
}

/// Back to front: `dst.color = f.color + (1 - f.opacity) * dst.color`
/// (and the transmittance multiplies the same way).
#[inline]
pub fn over(f: &Fragment, dst: Accum) -> Accum {
    let (c, a) = (Vec3::from(f.color), Vec3::from(f.opacity));
    let t = Vec3::ONE - a;
    Accum {
        color: t * dst.color + c,
        transmittance: t * dst.transmittance,
    }
}

/// The final pixel: `acc` in front of `base` (premultiplied RGBA). With
/// per-channel transmittance the alpha is `1 - mean(T) * (1 - base.a)`.
#[inline]
pub fn finish(acc: Accum, base: [f32; 4]) -> [f32; 4] {
    let c = acc.transmittance * Vec3::new(base[0], base[1], base[2]) + acc.color;
    let t = (acc.transmittance.x + acc.transmittance.y + acc.transmittance.z) / 3.0;
    [c.x, c.y, c.z, 1.0 - t * (1.0 - base[3])]
}

/// [`finish`] for the painters, whose accumulator already holds the base
/// colour (they start from it): only the alpha is derived.
#[inline]
pub fn finish_over(acc: Accum, base_alpha: f32) -> [f32; 4] {
    let t = (acc.transmittance.x + acc.transmittance.y + acc.transmittance.z) / 3.0;
    [
        acc.color.x,
        acc.color.y,
        acc.color.z,
        1.0 - t * (1.0 - base_alpha),
    ]
}

/// The accumulator a painter starts from: the base colour, nothing composited.
#[inline]
pub fn painter_start(base: [f32; 4]) -> Accum {
    Accum {
        color: Vec3::new(base[0], base[1], base[2]),
        transmittance: Vec3::ONE,
    }
}
