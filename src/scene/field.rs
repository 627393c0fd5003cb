//! The field's test scenes: the cases OIT papers and engines' bug reports
//! are about, built procedurally so that they need no file and scale by
//! parameter. Registered in [`presets::PRESETS`](super::presets::PRESETS)
//! (`oit scenes`), built by [`presets::build`](super::presets::build).
//!
//! - [`hair`]: thin camera-facing translucent ribbons over an opaque head
//!   (depth complexity in the hundreds at the crown);
//! - [`smoke`]: camera-facing particle quads with a soft radial alpha
//!   texture, of mixed sizes, dense at the plume's base;
//! - [`foliage`]: alpha-masked (MASK) and translucent (BLEND) textured leaves
//!   on opaque branches, masking and blending in one view;
//! - [`shells`]: nested and intersecting translucent spheres, where no
//!   object order is right;
//! - [`order`]: an opaque symbol behind, crossing and in front of a
//!   translucent slab, side by side (the idea of glTF's
//!   TransmissionOrderTest).
//!
//! Everything is deterministic: the same parameters give the same scene
//! (a fixed-seed xorshift generator, no global state).

use super::presets::{camera, checkerboard, hue, models, quad, sphere, translucent};
use super::{AlphaMode, Illumination, Material, Mesh, Scene, ShadingMode, Texture, Wrap};
use glam::{Vec2, Vec3, Vec4};
use std::f32::consts::TAU;

/// A small deterministic generator (xorshift64), uniform in [0, 1).
struct Rng(u64);

impl Rng {
    fn new(seed: u64) -> Rng {
        Rng(seed | 1)
    }
    fn next(&mut self) -> f32 {
        self.0 ^= self.0 << 13;
        self.0 ^= self.0 >> 7;
        self.0 ^= self.0 << 17;
        (self.0 >> 40) as f32 / (1u64 << 24) as f32
    }
    /// Uniform in [lo, hi).
    fn range(&mut self, lo: f32, hi: f32) -> f32 {
        lo + (hi - lo) * self.next()
    }
    /// A uniformly distributed unit vector.
    fn unit(&mut self) -> Vec3 {
        let z = self.range(-1.0, 1.0);
        let phi = self.range(0.0, TAU);
        let r = (1.0 - z * z).max(0.0).sqrt();
        Vec3::new(r * phi.cos(), r * phi.sin(), z)
    }
}

/// A ribbon through `points`, `widths[k]` wide at point k, turned to face
/// `eye` (a hair card): a flat quad per segment (four vertices, two
/// triangles), normals facing the eye, tangents along the ribbon (for
/// anisotropic highlights). Segments seen exactly end-on get an arbitrary
/// side direction rather than a degenerate one; fewer than two distinct
/// points give an empty mesh.
fn ribbon(name: String, points: &[Vec3], widths: &[f32], eye: Vec3, material: usize) -> Mesh {
    let mut m = Mesh {
        name,
        material,
        ..Mesh::default()
    };
    // Points closer than this to the previous one are dropped (a strand
    // pushed onto the scalp can land on the same point twice): a segment
    // of zero length would give triangles of zero area.
    let mut kept: Vec<(Vec3, f32)> = Vec::with_capacity(points.len());
    for (&p, &w) in points.iter().zip(widths) {
        if kept.last().is_none_or(|&(q, _)| (p - q).length() > 1e-5) {
            kept.push((p, w));
        }
    }
    if kept.len() < 2 {
        return m;
    }
    let (mut tangents, mut uvs) = (Vec::new(), Vec::new());
    let last = kept.len() - 1;
    // One flat quad per segment, its own four vertices: a strand that
    // turns past the view ray (where its comb meets the ponytail) cannot
    // twist a shared cross-section into a bow tie, and every face's
    // winding agrees with its normals by construction (below). The joints
    // are a fraction of a pixel wide.
    for k in 0..last {
        let ((p, w0), (q, w1)) = (kept[k], kept[k + 1]);
        let t = (q - p).normalize_or(Vec3::Y);
        let to_eye = (eye - (p + q) * 0.5).normalize_or(Vec3::Z);
        let side = t
            .cross(to_eye)
            .try_normalize()
            .unwrap_or_else(|| t.any_orthonormal_vector());
        // side x t faces the eye (t x to_eye is perpendicular to both).
        let n = side.cross(t).normalize_or(to_eye);
        let base = m.positions.len() as u32;
        m.positions.extend([
            p - side * (w0 * 0.5),
            p + side * (w0 * 0.5),
            q + side * (w1 * 0.5),
            q - side * (w1 * 0.5),
        ]);
        m.normals.extend([n; 4]);
        tangents.extend([t.extend(1.0); 4]);
        let (v0, v1) = (k as f32 / last as f32, (k + 1) as f32 / last as f32);
        uvs.extend([
            Vec2::new(0.0, v0),
            Vec2::new(1.0, v0),
            Vec2::new(1.0, v1),
            Vec2::new(0.0, v1),
        ]);
        // With d = q - p and s = side: (b - a) x (c - a) = w0 s x (d +
        // (w0 + w1) s / 2) = w0 |d| (s x t), and (c - a) x (d' - a) for the
        // second triangle works out the same: both along n.
        m.indices
            .extend([[base, base + 1, base + 2], [base, base + 2, base + 3]]);
    }
    m.tangents = Some(tangents);
    m.uvs = Some(uvs);
    m
}

