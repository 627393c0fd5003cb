//! Multi-layer alpha blending's per-pixel logic (Salvi & Vaidyanathan,
//! "Multi-layer Alpha Blending", I3D 2014), on the CPU and mirrored in
//! `gpu/shaders/mlab.wgsl`.
//!
//! A pixel keeps at most K layers sorted by (depth, primitive id) key, each
//! a premultiplied colour and a per-channel transmittance. Fragments are
//! inserted in the order they arrive (primitive order: what a
//! rasterizer-ordered view guarantees). When an insertion makes K + 1
//! layers, the two farthest are merged into one (the paper's section 3,
//! "compression"): the nearer layer's key and
//!
//! ```text
//! colour        = C_near + T_near * C_far
//! transmittance = T_near * T_far          (per channel)
//! ```
//!
//! i.e. the far layer composited under the near one, as `composite::under`
//! does. The paper's text was not found through the search tool (only its
//! abstract, at software.intel.com); the formula is checked against the
//! adaptation in PixelSyncOIT by Neuhauser & Kern (`multiLayerAlphaBlending`
//! in its MLAB gather shaders: "mergedColor.rgb = src.rgb + dst.rgb *
//! src.a; mergedColor.a = src.a * dst.a // Transmittance; merge.depth =
//! list[MAX-1].depth", where `a` holds the transmittance), which cites the
//! paper. The paper's layers start as empty entries at infinite depth with
//! transmittance 1, so merging happens only once K real layers exist; a
//! count of layers gives the same result without the empty entries.
//!
//! Where a pixel never has more than K fragments nothing merges, and
//! [`resolve`] composites the layers with the same multiplies and adds as
//! the A-buffer's `under`: the images agree bit for bit. Fragments that
//! arrive front to back make K = 1 exact too: each merge is then one
//! `under` step in depth order.

use super::operators::Accum;
use crate::fragment::Fragment;
use glam::Vec3;

/// One layer: its sort key, premultiplied colour and per-channel transmittance.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Layer {
    /// (depth bits, primitive) key of the nearest fragment merged into it.
    pub key: u64,
    /// Premultiplied colour.
    pub color: Vec3,
    /// Per-channel transmittance.
    pub transmittance: Vec3,
}

/// Bytes of one layer in the CPU's storage (`u64` key, two `Vec3`).
pub const BYTES_PER_LAYER: u64 = 32;

impl Layer {
    /// An unused layer.
    pub const EMPTY: Layer = Layer {
        key: u64::MAX,
        color: Vec3::ZERO,
        transmittance: Vec3::ONE,
    };

    /// A fragment as a layer of its own.
    #[inline]
    pub fn of(key: u64, f: &Fragment) -> Layer {
        Layer {
            key,
            color: Vec3::from(f.color),
            transmittance: Vec3::ONE - Vec3::from(f.opacity),
        }
    }
}

/// The merge of two adjacent layers, `near` in front of `far` (the
/// paper's compression step; see the module docs).
#[inline]
pub fn merge(near: Layer, far: Layer) -> Layer {
    Layer {
        key: near.key,
        color: near.transmittance * far.color + near.color,
        transmittance: near.transmittance * far.transmittance,
    }
}

/// Inserts `new` into the `len` sorted layers of `layers` (capacity
/// `layers.len()` = K, at least 1). Returns whether the two farthest were
/// merged (the insertion made K + 1 layers).
#[inline]
pub fn insert(layers: &mut [Layer], len: &mut usize, new: Layer) -> bool {
    let k = layers.len();
    let p = layers[..*len].partition_point(|l| l.key < new.key);
    if *len < k {
        layers.copy_within(p..*len, p + 1);
        layers[p] = new;
        *len += 1;
        return false;
    }
    // K + 1 layers: 0..p, new, p..K; the farthest two are the K-th and
    // the (K+1)-th of that list.
    let last = layers[k - 1];
    if p == k {
        layers[k - 1] = merge(last, new);
    } else {
        layers.copy_within(p..k - 1, p + 1);
        layers[p] = new;
        layers[k - 1] = merge(layers[k - 1], last);
    }
    true
}

