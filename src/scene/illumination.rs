//! The illumination models a material can name, as plain data: each
//! model's parameters and their valid ranges. Evaluating them (the BRDFs and
//! the sum over lights) is `shading::illumination`'s work, which depends on
//! this file and not the other way round.

use glam::Vec3;

/// An illumination model and its parameters. All BRDFs are written in their
/// reciprocal, energy-normalised form (see `shading::illumination`); `base_color`
/// of the material is the diffuse albedo.
#[derive(Clone, Copy, Debug, PartialEq)]
#[non_exhaustive]
pub enum Illumination {
    /// Phong (reflection vector) lobe: `ka` ambient and `kd` diffuse weights of
    /// the base colour, `ks` white specular weight, `shininess` exponent.
    Phong {
        ka: f32,
        kd: f32,
        ks: f32,
        shininess: f32,
    },
    /// Blinn-Phong (half vector) lobe, same parameters as Phong.
    BlinnPhong {
        ka: f32,
        kd: f32,
        ks: f32,
        shininess: f32,
    },
    /// Cook-Torrance: Beckmann distribution of the given RMS slope
    /// `roughness`, Schlick Fresnel from `f0`, Cook-Torrance V-cavity
    /// geometric attenuation; Lambert diffuse weighted by `kd`.
    CookTorrance { roughness: f32, f0: Vec3, kd: f32 },
    /// Ashikhmin-Shirley anisotropic: exponents `nu` (along the tangent) and
    /// `nv` (along the bitangent), specular reflectance `rs`, diffuse
    /// reflectance is the base colour scaled by `rd`.
    AshikhminShirley { nu: f32, nv: f32, rs: Vec3, rd: f32 },
}

impl Illumination {
    /// Short name of the model.
    pub fn name(&self) -> &'static str {
        match self {
            Illumination::Phong { .. } => "phong",
            Illumination::BlinnPhong { .. } => "blinn-phong",
            Illumination::CookTorrance { .. } => "cook-torrance",
            Illumination::AshikhminShirley { .. } => "ashikhmin-shirley",
        }
    }
    /// Whether this model needs a tangent frame.
    pub fn is_anisotropic(&self) -> bool {
        matches!(self, Illumination::AshikhminShirley { .. })
    }
    /// The default for imported glTF materials: Cook-Torrance from the
    /// metallic-roughness parameters is out of scope, so Blinn-Phong.
    pub const DEFAULT: Illumination = Illumination::BlinnPhong {
        ka: 0.15,
        kd: 1.0,
        ks: 0.25,
        shininess: 32.0,
    };

    /// Checks a model's parameters; the message names the bad one.
    pub fn validate(&self) -> Result<(), String> {
        let ok = |name: &str, v: f32, lo: f32, hi: f32| {
            if v.is_finite() && v >= lo && v <= hi {
                Ok(())
            } else {
                Err(format!(
                    "{} parameter {name} = {v} is outside [{lo}, {hi}]",
                    self.name()
                ))
            }
        };
        match *self {
            Illumination::Phong {
                ka,
                kd,
                ks,
                shininess,
            }
            | Illumination::BlinnPhong {
                ka,
                kd,
                ks,
                shininess,
            } => {
                ok("ka", ka, 0.0, 1e3)?;
                ok("kd", kd, 0.0, 1e3)?;
                ok("ks", ks, 0.0, 1e3)?;
                ok("shininess", shininess, 0.0, 1e5)
            }
            Illumination::CookTorrance { roughness, f0, kd } => {
                ok("roughness", roughness, 1e-3, 1e3)?;
                ok("kd", kd, 0.0, 1e3)?;
                for c in f0.to_array() {
                    ok("f0", c, 0.0, 1.0)?;
                }
                Ok(())
            }
            Illumination::AshikhminShirley { nu, nv, rs, rd } => {
                ok("nu", nu, 0.0, 1e5)?;
                ok("nv", nv, 0.0, 1e5)?;
                ok("rd", rd, 0.0, 1e3)?;
                for c in rs.to_array() {
                    ok("rs", c, 0.0, 1.0)?;
                }
                Ok(())
            }
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::scene::{Material, Scene};

    #[test]
    fn each_model_names_its_bad_parameter() {
        let cases = [
            (
                Illumination::Phong {
                    ka: 0.1,
                    kd: -1.0,
                    ks: 0.2,
                    shininess: 8.0,
                },
                "phong parameter kd",
            ),
            (
                Illumination::BlinnPhong {
                    ka: 0.1,
                    kd: 1.0,
                    ks: 0.2,
                    shininess: f32::NAN,
                },
                "blinn-phong parameter shininess",
            ),
            (
                Illumination::CookTorrance {
                    roughness: 0.0,
                    f0: Vec3::splat(0.04),
                    kd: 1.0,
                },
                "cook-torrance parameter roughness",
            ),
            (
                Illumination::AshikhminShirley {
                    nu: 10.0,
                    nv: 10.0,
                    rs: Vec3::new(0.5, 1.5, 0.5),
                    rd: 1.0,
                },
                "ashikhmin-shirley parameter rs",
            ),
        ];
        assert_eq!(Illumination::DEFAULT.validate(), Ok(()));
        for (model, needle) in cases {
            let msg = model.validate().unwrap_err();
            assert!(msg.contains(needle), "'{msg}' does not name '{needle}'");
            // The scene's validation reports it against the material.
            let scene = Scene {
                materials: vec![Material {
                    name: "m".into(),
                    illumination: model,
                    ..Material::default()
                }],
                ..Scene::default()
            };
            let err = scene.validate().unwrap_err().to_string();
            assert!(
                err.contains("material 0 'm'") && err.contains(needle),
                "{err}"
            );
        }
    }
}