/// A closed-side cylinder (no caps) from `a` to `b` of radius `r`, normals
/// outwards.
fn tube(name: String, a: Vec3, b: Vec3, r: f32, segments: u32, material: usize) -> Mesh {
    let axis = (b - a).normalize();
    let u = axis.any_orthonormal_vector();
    let v = axis.cross(u);
    let mut m = Mesh {
        name,
        material,
        ..Mesh::default()
    };
    for i in 0..=segments {
        let phi = TAU * i as f32 / segments as f32;
        let n = u * phi.cos() + v * phi.sin();
        m.positions.extend([a + n * r, b + n * r]);
        m.normals.extend([n, n]);
    }
    for i in 0..segments {
        let (p0, q0, p1, q1) = (2 * i, 2 * i + 1, 2 * i + 2, 2 * i + 3);
        // Going round from u towards v = axis x u is counter-clockwise seen
        // from the +axis end, so (p1 - p0) x (q0 - p0) points outwards.
        m.indices.extend([[p0, p1, q1], [p0, q1, q0]]);
    }
    m
}

/// A `size`-texel square texture whose colour is white and whose alpha is
/// `alpha(x, y)` at texel centres in [-1, 1]^2 (linear, not sRGB).
fn alpha_texture(name: &str, size: u32, alpha: impl Fn(f32, f32) -> f32) -> Texture {
    let texels = (0..size * size)
        .map(|i| {
            let x = ((i % size) as f32 + 0.5) / size as f32 * 2.0 - 1.0;
            let y = ((i / size) as f32 + 0.5) / size as f32 * 2.0 - 1.0;
            Vec4::new(1.0, 1.0, 1.0, alpha(x, y).clamp(0.0, 1.0))
        })
        .collect();
    Texture::new(
        name,
        size,
        size,
        texels,
        Wrap::ClampToEdge,
        Wrap::ClampToEdge,
    )
}