/// Composites the layers front to back (`under`, layer by layer).
#[inline]
pub fn resolve(layers: &[Layer]) -> Accum {
    let mut acc = Accum::CLEAR;
    for l in layers {
        acc = Accum {
            color: acc.transmittance * l.color + acc.color,
            transmittance: acc.transmittance * l.transmittance,
        };
        if acc.is_opaque() {
            break;
        }
    }
    acc
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::composite::abuffer::resolve_fragments;

    fn frag(d: f32, prim: u32, c: [f32; 3], a: [f32; 3]) -> Fragment {
        Fragment {
            color: [c[0] * a[0], c[1] * a[1], c[2] * a[2]],
            depth: d,
            opacity: a,
            prim,
        }
    }

    fn run(k: usize, frags: &[Fragment]) -> (Accum, u32) {
        let mut layers = vec![Layer::EMPTY; k];
        let mut len = 0;
        let mut merges = 0;
        for f in frags {
            merges += u32::from(insert(&mut layers, &mut len, Layer::of(f.key(), f)));
        }
        (resolve(&layers[..len]), merges)
    }

    /// A full list takes a fragment in front of its layers: the layers
    /// behind shift back one place and the two farthest merge (the new
    /// one is never written over a kept layer).
    #[test]
    fn insertion_into_a_full_list_shifts_then_merges_the_farthest() {
        let l = |d: f32, prim: u32| {
            let f = frag(d, prim, [d, 1.0 - d, 0.5], [0.3, 0.4, 0.5]);
            Layer::of(f.key(), &f)
        };
        let (near, mid, far) = (l(0.1, 0), l(0.5, 1), l(0.9, 2));
        let mut layers = vec![Layer::EMPTY; 2];
        let mut len = 0;
        assert!(!insert(&mut layers, &mut len, far));
        assert!(!insert(&mut layers, &mut len, mid));
        assert_eq!((len, layers[0], layers[1]), (2, mid, far));
        assert!(insert(&mut layers, &mut len, near));
        assert_eq!(len, 2);
        assert_eq!(layers[0], near);
        assert_eq!(layers[1], merge(mid, far));
        // Behind every layer: merged into the farthest.
        let mut layers = vec![mid, far];
        let mut len = 2;
        let back = l(0.95, 3);
        assert!(insert(&mut layers, &mut len, back));
        assert_eq!((layers[0], layers[1]), (mid, merge(far, back)));
    }

    #[test]
    fn within_k_layers_it_is_the_abuffer_bit_for_bit() {
        let frags = [
            frag(0.7, 0, [1.0, 0.0, 0.0], [0.5, 0.4, 0.3]),
            frag(0.2, 1, [0.0, 1.0, 0.0], [0.3, 0.3, 0.3]),
            frag(0.5, 2, [0.0, 0.0, 1.0], [0.9, 0.2, 0.6]),
        ];
        let (acc, merges) = run(3, &frags);
        assert_eq!(merges, 0);
        assert_eq!(acc, resolve_fragments(&mut frags.to_vec()));
    }

    #[test]
    fn overflow_merges_the_two_farthest() {
        // Red (far), then green (near), then blue (middle), K = 2: blue's
        // insertion merges red under blue; green stays a layer of its own.
        let (r, g, b) = (
            frag(0.9, 0, [1.0, 0.0, 0.0], [0.5; 3]),
            frag(0.1, 1, [0.0, 1.0, 0.0], [0.5; 3]),
            frag(0.5, 2, [0.0, 0.0, 1.0], [0.5; 3]),
        );
        let (acc, merges) = run(2, &[r, g, b]);
        assert_eq!(merges, 1);
        // Everything in depth order happens to be exact here: the merge of
        // the two farthest is the under of them.
        let exact = resolve_fragments(&mut [r, g, b]);
        assert!((acc.color - exact.color).abs().max_element() < 1e-6);
        // Arriving near, far, middle with K = 1: the middle one merges
        // with the near one's merged layer, whose far part was composited
        // before it: the approximation shows.
        let (one, merges) = run(1, &[g, r, b]);
        assert_eq!(merges, 2);
        assert!((one.color - exact.color).abs().max_element() > 0.05);
        // g, then r under it, then b under both: (0.25, 0.5, 0.125), where
        // depth order gives (0.125, 0.5, 0.25).
        assert!(
            (one.color - Vec3::new(0.25, 0.5, 0.125))
                .abs()
                .max_element()
                < 1e-6
        );
        assert!(
            (exact.color - Vec3::new(0.125, 0.5, 0.25))
                .abs()
                .max_element()
                < 1e-6
        );
    }
}
