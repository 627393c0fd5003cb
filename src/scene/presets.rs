//! Built-in scenes, so that a first command needs no file. `oit scenes`
//! lists them. A preset takes parameters after a colon for scaling
//! studies: `spheres:count=512,segments=12`, `stack:layers=64,alpha=0.3`.

use super::extreme;
use super::field;
use super::{
    vertex_normals, AlphaMode, Camera, Illumination, Light, Material, Mesh, Scene, ShadingMode,
};
use crate::error::{Error, Result};
use glam::{Quat, Vec2, Vec3, Vec4};
use std::collections::BTreeMap;
use std::f32::consts::{PI, TAU};

/// A preset: name, one-line description, parameters with their defaults.
pub struct Preset {
    /// Name.
    pub name: &'static str,
    /// One line.
    pub description: &'static str,
    /// `key=default` pairs it accepts.
    pub params: &'static [(&'static str, f32)],
}

/// Every preset.
pub const PRESETS: &[Preset] = &[
    Preset {
        name: "stack",
        description: "parallel translucent quads at distinct depths, facing the camera (painters are exact)",
        params: &[("layers", 6.0), ("alpha", 0.45)],
    },
    Preset {
        name: "cyclic",
        description: "three interpenetrating, cyclically overlapping translucent quads: no object order is right",
        params: &[("alpha", 0.6)],
    },
    Preset {
        name: "spheres",
        description: "a cluster of translucent lit spheres, depth complexity 8 or more near the centre",
        params: &[("count", 64.0), ("segments", 24.0), ("alpha", 0.35)],
    },
    Preset {
        name: "slabs",
        description: "absorbing slabs of increasing optical depth (grey and coloured) over an opaque checkerboard",
        params: &[("steps", 6.0)],
    },
    Preset {
        name: "stiff",
        description: "full-screen slabs of per-layer optical depth tau (1e-8 to 1e4), grey or coloured (coloured=1); alpha=1 is opaque-as-translucent",
        params: &[("tau", 1.0), ("layers", 4.0), ("coloured", 0.0), ("alpha", 0.0)],
    },
    Preset {
        name: "deep",
        description: "thousands of full-screen layers (4096 of opacity 1/256): the closed form is 1-(1-a)^N",
        params: &[("layers", 4096.0), ("alpha", 0.003_906_25)],
    },
    Preset {
        name: "coplanar",
        description: "coincident full-screen layers of different colours (depth ties), or ulps=N f32 steps apart",
        params: &[("layers", 4.0), ("ulps", 0.0)],
    },
    Preset {
        name: "far",
        description: "near plane 1e-4, far 1e6 (times scale), layers from 1e-3 to 1e5, a triangle crossing the near plane",
        params: &[("scale", 1.0), ("crossing", 1.0)],
    },
    Preset {
        name: "shading",
        description: "a sphere per shading mode (rows) and illumination model (columns), opaque left, translucent right",
        params: &[("segments", 20.0)],
    },
    Preset {
        name: "hair",
        description: "thin translucent strands (ribbons about 1.5 px wide at 512x512) over an opaque head: depth complexity in the hundreds",
        params: &[("strands", 8000.0), ("segments", 10.0), ("width", 0.012), ("alpha", 0.3)],
    },
    Preset {
        name: "smoke",
        description: "camera-facing particle quads with a soft radial alpha texture, mixed sizes, dense at the plume's base",
        params: &[("particles", 1000.0), ("alpha", 0.35)],
    },
    Preset {
        name: "foliage",
        description: "alpha-masked (MASK) and translucent (BLEND) textured leaves on opaque branches (blend = share of BLEND leaves)",
        params: &[("leaves", 400.0), ("branches", 6.0), ("blend", 0.5)],
    },
    Preset {
        name: "shells",
        description: "nested and intersecting translucent spheres (a sphere in a sphere in a sphere, two crossing): no object order is right",
        params: &[("segments", 32.0), ("alpha", 0.35)],
    },
    Preset {
        name: "order",
        description: "an opaque symbol behind, crossing and in front of a translucent slab, side by side",
        params: &[("alpha", 0.5)],
    },
];