/// `hair`: `strands` translucent ribbons (`width` scene units wide at the
/// root, about 1.5 pixels at 512x512, tapering to a third) growing from the
/// upper half of an opaque head of radius 1 and falling under gravity;
/// `segments` per strand. Each strand is one mesh (the object painter sorts
/// strands), lit with Ashikhmin-Shirley along the strand's tangent.
pub fn hair(strands: u32, segments: u32, width: f32, alpha: f32) -> Scene {
    let mut s = Scene::default();
    let eye = Vec3::new(-5.0, 0.4, -3.6);
    s.materials.push(Material {
        name: "head".into(),
        base_color: Vec4::new(0.75, 0.55, 0.45, 1.0),
        ..Material::default()
    });
    s.meshes.push(sphere("head".into(), Vec3::ZERO, 1.0, 32, 0));
    let mut rng = Rng::new(0x6a09_e667_f3bc_c908);
    // A handful of hair colours, so that order errors show as hue errors.
    let shades = 6;
    for i in 0..shades {
        let base = Vec3::new(0.45, 0.28, 0.12).lerp(hue(i, shades), 0.25);
        s.materials.push(Material {
            illumination: Illumination::AshikhminShirley {
                nu: 8.0,
                nv: 200.0,
                rs: Vec3::splat(0.2),
                rd: 0.8,
            },
            ..translucent(&format!("hair {i}"), base, alpha)
        });
    }
    for k in 0..strands {
        // A root on the scalp: upper hemisphere, a little towards the back.
        let d = loop {
            let d = rng.unit();
            if d.y > 0.25 || (d.z < -0.2 && d.y > -0.4) {
                break d;
            }
        };
        // Combed back to a tie behind the head, then hanging as a
        // ponytail that widens towards its end: thousands of strands
        // through a bundle a few dozen pixels across.
        let tie = Vec3::new(0.0, 0.15, -1.12);
        let offset = {
            let o = rng.unit();
            Vec3::new(o.x, 0.0, o.z)
        };
        let len = rng.range(1.6, 2.4);
        let (combed, hanging) = (segments / 2 + 1, segments - segments / 2);
        let mut points = Vec::with_capacity(segments as usize + 1);
        for j in 0..combed {
            let t = j as f32 / (combed - 1).max(1) as f32;
            let mut p = (d * 1.01).lerp(tie + offset * 0.06, t);
            // Lying on the scalp rather than through the head.
            if p.length() < 1.01 {
                p = p.normalize() * 1.01;
            }
            points.push(p);
        }
        for j in 1..=hanging {
            let t = j as f32 / hanging as f32;
            let spread = 0.06 + 0.3 * t * rng.range(0.5, 1.0);
            points.push(tie + offset * spread + Vec3::new(0.0, -len * t, -0.25 * t));
        }
        let widths: Vec<f32> = (0..=segments)
            .map(|j| width * (1.0 - 0.66 * j as f32 / segments as f32))
            .collect();
        s.meshes.push(ribbon(
            format!("strand {k}"),
            &points,
            &widths,
            eye,
            1 + (k % shades) as usize,
        ));
    }
    s.camera = camera(eye, Vec3::new(0.0, -0.7, -0.4), 0.5, 20.0);
    s.lights = Scene::default_lights();
    s
}

/// `smoke`: `particles` camera-facing quads along a rising, widening plume,
/// sizes from 0.15 to 0.6 (smaller near the base, where they crowd), with
/// a soft radial alpha texture `(1 - r^2)^2` times `alpha`, greys from
/// dark at the base to light at the top, unlit. Each particle is one mesh,
/// submitted in generation order (not sorted).
pub fn smoke(particles: u32, alpha: f32) -> Scene {
    let mut s = Scene::default();
    let eye = Vec3::new(0.0, 0.3, 6.8);
    s.textures.push(alpha_texture("radial falloff", 32, |x, y| {
        let r2 = x * x + y * y;
        (1.0 - r2).max(0.0).powi(2)
    }));
    let grades = 8;
    for g in 0..grades {
        let grey = 0.2 + 0.7 * g as f32 / (grades - 1) as f32;
        s.materials.push(Material {
            unlit: true,
            base_color_texture: Some(0),
            ..translucent(&format!("smoke {g}"), Vec3::splat(grey), alpha)
        });
    }
    let mut rng = Rng::new(0xbb67_ae85_84ca_a73b);
    for k in 0..particles {
        // Height along the plume, biased towards the base (dense there).
        let h = rng.next().powf(1.6);
        let y = -1.6 + 3.2 * h;
        let spread = 0.15 + 0.8 * h;
        let sway = 0.35 * (2.5 * h).sin();
        let off = Vec3::new(rng.range(-1.0, 1.0), 0.0, rng.range(-1.0, 1.0)) * spread;
        let c = Vec3::new(sway, y, 0.0) + off;
        let size = (0.15 + 0.45 * h) * rng.range(0.6, 1.4);
        // Facing the eye: u and v span the plane perpendicular to the view ray.
        let to_eye = (eye - c).normalize();
        let u = Vec3::Y.cross(to_eye).normalize() * size;
        let v = to_eye.cross(u).normalize() * size;
        let grade = ((h * grades as f32) as usize).min(grades as usize - 1);
        s.meshes.push(quad(format!("particle {k}"), c, u, v, grade));
    }
    s.camera = camera(eye, Vec3::new(0.0, 0.0, 0.0), 0.5, 20.0);
    s
}

