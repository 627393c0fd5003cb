//! Mip chains: the reduced levels of a [`Texture`], built once on the host
//! (when a glTF texture is decoded, or by [`Texture::new`] /
//! [`Texture::build_mips`]) and sampled trilinearly by both back ends
//! (`shading::texture`, `gpu/shaders/texture.wgsl`).
//!
//! 1. Level `k` is `max(1, width >> k)` by `max(1, height >> k)` texels
//!    (halved and rounded down, as Vulkan and GL size their levels), down
//!    to 1x1 or [`MAX_MIP_LEVELS`] levels, whichever comes first.
//! 2. Each texel of a level is the box (area) filter of the level above
//!    over the texel's footprint, in linear f32, one axis after the other:
//!    for an even size the footprint is two texels (weights 1/2, so a
//!    constant texture stays bit-for-bit constant); for an odd size `n` it is
//!    `n / (n / 2)` texels wide, up to three of them partly covered, weighted
//!    by the exact overlap. Rejected: dropping the last row or column of an
//!    odd level (shifts the image by up to half a texel per level) and
//!    rounding sizes up (the footprints then overhang the texture).
//! 3. Wrap modes play no part: every footprint lies inside the texture.
//! 4. Memory: a chain adds about a third of the base level's texels (16
//!    bytes each) for a square texture, up to as many again for a strip one
//!    texel high; the host keeps every level and the GPU uploads them all.

use super::Texture;
use glam::Vec4;

/// Most levels a chain has, the base level included: enough for a base of
/// 32768 texels; the GPU's texture descriptor holds this many offsets.
pub const MAX_MIP_LEVELS: usize = 16;

/// One reduced level of a mip chain (level 1 and below; level 0 is the
/// texture's own `texels`).
#[derive(Clone, Debug, PartialEq)]
pub struct MipLevel {
    /// Width in texels.
    pub width: u32,
    /// Height in texels.
    pub height: u32,
    /// Row-major texels, top row first, linear RGBA.
    pub texels: Vec<Vec4>,
}

/// Size of level `k` of a `width x height` texture (rule 1).
pub fn level_size(width: u32, height: u32, k: usize) -> (u32, u32) {
    let half = |n: u32| n.checked_shr(k as u32).unwrap_or(0).max(1);
    (half(width), half(height))
}

/// Number of levels of a full chain for a `width x height` base, the base
/// included (rule 1).
pub fn level_count(width: u32, height: u32) -> usize {
    let largest = width.max(height).max(1);
    (largest.ilog2() as usize + 1).min(MAX_MIP_LEVELS)
}

/// Weights of source texels for destination texel `i` when `n` texels
/// shrink to `m = max(1, n / 2)`: `(first source texel, weights)`. In units
/// of `1/m`, destination texel `i` covers `[i n, (i + 1) n)` and source
/// texel `j` covers `[j m, (j + 1) m)`; the overlaps are integers summing
/// to `n`.
fn footprint(i: usize, n: usize, m: usize) -> (usize, [f32; 3], usize) {
    let (lo, hi) = (i * n, (i + 1) * n);
    let first = lo / m;
    let mut w = [0.0; 3];
    let mut count = 0;
    for (k, wk) in w.iter_mut().enumerate() {
        let j = first + k;
        let (a, b) = (j * m, (j + 1) * m);
        if a >= hi || j >= n {
            break;
        }
        let overlap = b.min(hi) - a.max(lo);
        *wk = overlap as f32 / n as f32;
        count = k + 1;
    }
    (first, w, count)
}

/// Shrinks every row of a `w x h` level to `max(1, w / 2)` texels.
fn reduce_rows(src: &[Vec4], w: usize, h: usize) -> (Vec<Vec4>, usize) {
    let m = (w / 2).max(1);
    let mut out = Vec::with_capacity(m * h);
    for y in 0..h {
        let row = &src[y * w..(y + 1) * w];
        for i in 0..m {
            let (first, wt, count) = footprint(i, w, m);
            let mut acc = row[first] * wt[0];
            for k in 1..count {
                acc += row[first + k] * wt[k];
            }
            out.push(acc);
        }
    }
    (out, m)
}

/// Shrinks every column of a `w x h` level to `max(1, h / 2)` texels.
fn reduce_columns(src: &[Vec4], w: usize, h: usize) -> (Vec<Vec4>, usize) {
    let m = (h / 2).max(1);
    let mut out = Vec::with_capacity(w * m);
    for i in 0..m {
        let (first, wt, count) = footprint(i, h, m);
        for x in 0..w {
            let mut acc = src[first * w + x] * wt[0];
            for k in 1..count {
                acc += src[(first + k) * w + x] * wt[k];
            }
            out.push(acc);
        }
    }
    (out, m)
}

/// The next level of a `width x height` level (rule 2).
pub fn reduce(width: u32, height: u32, texels: &[Vec4]) -> MipLevel {
    let (w, h) = (width as usize, height as usize);
    let (rows, mw) = if w > 1 {
        reduce_rows(texels, w, h)
    } else {
        (texels.to_vec(), w)
    };
    let (texels, mh) = if h > 1 {
        reduce_columns(&rows, mw, h)
    } else {
        (rows, h)
    };
    MipLevel {
        width: mw as u32,
        height: mh as u32,
        texels,
    }
}