/// Names of every preset.
pub fn names() -> Vec<&'static str> {
    PRESETS.iter().map(|p| p.name).collect()
}

fn parse(spec: &str) -> Result<(&'static Preset, BTreeMap<&'static str, f32>)> {
    let (name, args) = spec.split_once(':').unwrap_or((spec, ""));
    let preset = PRESETS
        .iter()
        .find(|p| p.name == name)
        .ok_or_else(|| Error::UnknownName {
            kind: "scene",
            name: name.into(),
            known: names().join(", "),
        })?;
    let mut params: BTreeMap<&'static str, f32> = preset.params.iter().copied().collect();
    for kv in args.split(',').filter(|s| !s.is_empty()) {
        let (k, v) = kv
            .split_once('=')
            .ok_or_else(|| Error::option("scene", format!("'{kv}' is not key=value")))?;
        let key = preset
            .params
            .iter()
            .map(|p| p.0)
            .find(|p| *p == k)
            .ok_or_else(|| Error::UnknownName {
                kind: "scene parameter",
                name: k.into(),
                known: preset
                    .params
                    .iter()
                    .map(|p| p.0)
                    .collect::<Vec<_>>()
                    .join(", "),
            })?;
        let v: f32 = v
            .parse()
            .map_err(|_| Error::option("scene", format!("'{v}' is not a number for {k}")))?;
        if !v.is_finite() || v < 0.0 {
            return Err(Error::option(
                "scene",
                format!("{k}={v} must be finite and non-negative"),
            ));
        }
        params.insert(key, v);
    }
    Ok((preset, params))
}

fn count(p: &BTreeMap<&str, f32>, k: &str, lo: u32, hi: u32) -> Result<u32> {
    let v = p[k];
    if v.fract() != 0.0 || v < lo as f32 || v > hi as f32 {
        return Err(Error::option(
            "scene",
            format!("{k}={v} must be an integer in [{lo}, {hi}]"),
        ));
    }
    Ok(v as u32)
}

fn positive(p: &BTreeMap<&str, f32>, k: &str) -> Result<f32> {
    let v = p[k];
    if !(v > 0.0 && v <= 1e3) {
        return Err(Error::option(
            "scene",
            format!("{k}={v} must be in (0, 1000]"),
        ));
    }
    Ok(v)
}

fn unit(p: &BTreeMap<&str, f32>, k: &str) -> Result<f32> {
    let v = p[k];
    if v > 1.0 {
        return Err(Error::option("scene", format!("{k}={v} must be in [0, 1]")));
    }
    Ok(v)
}

/// Builds a preset from its spec (`name` or `name:key=value,...`).
pub fn build(spec: &str) -> Result<Scene> {
    let (preset, p) = parse(spec)?;
    let mut scene = match preset.name {
        "stack" => stack(count(&p, "layers", 1, 100_000)?, unit(&p, "alpha")?),
        "cyclic" => cyclic(unit(&p, "alpha")?),
        "spheres" => spheres(
            count(&p, "count", 1, 100_000)?,
            count(&p, "segments", 3, 512)?,
            unit(&p, "alpha")?,
        ),
        "slabs" => slabs(count(&p, "steps", 1, 64)?),
        "shading" => shading(count(&p, "segments", 3, 512)?),
        "hair" => field::hair(
            count(&p, "strands", 1, 1_000_000)?,
            count(&p, "segments", 1, 256)?,
            positive(&p, "width")?,
            unit(&p, "alpha")?,
        ),
        "smoke" => field::smoke(count(&p, "particles", 1, 1_000_000)?, unit(&p, "alpha")?),
        "foliage" => field::foliage(
            count(&p, "leaves", 0, 1_000_000)?,
            count(&p, "branches", 1, 1000)?,
            unit(&p, "blend")?,
        ),
        "shells" => field::shells(count(&p, "segments", 3, 512)?, unit(&p, "alpha")?),
        "order" => field::order(unit(&p, "alpha")?),
        "stiff" | "deep" | "coplanar" | "far" => {
            let mut s = extreme::stack_scene(&extreme_stack(preset.name, &p)?);
            if preset.name == "far" && count(&p, "crossing", 0, 1)? == 1 {
                extreme::add_near_crossing(&mut s, p["scale"]);
            }
            s
        }
        _ => unreachable!("every preset has a builder"),
    };
    scene.name = spec.to_string();
    scene.validate()?;
    Ok(scene)
}