/// `foliage`: an opaque trunk and `branches` branches, and `leaves`
/// textured leaf quads around their ends; a fraction `blend` of the leaves
/// are translucent (BLEND, alpha 0.55), the rest alpha-masked (MASK,
/// cutoff 0.5) with the same leaf-shaped alpha texture, so that masking
/// and blending meet in one view.
pub fn foliage(leaves: u32, branches: u32, blend: f32) -> Scene {
    let mut s = Scene::default();
    let bark = Material {
        name: "bark".into(),
        base_color: Vec4::new(0.35, 0.22, 0.12, 1.0),
        ..Material::default()
    };
    s.materials.push(bark);
    s.textures.push(alpha_texture("leaf shape", 32, |x, y| {
        // A pointed oval along y: |x| < 0.55 (1 - y^2), hard-edged but
        // smooth over a texel so that the mip chain keeps its shape.
        let w = 0.55 * (1.0 - y * y);
        0.5 + (w - x.abs()) * 16.0
    }));
    s.materials.push(Material {
        name: "masked leaf".into(),
        base_color: Vec4::new(0.15, 0.45, 0.12, 1.0),
        base_color_texture: Some(0),
        alpha_mode: AlphaMode::Mask { cutoff: 0.5 },
        double_sided: true,
        ..Material::default()
    });
    s.materials.push(Material {
        base_color_texture: Some(0),
        ..translucent("translucent leaf", Vec3::new(0.45, 0.8, 0.2), 0.55)
    });
    let trunk_top = Vec3::new(0.0, 0.4, 0.0);
    s.meshes.push(tube(
        "trunk".into(),
        Vec3::new(0.0, -1.8, 0.0),
        trunk_top,
        0.12,
        16,
        0,
    ));
    let mut rng = Rng::new(0x3c6e_f372_fe94_f82b);
    let mut ends = Vec::new();
    for b in 0..branches {
        let phi = TAU * b as f32 / branches as f32 + rng.range(-0.3, 0.3);
        let start = Vec3::new(0.0, rng.range(-0.6, 0.35), 0.0);
        let end =
            start + Vec3::new(phi.cos(), rng.range(0.4, 0.9), phi.sin()) * rng.range(0.8, 1.1);
        s.meshes
            .push(tube(format!("branch {b}"), start, end, 0.045, 8, 0));
        ends.push(end);
    }
    ends.push(trunk_top + Vec3::Y * 0.3);
    let mut blended = 0.0f32;
    for k in 0..leaves {
        let centre = ends[k as usize % ends.len()] + rng.unit() * rng.range(0.05, 0.55);
        let n = rng.unit();
        let u = n.any_orthonormal_vector();
        let size = rng.range(0.09, 0.16);
        let (u, v) = (u * size * 0.55, n.cross(u) * size);
        // An even spread of BLEND leaves: every leaf whose running share
        // of blended leaves is below `blend` becomes one.
        let material = if blended < blend * (k + 1) as f32 {
            blended += 1.0;
            2
        } else {
            1
        };
        s.meshes
            .push(quad(format!("leaf {k}"), centre, u, v, material));
    }
    s.camera = camera(
        Vec3::new(1.0, 0.9, 4.6),
        Vec3::new(0.0, 0.2, 0.0),
        0.5,
        20.0,
    );
    s.lights = Scene::default_lights();
    s
}