/// The levels below the base of a full chain (empty for a 1x1 texture or
/// one whose texel count does not match its size, which validation rejects).
pub fn build_chain(width: u32, height: u32, texels: &[Vec4]) -> Vec<MipLevel> {
    if width == 0 || height == 0 || texels.len() != width as usize * height as usize {
        return Vec::new();
    }
    let n = level_count(width, height);
    let mut chain: Vec<MipLevel> = Vec::with_capacity(n - 1);
    for _ in 1..n {
        let next = match chain.last() {
            Some(l) => reduce(l.width, l.height, &l.texels),
            None => reduce(width, height, texels),
        };
        chain.push(next);
    }
    chain
}

impl Texture {
    /// A texture with its full mip chain (sampled trilinearly).
    pub fn new(
        name: impl Into<String>,
        width: u32,
        height: u32,
        texels: Vec<Vec4>,
        wrap_u: super::Wrap,
        wrap_v: super::Wrap,
    ) -> Texture {
        let mut t = Texture::base_only(name, width, height, texels, wrap_u, wrap_v);
        t.build_mips();
        t
    }

    /// A texture without a mip chain (sampled from the base level; glTF's
    /// `NEAREST` / `LINEAR` minification filters).
    pub fn base_only(
        name: impl Into<String>,
        width: u32,
        height: u32,
        texels: Vec<Vec4>,
        wrap_u: super::Wrap,
        wrap_v: super::Wrap,
    ) -> Texture {
        Texture {
            name: name.into(),
            width,
            height,
            texels,
            wrap_u,
            wrap_v,
            mips: Vec::new(),
        }
    }

    /// Rebuilds the mip chain from the base level (after editing `texels`).
    pub fn build_mips(&mut self) {
        self.mips = build_chain(self.width, self.height, &self.texels);
    }

    /// Number of levels sampled, the base included (1 without a chain).
    pub fn level_count(&self) -> usize {
        1 + self.mips.len()
    }

    /// Level `k` as (width, height, texels); `k = 0` is the base.
    /// `k` must be below [`level_count`](Self::level_count).
    pub fn level(&self, k: usize) -> (u32, u32, &[Vec4]) {
        match k {
            0 => (self.width, self.height, &self.texels),
            _ => {
                let l = &self.mips[k - 1];
                (l.width, l.height, &l.texels)
            }
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::scene::Wrap;

    fn tex(w: u32, h: u32, f: impl Fn(u32, u32) -> Vec4) -> Texture {
        let texels = (0..w * h).map(|i| f(i % w, i / w)).collect();
        Texture::new("t", w, h, texels, Wrap::Repeat, Wrap::Repeat)
    }

    #[test]
    fn sizes_halve_rounding_down_to_one() {
        let t = tex(13, 4, |_, _| Vec4::ONE);
        let sizes: Vec<_> = t.mips.iter().map(|l| (l.width, l.height)).collect();
        assert_eq!(sizes, [(6, 2), (3, 1), (1, 1)]);
        for (k, l) in t.mips.iter().enumerate() {
            assert_eq!(level_size(13, 4, k + 1), (l.width, l.height));
            assert_eq!(l.texels.len(), (l.width * l.height) as usize);
        }
        assert_eq!(tex(1, 1, |_, _| Vec4::ONE).mips.len(), 0);
        assert_eq!(level_count(1 << 20, 1), MAX_MIP_LEVELS);
    }

    #[test]
    fn constant_texture_has_a_constant_chain() {
        let c = Vec4::new(0.3, 0.7, 0.123_456_7, 0.9);
        // Even sizes: two-texel averages of equal values are exact.
        for l in &tex(64, 32, |_, _| c).mips {
            assert!(l.texels.iter().all(|&t| t == c), "{}x{}", l.width, l.height);
        }
        // Odd sizes: weights like 5/11 are rounded to f32, so the sum is
        // within a few ulps of the constant.
        for l in &tex(11, 7, |_, _| c).mips {
            for t in &l.texels {
                assert!((*t - c).abs().max_element() < 1e-6, "{t} {c}");
            }
        }
    }

    #[test]
    fn checker_two_by_two_reduces_to_its_mean() {
        let (a, b) = (
            Vec4::new(1.0, 0.0, 0.25, 1.0),
            Vec4::new(0.0, 1.0, 0.75, 0.5),
        );
        let t = tex(2, 2, |x, y| if (x + y) % 2 == 0 { a } else { b });
        assert_eq!(t.mips.len(), 1);
        assert_eq!(t.mips[0].texels, vec![(a + b) * 0.5]);
    }

    #[test]
    fn odd_sizes_weigh_by_exact_overlap_and_keep_the_mean() {
        // 3 -> 1: each texel weighs 1/3.
        let t = tex(3, 1, |x, _| Vec4::splat(x as f32));
        assert!((t.mips[0].texels[0] - Vec4::ONE).abs().max_element() < 1e-6);
        // 5 -> 2: texel 0 covers [0, 2.5): weights 2/5, 2/5, 1/5.
        assert_eq!(footprint(0, 5, 2), (0, [0.4, 0.4, 0.2], 3));
        assert_eq!(footprint(1, 5, 2), (2, [0.2, 0.4, 0.4], 3));
        // The box filter keeps the mean of any texture.
        let t = tex(9, 5, |x, y| Vec4::splat((x * 7 + y * 3) as f32 % 5.0));
        let mean = |v: &[Vec4]| v.iter().copied().sum::<Vec4>() / v.len() as f32;
        let m0 = mean(&t.texels);
        for l in &t.mips {
            assert!((mean(&l.texels) - m0).abs().max_element() < 1e-4);
        }
    }

    #[test]
    fn bad_sizes_build_no_chain() {
        assert!(build_chain(4, 4, &[Vec4::ONE; 3]).is_empty());
        assert!(build_chain(0, 4, &[]).is_empty());
    }
}