/// The layer stack of an extreme preset (`stiff`, `deep`, `coplanar`,
/// `far`), from its spec, for closed-form references.
pub fn extreme_spec(spec: &str) -> Result<Option<extreme::LayerStack>> {
    let (preset, p) = parse(spec)?;
    match preset.name {
        "stiff" | "deep" | "coplanar" | "far" => Ok(Some(extreme_stack(preset.name, &p)?)),
        _ => Ok(None),
    }
}

fn extreme_stack(name: &str, p: &BTreeMap<&str, f32>) -> Result<extreme::LayerStack> {
    Ok(match name {
        "stiff" => extreme::stiff(
            p["tau"],
            count(p, "layers", 1, 100_000)?,
            count(p, "coloured", 0, 1)? == 1,
            unit(p, "alpha")?,
        ),
        "deep" => extreme::deep(count(p, "layers", 1, 1_000_000)?, unit(p, "alpha")?),
        "coplanar" => extreme::coplanar(
            count(p, "layers", 1, 100_000)?,
            count(p, "ulps", 0, 1 << 20)?,
        ),
        "far" => {
            let scale = p["scale"];
            if !(1e-20..=1e20).contains(&scale) {
                return Err(Error::option(
                    "scene",
                    format!("scale={scale} must be in [1e-20, 1e20]"),
                ));
            }
            extreme::far(scale)
        }
        _ => unreachable!("only extreme presets"),
    })
}

pub(super) fn translucent(name: &str, color: Vec3, alpha: f32) -> Material {
    Material {
        name: name.into(),
        base_color: color.extend(alpha),
        alpha_mode: AlphaMode::Blend,
        double_sided: true,
        ..Material::default()
    }
}

/// A quad centred at `c` spanned by half-axes `u` and `v` (counter-clockwise seen from `u x v`).
pub(super) fn quad(name: String, c: Vec3, u: Vec3, v: Vec3, material: usize) -> Mesh {
    let positions = vec![c - u - v, c + u - v, c + u + v, c - u + v];
    let indices = vec![[0, 1, 2], [0, 2, 3]];
    let n = u.cross(v).normalize();
    let t = u.normalize();
    Mesh {
        name,
        normals: vec![n; 4],
        tangents: Some(vec![t.extend(1.0); 4]),
        uvs: Some(vec![
            Vec2::new(0.0, 1.0),
            Vec2::new(1.0, 1.0),
            Vec2::new(1.0, 0.0),
            Vec2::new(0.0, 0.0),
        ]),
        colors: None,
        positions,
        indices,
        material,
    }
}

