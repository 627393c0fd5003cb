//! The one type that crosses from the fragment stage to the compositor.

use bytemuck::{Pod, Zeroable};

/// A shaded fragment: what every compositing strategy consumes.
///
/// `color` is the premultiplied emitted colour (linear RGB, already
/// multiplied by the opacity), `opacity` the per-channel opacity in [0, 1]
/// (per channel so that tinted absorption works). Fragments are ordered by
/// [`Fragment::key`]: depth first, then primitive id, identically in every
/// strategy and on both back ends.
#[repr(C)]
#[derive(Clone, Copy, Debug, Default, PartialEq, Pod, Zeroable)]
pub struct Fragment {
    /// Premultiplied linear RGB.
    pub color: [f32; 3],
    /// Depth in [0, 1] (Vulkan convention: 0 at the near plane).
    pub depth: f32,
    /// Per-channel opacity in [0, 1].
    pub opacity: [f32; 3],
    /// Primitive id: the triangle's index in submission order over the scene.
    pub prim: u32,
}

/// Sort key from a depth in [0, 1] and a primitive id. For non-negative
/// floats the IEEE bit pattern orders like the value, so the key orders by
/// depth and breaks ties by primitive id.
#[inline]
pub fn sort_key(depth: f32, prim: u32) -> u64 {
    // -0.0 would sort above every positive depth: canonicalise to +0.0.
    let d = if depth <= 0.0 { 0.0f32 } else { depth };
    ((d.to_bits() as u64) << 32) | prim as u64
}

impl Fragment {
    /// The (depth, primitive id) order key.
    #[inline]
    pub fn key(&self) -> u64 {
        sort_key(self.depth, self.prim)
    }
}
