//! Depth peeling's per-pixel step. Each pass keeps, per pixel, the nearest
//! fragment whose key is at or above the pixel's lower bound; the bound then
//! moves just past the peeled key. Keys are (depth, primitive id), so
//! coplanar fragments are peeled one after another instead of lost, as they
//! are with Everitt's depth-only comparison.

/// The lower bound a pixel starts from: every key qualifies.
pub const FIRST_BOUND: u64 = 0;

/// Whether a fragment with `key` is a candidate in this pass: at or above the
/// pixel's bound and in front of the opaque surface.
#[inline]
pub fn is_candidate(key: u64, bound: u64, opaque_key: u64) -> bool {
    key >= bound && key < opaque_key
}

/// The bound after peeling `key`: strictly behind it.
#[inline]
pub fn next_bound(key: u64) -> u64 {
    key + 1
}