/// A UV sphere with analytic normals and tangents along the longitude.
pub fn sphere(name: String, c: Vec3, r: f32, segments: u32, material: usize) -> Mesh {
    let (nu, nv) = (segments * 2, segments);
    let mut m = Mesh {
        name,
        material,
        ..Mesh::default()
    };
    let (mut tangents, mut uvs) = (Vec::new(), Vec::new());
    for j in 0..=nv {
        let theta = PI * j as f32 / nv as f32;
        for i in 0..=nu {
            let phi = TAU * i as f32 / nu as f32;
            let n = Vec3::new(
                theta.sin() * phi.cos(),
                theta.cos(),
                theta.sin() * phi.sin(),
            );
            m.positions.push(c + n * r);
            m.normals.push(n);
            tangents.push(Vec3::new(-phi.sin(), 0.0, phi.cos()).extend(1.0));
            uvs.push(Vec2::new(i as f32 / nu as f32, j as f32 / nv as f32));
        }
    }
    let row = nu + 1;
    for j in 0..nv {
        for i in 0..nu {
            let (a, b, c2, d) = (
                j * row + i,
                j * row + i + 1,
                (j + 1) * row + i + 1,
                (j + 1) * row + i,
            );
            // Skip the zero-area triangles at the poles.
            if j != 0 {
                m.indices.push([a, b, c2]);
            }
            if j != nv - 1 {
                m.indices.push([a, c2, d]);
            }
        }
    }
    m.tangents = Some(tangents);
    m.uvs = Some(uvs);
    m
}

pub(super) fn hue(i: u32, n: u32) -> Vec3 {
    let h = i as f32 / n.max(1) as f32 * 6.0;
    let f = |k: f32| {
        let x = (h + k).rem_euclid(6.0);
        ((x - 3.0).abs() - 1.0).clamp(0.0, 1.0)
    };
    Vec3::new(f(0.0), f(4.0), f(2.0)) * 0.85 + Vec3::splat(0.1)
}

pub(super) fn camera(eye: Vec3, target: Vec3, znear: f32, zfar: f32) -> Option<Camera> {
    Some(Camera {
        eye,
        target,
        up: Vec3::Y,
        yfov: 40f32.to_radians(),
        znear,
        zfar,
    })
}

fn stack(layers: u32, alpha: f32) -> Scene {
    let mut s = Scene::default();
    for i in 0..layers {
        s.materials.push(Material {
            unlit: true,
            ..translucent(&format!("layer {i}"), hue(i, layers), alpha)
        });
        let z = -(i as f32) * 4.0 / layers as f32;
        let off = Vec3::new(
            0.3 * (i as f32 / layers as f32 - 0.5),
            0.2 * ((i * 7 % 5) as f32 / 5.0 - 0.5),
            z,
        );
        s.meshes.push(quad(
            format!("layer {i}"),
            off,
            Vec3::X * 1.0,
            Vec3::Y * 0.8,
            i as usize,
        ));
    }
    s.camera = camera(
        Vec3::new(0.0, 0.0, 4.0),
        Vec3::new(0.0, 0.0, -2.0),
        0.1,
        20.0,
    );
    s
}

fn cyclic(alpha: f32) -> Scene {
    let mut s = Scene::default();
    let colors = [
        Vec3::new(0.9, 0.15, 0.1),
        Vec3::new(0.1, 0.8, 0.2),
        Vec3::new(0.15, 0.3, 0.95),
    ];
    for (i, c) in colors.iter().enumerate() {
        s.materials.push(Material {
            unlit: true,
            ..translucent(&format!("strip {i}"), *c, alpha)
        });
        let rot = Quat::from_rotation_z(i as f32 * TAU / 3.0);
        // A long strip tilted about its short axis: its far end dips behind the
        // next strip, its near end rises in front of the previous one, and it
        // passes through the third.
        let along = rot * Vec3::new(1.0, 0.0, 0.0);
        let across = rot * Vec3::new(0.0, 1.0, 0.0);
        let tilt = Quat::from_axis_angle(across, 0.5);
        let centre = rot * Vec3::new(0.0, -0.35, 0.0);
        s.meshes.push(quad(
            format!("strip {i}"),
            centre,
            tilt * along * 1.2,
            across * 0.22,
            i,
        ));
    }
    s.camera = camera(Vec3::new(0.0, 0.0, 4.0), Vec3::ZERO, 0.1, 20.0);
    s
}

