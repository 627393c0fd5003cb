//! Shader variants: the WGSL module is compiled with only the illumination
//! models and features a scene uses (issue 7: leave out what a scene does
//! not need), once per distinct set, and cached by the
//! [`GpuRenderer`](super::GpuRenderer) so that a second frame of the same
//! kind compiles nothing.
//!
//! The sources mark optional code with line directives, in the manner of
//! Bevy's shader defs:
//!
//! ```wgsl
//! //#if cook_torrance
//! case 2u: { ... }
//! //#endif
//! ```
//!
//! `//#if a || b` keeps a block when either is on. [`preprocess`] keeps a
//! block when its feature is on and drops its lines
//! otherwise (blank lines take their place, so that naga's error positions
//! still name the line of the full source). Blocks nest; an unknown
//! feature, a stray `//#endif` or a missing one is an error. The dropped code
//! is really absent from what the driver compiles: a test reads the
//! generated source.

use crate::scene::{Illumination, Scene};
use std::fmt;

/// What a scene's shaders need. `ShaderFeatures::ALL` is the full module.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash, PartialOrd, Ord)]
pub struct ShaderFeatures {
    /// Some lit material uses Phong.
    pub phong: bool,
    /// Some lit material uses Blinn-Phong.
    pub blinn_phong: bool,
    /// Some lit material uses Cook-Torrance.
    pub cook_torrance: bool,
    /// Some lit material uses Ashikhmin-Shirley (the only user of tangents).
    pub ashikhmin_shirley: bool,
    /// Some material samples a base-colour texture.
    pub textures: bool,
}

impl ShaderFeatures {
    /// Every feature: the module the WGSL conformance tests compile.
    pub const ALL: ShaderFeatures = ShaderFeatures {
        phong: true,
        blinn_phong: true,
        cook_torrance: true,
        ashikhmin_shirley: true,
        textures: true,
    };

    /// No feature: unlit, untextured materials only.
    pub const NONE: ShaderFeatures = ShaderFeatures {
        phong: false,
        blinn_phong: false,
        cook_torrance: false,
        ashikhmin_shirley: false,
        textures: false,
    };

    /// The names `//#if` accepts, in order.
    pub const NAMES: [&'static str; 6] = [
        "phong",
        "blinn_phong",
        "cook_torrance",
        "ashikhmin_shirley",
        "lighting",
        "textures",
    ];

    /// What `scene` needs: the materials of its meshes that have triangles.
    pub fn of_scene(scene: &Scene) -> ShaderFeatures {
        let mut f = ShaderFeatures::NONE;
        for m in scene.meshes.iter().filter(|m| !m.indices.is_empty()) {
            let mat = &scene.materials[m.material];
            // Sampled even without UVs (at (0, 0)), as on the CPU.
            f.add_material(
                &mat.illumination,
                mat.unlit,
                mat.base_color_texture.is_some(),
            );
        }
        f
    }

    /// Adds what one drawn material needs.
    pub fn add_material(&mut self, illumination: &Illumination, unlit: bool, textured: bool) {
        if !unlit {
            match illumination {
                Illumination::Phong { .. } => self.phong = true,
                Illumination::BlinnPhong { .. } => self.blinn_phong = true,
                Illumination::CookTorrance { .. } => self.cook_torrance = true,
                Illumination::AshikhminShirley { .. } => self.ashikhmin_shirley = true,
            }
        }
        self.textures |= textured;
    }

    /// Whether any material is lit (any illumination model is in).
    pub fn lighting(&self) -> bool {
        self.phong || self.blinn_phong || self.cook_torrance || self.ashikhmin_shirley
    }

    /// The value of a directive's feature name, `None` if unknown.
    pub fn get(&self, name: &str) -> Option<bool> {
        Some(match name {
            "phong" => self.phong,
            "blinn_phong" => self.blinn_phong,
            "cook_torrance" => self.cook_torrance,
            "ashikhmin_shirley" => self.ashikhmin_shirley,
            "lighting" => self.lighting(),
            "textures" => self.textures,
            _ => return None,
        })
    }

    /// Every combination of the five independent features (32), for tests
    /// that validate each variant.
    pub fn every() -> impl Iterator<Item = ShaderFeatures> {
        (0u32..32).map(|b| ShaderFeatures {
            phong: b & 1 != 0,
            blinn_phong: b & 2 != 0,
            cook_torrance: b & 4 != 0,
            ashikhmin_shirley: b & 8 != 0,
            textures: b & 16 != 0,
        })
    }
}

impl fmt::Display for ShaderFeatures {
    /// The features that are on, joined with `+` (`none` when none is).
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        let on: Vec<&str> = Self::NAMES
            .iter()
            .copied()
            .filter(|&n| n != "lighting" && self.get(n) == Some(true))
            .collect();
        if on.is_empty() {
            f.write_str("none")
        } else {
            f.write_str(&on.join("+"))
        }
    }
}

