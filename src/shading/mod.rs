//! The shared fragment stage: from an interpolated surface point and its
//! material to a [`Fragment`]. Written once here and once in WGSL
//! (`gpu/shaders/`), with the same file and function names.
//!
//! * [`interpolate`]: barycentric weights and the normal of each shading mode.
//! * [`illumination`]: the BRDFs and the sum over lights.
//! * [`lanes`]: the sum over lights for eight fragments of a surface at once.
//! * [`simd`]: the eight lanes in SIMD registers, one implementation per instruction set.
//! * [`transcendental`]: `pow`, `exp`, `log2`, `exp2` in `f32` operations, for one value and eight lanes alike.
//! * [`opacity`]: exact and linearised opacity from optical depth.
//! * [`texture`]: trilinear sampling over the mip chain.
//!
//! The stage does not know which back end calls it.

pub mod illumination;
pub mod interpolate;
pub mod lanes;
pub mod opacity;
pub mod simd;
pub mod texture;
pub mod transcendental;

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

#[cfg(test)]
mod tests {
    use super::*;

    /// `1/|n.v|`, capped at [`opacity::MAX_PATH_FACTOR`] where the view
    /// grazes (`|n.v| <= 1/16`), the same from either side.
    #[test]
    fn path_factor_is_the_inverse_cosine_capped() {
        for (c, want) in [
            (1.0f32, 1.0f32),
            (0.5, 2.0),
            (-0.5, 2.0),
            (0.25, 4.0),
            (0.1, 10.0),
            (1.0 / 16.0, 16.0),
            (0.05, 16.0),
            (0.0, 16.0),
            (-0.01, 16.0),
        ] {
            let got = path_factor(c);
            assert!(
                (got - want).abs() <= 1e-6 * want,
                "n.v = {c}: {got}, want {want}"
            );
        }
        assert_eq!(opacity::MAX_PATH_FACTOR, 16.0);
    }

    /// Base colour times vertex colour, channel by channel; no texture.
    #[test]
    fn albedo_is_base_colour_times_vertex_colour() {
        let m = Material {
            base_color: Vec4::new(0.5, 0.8, 1.0, 0.6),
            ..Material::default()
        };
        let a = surface_albedo(
            &m,
            &[],
            Vec2::ZERO,
            UvDerivatives::default(),
            Vec4::new(0.5, 0.25, 0.2, 0.5),
        );
        assert_eq!(a, Vec4::new(0.25, 0.2, 0.2, 0.3));
    }

    /// Lit radiance is `albedo * diffuse + specular`, plus emission, and
    /// never negative; unlit radiance is the albedo plus emission.
    #[test]
    fn radiance_adds_emission_and_is_never_negative() {
        let refl = Reflectance {
            diffuse: Vec3::new(0.5, 1.0, 2.0),
            specular: Vec3::new(0.125, 0.0, 0.25),
        };
        let lit = Material {
            emissive: Vec3::new(0.25, 0.5, 0.0),
            ..Material::default()
        };
        let albedo = Vec3::new(0.5, 0.25, 0.125);
        assert_eq!(
            surface_radiance(&lit, albedo, &refl),
            Vec3::new(0.625, 0.75, 0.5)
        );
        let unlit = Material {
            unlit: true,
            ..lit.clone()
        };
        assert_eq!(
            surface_radiance(&unlit, albedo, &refl),
            Vec3::new(0.75, 0.75, 0.125)
        );
        let negative = Reflectance {
            diffuse: Vec3::ZERO,
            specular: Vec3::new(-1.0, 0.0, 0.0),
        };
        assert_eq!(
            surface_radiance(&Material::default(), albedo, &negative).x,
            0.0
        );
    }
}