pub(super) fn models() -> [Illumination; 4] {
    [
        Illumination::Phong {
            ka: 0.15,
            kd: 0.9,
            ks: 0.5,
            shininess: 24.0,
        },
        Illumination::BlinnPhong {
            ka: 0.15,
            kd: 0.9,
            ks: 0.5,
            shininess: 64.0,
        },
        Illumination::CookTorrance {
            roughness: 0.25,
            f0: Vec3::new(0.95, 0.64, 0.54),
            kd: 0.6,
        },
        Illumination::AshikhminShirley {
            nu: 20.0,
            nv: 400.0,
            rs: Vec3::splat(0.25),
            rd: 0.8,
        },
    ]
}

fn spheres(count: u32, segments: u32, alpha: f32) -> Scene {
    let mut s = Scene::default();
    let n = (count as f32).cbrt().ceil() as u32;
    let spacing = 0.9;
    let half = (n as f32 - 1.0) * spacing * 0.5;
    let mut rng = 0x2545_f491_4f6c_dd1du64;
    let mut next = || {
        rng ^= rng << 13;
        rng ^= rng >> 7;
        rng ^= rng << 17;
        (rng >> 40) as f32 / (1u64 << 24) as f32
    };
    for i in 0..count {
        let (x, y, z) = (i % n, (i / n) % n, i / (n * n));
        let jitter = Vec3::new(next(), next(), next()) - 0.5;
        let c =
            Vec3::new(x as f32, y as f32, z as f32) * spacing - Vec3::splat(half) + jitter * 0.3;
        let illumination = models()[(i % 4) as usize];
        s.materials.push(Material {
            illumination,
            ..translucent(&format!("sphere {i}"), hue(i, count), alpha)
        });
        s.meshes
            .push(sphere(format!("sphere {i}"), c, 0.55, segments, i as usize));
    }
    let d = (half + 1.0) * 4.2;
    s.camera = camera(
        Vec3::new(0.35, 0.25, 1.0).normalize() * d,
        Vec3::ZERO,
        0.1,
        d * 3.0,
    );
    s.lights = Scene::default_lights();
    s
}

pub(super) fn checkerboard(s: &mut Scene, c: Vec3, size: f32, cells: u32) {
    s.materials.push(Material {
        name: "checkerboard".into(),
        unlit: true,
        shading: ShadingMode::Flat,
        ..Material::default()
    });
    let mat = s.materials.len() - 1;
    let mut m = Mesh {
        name: "checkerboard".into(),
        material: mat,
        ..Mesh::default()
    };
    let mut colors = Vec::new();
    let step = size / cells as f32;
    for j in 0..cells {
        for i in 0..cells {
            let o = c + Vec3::new(
                i as f32 * step - size / 2.0,
                j as f32 * step - size / 2.0,
                0.0,
            );
            let base = m.positions.len() as u32;
            m.positions.extend([
                o,
                o + Vec3::X * step,
                o + Vec3::new(step, step, 0.0),
                o + Vec3::Y * step,
            ]);
            let col = if (i + j) % 2 == 0 {
                Vec4::new(0.9, 0.9, 0.9, 1.0)
            } else {
                Vec4::new(0.1, 0.1, 0.1, 1.0)
            };
            colors.extend([col; 4]);
            m.indices
                .extend([[base, base + 1, base + 2], [base, base + 2, base + 3]]);
        }
    }
    m.normals = vertex_normals(&m.positions, &m.indices);
    m.colors = Some(colors);
    s.meshes.push(m);
}