/// Keeps the `//#if NAME` ... `//#endif` blocks of `source` whose feature is
/// on in `features` and blanks the others. `Err` names the line of a
/// malformed directive.
pub fn preprocess(source: &str, features: &ShaderFeatures) -> Result<String, String> {
    let mut out = String::with_capacity(source.len());
    // One entry per open block: whether it is kept.
    let mut open: Vec<bool> = Vec::new();
    for (i, line) in source.lines().enumerate() {
        let t = line.trim();
        let keep = open.iter().all(|&k| k);
        if let Some(names) = t.strip_prefix("//#if ") {
            // `a || b`: kept when any of them is on.
            let mut on = false;
            for name in names.split("||").map(str::trim) {
                on |= features
                    .get(name)
                    .ok_or_else(|| format!("line {}: unknown shader feature `{name}`", i + 1))?;
            }
            open.push(on);
        } else if t == "//#endif" {
            if open.pop().is_none() {
                return Err(format!("line {}: `//#endif` without `//#if`", i + 1));
            }
        } else if t.starts_with("//#") {
            return Err(format!("line {}: unknown directive `{t}`", i + 1));
        } else if keep {
            out.push_str(line);
        }
        out.push('\n');
    }
    if !open.is_empty() {
        return Err(format!("{} `//#if` block(s) never closed", open.len()));
    }
    Ok(out)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn blocks_are_kept_or_blanked_line_for_line() {
        let src = "a\n//#if phong\nb\n//#if textures\nc\n//#endif\n//#endif\nd\n";
        let only_phong = ShaderFeatures {
            phong: true,
            ..ShaderFeatures::NONE
        };
        let out = preprocess(src, &only_phong).unwrap();
        assert_eq!(out.lines().count(), src.lines().count());
        assert_eq!(
            out.lines().filter(|l| !l.is_empty()).collect::<Vec<_>>(),
            ["a", "b", "d"]
        );
        let out = preprocess(src, &ShaderFeatures::NONE).unwrap();
        assert_eq!(
            out.lines().filter(|l| !l.is_empty()).collect::<Vec<_>>(),
            ["a", "d"]
        );
        let either = "//#if textures || phong\ne\n//#endif\n";
        assert_eq!(preprocess(either, &only_phong).unwrap().trim(), "e");
        assert_eq!(
            preprocess(either, &ShaderFeatures::NONE).unwrap().trim(),
            ""
        );
        let out = preprocess(src, &ShaderFeatures::ALL).unwrap();
        assert_eq!(
            out.lines().filter(|l| !l.is_empty()).collect::<Vec<_>>(),
            ["a", "b", "c", "d"]
        );
    }

    #[test]
    fn malformed_directives_are_errors_naming_the_line() {
        let all = ShaderFeatures::ALL;
        assert!(preprocess("//#if nope\n//#endif\n", &all)
            .unwrap_err()
            .contains("line 1: unknown shader feature `nope`"));
        assert!(preprocess("x\n//#endif\n", &all)
            .unwrap_err()
            .contains("line 2"));
        assert!(preprocess("//#if phong\n", &all)
            .unwrap_err()
            .contains("never closed"));
        assert!(preprocess("//#if phong || nope\n//#endif\n", &all)
            .unwrap_err()
            .contains("`nope`"));
        assert!(preprocess("//#else\n", &all)
            .unwrap_err()
            .contains("unknown directive"));
    }

    #[test]
    fn display_lists_the_features_that_are_on() {
        assert_eq!(ShaderFeatures::NONE.to_string(), "none");
        assert_eq!(
            ShaderFeatures::ALL.to_string(),
            "phong+blinn_phong+cook_torrance+ashikhmin_shirley+textures"
        );
    }
}

#[cfg(test)]
mod module_tests {
    use super::*;
    use crate::gpu::pipelines::{module_source, DeviceShaders};

    const PLAIN: DeviceShaders = DeviceShaders {
        dual_source: false,
        exact_key: true,
    };

    fn validate(src: &str) -> Result<(), String> {
        let module = naga::front::wgsl::parse_str(src).map_err(|e| e.emit_to_string(src))?;
        naga::valid::Validator::new(
            naga::valid::ValidationFlags::all(),
            naga::valid::Capabilities::all(),
        )
        .validate(&module)
        .map_err(|e| format!("{e:?}"))?;
        Ok(())
    }

    #[test]
    fn every_variant_is_valid_wgsl() {
        for f in ShaderFeatures::every() {
            let src = module_source(PLAIN, &f).unwrap();
            validate(&src).unwrap_or_else(|e| panic!("variant {f}: {e}"));
        }
        validate(&module_source(DeviceShaders::ALL, &ShaderFeatures::ALL).unwrap()).unwrap();
        // A device without 64-bit shader arithmetic: the hardware's key.
        let hw = DeviceShaders {
            dual_source: false,
            exact_key: false,
        };
        validate(&module_source(hw, &ShaderFeatures::ALL).unwrap()).unwrap();
    }

    #[test]
    fn a_variant_leaves_out_the_code_of_models_it_lacks() {
        let phong_only = ShaderFeatures {
            phong: true,
            ..ShaderFeatures::NONE
        };
        let src = module_source(PLAIN, &phong_only).unwrap();
        for absent in [
            "fn beckmann",
            "fn geometric_attenuation",
            "fn ashikhmin_exponent",
            "fn fresnel_schlick",
            "// Cook-Torrance",
            "// Blinn-Phong",
            "// Ashikhmin-Shirley",
            "fn sample_bilinear",
        ] {
            assert!(!src.contains(absent), "{absent} in the Phong-only variant");
        }
        assert!(src.contains("// Phong: ka, kd, ks, shininess."));
        let full = module_source(PLAIN, &ShaderFeatures::ALL).unwrap();
        for present in ["fn beckmann", "fn ashikhmin_exponent", "fn sample_bilinear"] {
            assert!(
                full.contains(present),
                "{present} missing from the full module"
            );
        }
        // Unlit and untextured: no light loop at all.
        let none = module_source(PLAIN, &ShaderFeatures::NONE).unwrap();
        assert!(!none.contains("globals.light_count"));
        assert!(full.contains("globals.light_count"));
    }
}