/// `shells`: three concentric translucent spheres (radii 1, 0.68, 0.36),
/// a small sphere crossing the outer two shells, and two large spheres
/// crossing each other: no order of these objects is right everywhere.
pub fn shells(segments: u32, alpha: f32) -> Scene {
    let mut s = Scene::default();
    let spheres = [
        ("outer shell", Vec3::new(-1.1, 0.0, 0.0), 1.0),
        ("middle shell", Vec3::new(-1.1, 0.0, 0.0), 0.68),
        ("inner shell", Vec3::new(-1.1, 0.0, 0.0), 0.36),
        ("crossing the shells", Vec3::new(-0.25, 0.45, 0.3), 0.42),
        ("crossing pair, left", Vec3::new(1.0, -0.1, 0.0), 0.7),
        ("crossing pair, right", Vec3::new(1.65, 0.2, -0.25), 0.7),
    ];
    for (i, (name, c, r)) in spheres.into_iter().enumerate() {
        s.materials.push(Material {
            illumination: models()[i % 4],
            ..translucent(name, hue(i as u32, spheres.len() as u32), alpha)
        });
        s.meshes.push(sphere(name.into(), c, r, segments, i));
    }
    s.camera = camera(
        Vec3::new(0.3, 0.9, 6.6),
        Vec3::new(0.05, 0.0, 0.0),
        0.5,
        20.0,
    );
    s.lights = Scene::default_lights();
    s
}

/// `order`: three translucent slabs side by side over a checkerboard, each
/// with an opaque T-shaped symbol: behind the slab (left), crossing it
/// (middle, turned 50 degrees about the vertical through the slab) and in
/// front of it (right). The symbol must look the same through every
/// strategy: it is resolved by the opaque pass, the slab composited over it
/// or not at all.
pub fn order(alpha: f32) -> Scene {
    let mut s = Scene::default();
    checkerboard(&mut s, Vec3::new(0.0, 0.0, -1.5), 6.0, 12);
    s.materials.push(Material {
        unlit: true,
        shading: ShadingMode::Flat,
        ..translucent("slab", Vec3::new(0.2, 0.45, 0.95), alpha)
    });
    let slab = s.materials.len() - 1;
    s.materials.push(Material {
        name: "symbol".into(),
        base_color: Vec4::new(0.95, 0.55, 0.1, 1.0),
        unlit: true,
        shading: ShadingMode::Flat,
        double_sided: true,
        ..Material::default()
    });
    let symbol = s.materials.len() - 1;
    for (col, (x, label)) in [(-1.5f32, "behind"), (0.0, "crossing"), (1.5, "in front")]
        .into_iter()
        .enumerate()
    {
        s.meshes.push(quad(
            format!("slab {label}"),
            Vec3::new(x, 0.0, 0.0),
            Vec3::X * 0.6,
            Vec3::Y * 0.9,
            slab,
        ));
        let (z, turn) = match col {
            0 => (-0.4, 0.0f32),
            1 => (0.0, 50f32.to_radians()),
            _ => (0.4, 0.0),
        };
        let across = Vec3::new(turn.cos(), 0.0, -turn.sin());
        let centre = Vec3::new(x, 0.0, z);
        // The T: a bar on top, a stem below it, not overlapping.
        s.meshes.push(quad(
            format!("symbol {label}, bar"),
            centre + Vec3::Y * 0.4,
            across * 0.42,
            Vec3::Y * 0.1,
            symbol,
        ));
        s.meshes.push(quad(
            format!("symbol {label}, stem"),
            centre - Vec3::Y * 0.12,
            across * 0.1,
            Vec3::Y * 0.42,
            symbol,
        ));
    }
    s.camera = camera(Vec3::new(0.0, 0.3, 6.0), Vec3::ZERO, 0.5, 20.0);
    s.lights = Scene::default_lights();
    s
}