fn slabs(steps: u32) -> Scene {
    let mut s = Scene::default();
    checkerboard(&mut s, Vec3::new(0.0, 0.0, -1.0), 4.0, 16);
    for row in 0..2 {
        for i in 0..steps {
            // Optical depth from 0.01 to 100, log-spaced.
            let tau = 0.01 * 10f32.powf(4.0 * i as f32 / (steps.max(2) - 1) as f32);
            let (absorption, color) = if row == 0 {
                (Vec3::splat(tau), Vec3::splat(0.8))
            } else {
                (Vec3::new(0.2, 1.0, 3.0) * tau, Vec3::new(0.9, 0.6, 0.3))
            };
            let name = format!(
                "slab {} tau {tau:.3}",
                if row == 0 { "grey" } else { "coloured" }
            );
            s.materials.push(Material {
                absorption,
                thickness: 1.0,
                emissive: Vec3::ZERO,
                ..translucent(&name, color, 0.0)
            });
            let x = (i as f32 + 0.5) / steps as f32 * 3.6 - 1.8;
            let y = if row == 0 { 0.8 } else { -0.8 };
            let w = 1.6 / steps as f32;
            s.meshes.push(quad(
                name,
                Vec3::new(x, y, -0.5 + 0.1 * i as f32 / steps as f32),
                Vec3::X * w,
                Vec3::Y * 0.6,
                s.materials.len() - 1,
            ));
        }
    }
    s.camera = camera(Vec3::new(0.0, 0.0, 5.5), Vec3::ZERO, 0.1, 20.0);
    s.lights = Scene::default_lights();
    s
}

fn shading(segments: u32) -> Scene {
    let mut s = Scene::default();
    for (half, translucent_half) in [(-1.0f32, false), (1.0, true)] {
        for (r, mode) in ShadingMode::ALL.into_iter().enumerate() {
            for (c, illumination) in models().into_iter().enumerate() {
                let name = format!(
                    "{} {} {}",
                    mode.name(),
                    illumination.name(),
                    if translucent_half {
                        "translucent"
                    } else {
                        "opaque"
                    }
                );
                let color = hue(c as u32 * 3 + r as u32, 12);
                let material = if translucent_half {
                    Material {
                        shading: mode,
                        illumination,
                        ..translucent(&name, color, 0.5)
                    }
                } else {
                    Material {
                        name: name.clone(),
                        base_color: color.extend(1.0),
                        shading: mode,
                        illumination,
                        ..Material::default()
                    }
                };
                s.materials.push(material);
                let centre = Vec3::new(
                    half * 2.3 + (c as f32 - 1.5) * 1.1,
                    (1.0 - r as f32) * 1.1,
                    0.0,
                );
                s.meshes
                    .push(sphere(name, centre, 0.48, segments, s.materials.len() - 1));
            }
        }
    }
    s.camera = camera(Vec3::new(0.0, 0.0, 11.5), Vec3::ZERO, 0.5, 40.0);
    s.lights = vec![
        Light::Directional {
            direction: Vec3::new(0.5, -0.6, -0.7),
            irradiance: Vec3::splat(3.0),
        },
        Light::Point {
            position: Vec3::new(-3.0, 3.0, 4.0),
            intensity: Vec3::splat(25.0),
        },
        Light::Ambient {
            radiance: Vec3::splat(0.2),
        },
    ];
    s
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn every_preset_builds_and_winds_outwards() {
        for p in PRESETS {
            let s = build(p.name).unwrap();
            assert!(s.triangle_count() > 0, "{}", p.name);
            // Counter-clockwise winding seen from outside: the face normal
            // agrees with the vertex normals.
            for m in &s.meshes {
                for t in &m.indices {
                    let [a, b, c] = t.map(|i| m.positions[i as usize]);
                    let f = (b - a).cross(c - a);
                    let n: Vec3 = t.iter().map(|&i| m.normals[i as usize]).sum();
                    assert!(f.dot(n) > 0.0, "{} {}", p.name, m.name);
                }
            }
        }
    }

    #[test]
    fn parameters_parse_and_bad_ones_are_errors() {
        assert_eq!(build("stack:layers=3").unwrap().meshes.len(), 3);
        assert_eq!(build("spheres:count=5,segments=4").unwrap().meshes.len(), 5);
        for bad in [
            "nope",
            "stack:layers=0",
            "stack:layers=1.5",
            "stack:foo=1",
            "stack:layers",
            "stack:alpha=2",
            "stack:alpha=nan",
        ] {
            assert!(build(bad).is_err(), "{bad}");
        }
    }
}
