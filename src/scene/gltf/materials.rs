//! Materials (module docs, rules 4 to 6): base colour, alpha mode, double
//! sidedness and emission; metallic-roughness mapped onto Blinn-Phong;
//! `KHR_materials_unlit`, `KHR_materials_volume` (absorption) and
//! `KHR_materials_transmission` (alpha); the default material for
//! primitives that name none.

use super::{label, Importer, FULL_ABSORPTION};
use crate::error::Result;
use crate::scene::{AlphaMode, Illumination, Material, ShadingMode};
use glam::{Vec3, Vec4};
use gltf_json as json;
use gltf_json::validation::Checked;

/// Blinn-Phong parameters from metallic `m` and roughness `r` (module docs, rule 5).
fn blinn_phong_from_pbr(m: f32, r: f32) -> Illumination {
    let ka = match Illumination::DEFAULT {
        Illumination::BlinnPhong { ka, .. } => ka,
        _ => 0.15,
    };
    let m = if m.is_nan() { 0.0 } else { m.clamp(0.0, 1.0) };
    let r = if r.is_nan() { 1.0 } else { r.clamp(0.0, 1.0) };
    // r = 0 gives +inf, clamped to the sharpest lobe.
    let shininess = (2.0 / r.powi(4) - 2.0).clamp(1.0, 1e4);
    Illumination::BlinnPhong {
        ka,
        kd: 1.0 - 0.75 * m,
        ks: 0.04 + 0.96 * m,
        shininess,
    }
}

/// Absorption coefficient of one channel (module docs, rule 6).
fn absorption(color: f32, distance: f32) -> f32 {
    if color >= 1.0 || distance == f32::INFINITY {
        0.0
    } else if color <= 0.0 {
        FULL_ABSORPTION / distance
    } else {
        -color.ln() / distance
    }
}

/// The scene's alpha mode for a glTF one (`alphaCutoff` defaults to 0.5).
fn alpha_mode(mat: &json::Material) -> Option<AlphaMode> {
    match mat.alpha_mode {
        Checked::Valid(json::material::AlphaMode::Opaque) => Some(AlphaMode::Opaque),
        Checked::Valid(json::material::AlphaMode::Mask) => Some(AlphaMode::Mask {
            cutoff: mat.alpha_cutoff.map_or(0.5, |c| c.0),
        }),
        Checked::Valid(json::material::AlphaMode::Blend) => Some(AlphaMode::Blend),
        Checked::Invalid => None,
    }
}

impl Importer<'_> {
    /// The scene material for primitives without one, added on first use.
    pub(super) fn default_material(&mut self) -> usize {
        *self.default_material.get_or_insert_with(|| {
            self.scene.materials.push(Material {
                name: "default (no material in the file)".into(),
                ..Material::default()
            });
            self.scene.materials.len() - 1
        })
    }

    /// Scene material index of glTF material `mi`, converting it on first use.
    pub(super) fn material(&mut self, mi: usize, prim_name: &str) -> Result<usize> {
        if self.materials.len() < self.root.materials.len() {
            self.materials.resize(self.root.materials.len(), None);
        }
        if let Some(Some(done)) = self.materials.get(mi) {
            return Ok(*done);
        }
        let mat = self.find(
            &self.root.materials,
            ("material", mi, "materials"),
            prim_name,
        )?;
        let mat_label = label("material", mi, mat.name.as_deref());
        let mut material = self.convert_material(mi, mat, &mat_label)?;
        let pbr = &mat.pbr_metallic_roughness;
        let info = pbr
            .base_color_texture
            .as_ref()
            .map(|i| (i.index.value(), i.tex_coord));
        if let Some((ti, set)) = info {
            if set != 0 {
                self.report.notes.push(format!("{mat_label}: base colour texture uses TEXCOORD_{set}; TEXCOORD_0 is used instead"));
            }
            material.base_color_texture = Some(self.texture(ti, &mat_label)?);
        }
        self.scene.materials.push(material);
        let index = self.scene.materials.len() - 1;
        if let Some(slot) = self.materials.get_mut(mi) {
            *slot = Some(index);
        }
        Ok(index)
    }

    /// Material `mi`'s factors and extensions, its texture not yet resolved.
    fn convert_material(
        &self,
        mi: usize,
        mat: &json::Material,
        mat_label: &str,
    ) -> Result<Material> {
        let pbr = &mat.pbr_metallic_roughness;
        let Some(alpha_mode) = alpha_mode(mat) else {
            return Err(self.err(mat_label, "unknown alphaMode"));
        };
        let ext = mat.extensions.as_ref();
        let mut material = Material {
            name: mat.name.clone().unwrap_or_else(|| format!("material {mi}")),
            base_color: Vec4::from_array(pbr.base_color_factor.0),
            base_color_texture: None,
            emissive: Vec3::from_array(mat.emissive_factor.0),
            illumination: blinn_phong_from_pbr(pbr.metallic_factor.0, pbr.roughness_factor.0),
            shading: ShadingMode::Phong,
            alpha_mode,
            absorption: Vec3::ZERO,
            thickness: 0.0,
            double_sided: mat.double_sided,
            unlit: ext.is_some_and(|e| e.unlit.is_some()),
        };
        if let Some(v) = ext.and_then(|e| e.volume.as_ref()) {
            self.apply_volume(&mut material, v, mat_label)?;
        }
        if let Some(t) = ext.and_then(|e| e.transmission.as_ref()) {
            let t = t.transmission_factor.0;
            if t > 0.0 {
                material.alpha_mode = AlphaMode::Blend;
                material.base_color.w *= 1.0 - t.min(1.0);
            }
        }
        Ok(material)
    }

    /// `KHR_materials_volume`: absorption per channel and thickness.
    fn apply_volume(
        &self,
        material: &mut Material,
        v: &json::extensions::material::Volume,
        mat_label: &str,
    ) -> Result<()> {
        let (color, distance) = (v.attenuation_color.0, v.attenuation_distance.0);
        if distance.is_nan() || distance <= 0.0 {
            return Err(self.err(
                mat_label,
                format!("KHR_materials_volume attenuationDistance {distance} is not > 0"),
            ));
        }
        if color.iter().any(|c| c.is_nan()) {
            return Err(self.err(mat_label, "KHR_materials_volume attenuationColor is NaN"));
        }
        material.absorption = Vec3::from_array(color.map(|c| absorption(c, distance)));
        material.thickness = v.thickness_factor.0;
        Ok(())
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn absorption_mapping() {
        assert_eq!(absorption(1.0, 2.0), 0.0);
        assert_eq!(absorption(0.5, f32::INFINITY), 0.0);
        // f32 `ln` and a division: ln(2)/2 = 0.347 has an ulp of 3e-8, so
        // 1e-7 allows about three ulps of rounding.
        assert!((absorption(0.5, 2.0) - std::f32::consts::LN_2 / 2.0).abs() < 1e-7);
        assert_eq!(absorption(0.0, 2.0), FULL_ABSORPTION / 2.0);
    }
}
