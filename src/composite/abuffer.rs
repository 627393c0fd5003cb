//! The A-buffer's per-pixel resolve: sort every fragment of the pixel by
//! (depth, primitive id) and composite front to back, exactly.
//!
//! Storage on the CPU is one `u64` per fragment: depth bits in the high
//! half and the index of the screen triangle in the low half (screen
//! triangles are numbered in primitive order, so this orders exactly like
//! (depth, primitive id)). The fragment is shaded after sorting.

use super::operators::{under, Accum};
use crate::fragment::Fragment;

/// Bytes of fragment storage per fragment on the CPU.
pub const BYTES_PER_FRAGMENT: u64 = 8;

/// Sorts a pixel's keys and composites the fragments `shade` returns for
/// them, front to back, stopping once nothing behind can show.
#[inline]
pub fn resolve(keys: &mut [u64], shade: impl FnMut(u64) -> Fragment) -> Accum {
    keys.sort_unstable();
    resolve_sorted(keys, shade)
}

/// [`resolve`] of keys already in ascending order (the CPU A-buffer sorts
/// a tile's pixels in a pass of its own, to time it).
#[inline]
pub fn resolve_sorted(keys: &[u64], mut shade: impl FnMut(u64) -> Fragment) -> Accum {
    debug_assert!(keys.windows(2).all(|w| w[0] <= w[1]), "keys not sorted");
    let mut acc = Accum::CLEAR;
    for &k in keys.iter() {
        acc = under(acc, &shade(k));
        if acc.is_opaque() {
            break;
        }
    }
    acc
}

/// Resolve of already-shaded fragments (for tests and the GPU's reference):
/// sorted by [`Fragment::key`], composited front to back.
pub fn resolve_fragments(frags: &mut [Fragment]) -> Accum {
    frags.sort_by_key(Fragment::key);
    frags.iter().fold(Accum::CLEAR, under)
}
