//! The shared fragment stage: from an interpolated surface point and its
//! material to a [`Fragment`]. Written once here and once in WGSL
//! (`gpu/shaders/`), with the same file and function names.
//!
//! * [`interpolate`]: barycentric weights and the normal of each shading mode.
//! * [`illumination`]: the BRDFs and the sum over lights.
//! * [`lanes`]: the sum over lights for eight fragments of a surface at once.
//! * [`opacity`]: exact and linearised opacity from optical depth.
//! * [`texture`]: trilinear sampling over the mip chain.
//!
//! The stage does not know which back end calls it.

pub mod illumination;
pub mod interpolate;
pub mod lanes;
pub mod opacity;
pub mod texture;

use crate::fragment::Fragment;
use crate::scene::{AlphaMode, Material, Texture};
use glam::{Vec2, Vec3, Vec4};
use interpolate::UvDerivatives;
use opacity::OpacityModel;

pub use illumination::Reflectance;

/// Albedo and alpha at a fragment: base colour factor times vertex colour
/// times the texture (sampled trilinearly, the level picked by the texture
/// coordinate's screen derivatives `duv`).
#[inline]
pub fn surface_albedo(
    material: &Material,
    textures: &[Texture],
    uv: Vec2,
    duv: UvDerivatives,
    vertex_color: Vec4,
) -> Vec4 {
    let mut c = material.base_color * vertex_color;
    if let Some(t) = material.base_color_texture.and_then(|i| textures.get(i)) {
        c *= texture::sample_trilinear(t, uv, duv);
    }
    c
}

/// Whether a fragment of alpha `alpha` survives the material's alpha mode
/// (only `Mask` discards).
#[inline]
pub fn alpha_test(material: &Material, alpha: f32) -> bool {
    match material.alpha_mode {
        AlphaMode::Mask { cutoff } => alpha >= cutoff,
        _ => true,
    }
}

/// Surface radiance towards the viewer: lit, or the albedo for unlit
/// materials; plus emission. Never negative.
#[inline]
pub fn surface_radiance(material: &Material, albedo: Vec3, reflectance: &Reflectance) -> Vec3 {
    let lit = if material.unlit {
        albedo
    } else {
        reflectance.radiance(albedo)
    };
    (lit + material.emissive).max(Vec3::ZERO)
}

/// Path-length factor through a slab seen at `n_dot_v`: `1/|n.v|` clamped
/// to [`opacity::MAX_PATH_FACTOR`].
#[inline]
pub fn path_factor(n_dot_v: f32) -> f32 {
    let c = n_dot_v.abs();
    if c * opacity::MAX_PATH_FACTOR <= 1.0 {
        opacity::MAX_PATH_FACTOR
    } else {
        1.0 / c
    }
}

/// Builds the fragment of a surface of radiance `radiance` and alpha `alpha`.
/// Opaque and masked materials give opacity 1; translucent ones turn their
/// optical depth into opacity with `model`, per channel, and premultiply.
#[inline]
pub fn make_fragment(
    material: &Material,
    model: OpacityModel,
    radiance: Vec3,
    alpha: f32,
    path: f32,
    depth: f32,
    prim: u32,
) -> Fragment {
    let opacity = if material.is_translucent() {
        opacity::slab_opacity(model, alpha, material.absorption, material.thickness, path)
    } else {
        Vec3::ONE
    };
    Fragment {
        color: (radiance * opacity).to_array(),
        depth,
        opacity: opacity.to_array(),
        prim,
    }
}
