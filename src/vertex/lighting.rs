//! Lighting at set-up time: one reflectance per triangle (flat) or per
//! vertex (Gouraud), or none (unlit; Phong lights per fragment).

use crate::scene::{Light, Material, Mesh, ShadingMode};
use crate::shading::illumination::{illuminate, Reflectance};
use crate::shading::interpolate::{orthonormal_tangent, tangent_frame};
use glam::{Vec3, Vec4};

/// How a triangle is lit.
#[derive(Clone, Debug)]
pub enum Lighting {
    /// Unlit material: colour is the albedo.
    None,
    /// Flat: one reflectance for the whole triangle.
    Flat(Reflectance),
    /// Gouraud: one per vertex, interpolated in screen space.
    Gouraud([Reflectance; 3]),
    /// Phong: lit per fragment.
    PerFragment,
}

/// What lighting a triangle needs besides its own vertices.
pub struct LightCtx<'a> {
    /// Lights in use.
    pub lights: &'a [Light],
    /// Eye position.
    pub eye: Vec3,
    /// The mesh's tangents, where its model needs them.
    pub tangents: Option<&'a [Vec4]>,
    /// The shading mode (after the options' override).
    pub mode: ShadingMode,
}

impl LightCtx<'_> {
    /// Lights triangle `idx` of `mesh` (positions `pos`, unit face normal
    /// `face` towards the viewer's side, normals flipped when `sign` is -1).
    pub fn light(
        &self,
        material: &Material,
        mesh: &Mesh,
        idx: [u32; 3],
        pos: [Vec3; 3],
        face: Vec3,
        sign: f32,
    ) -> Lighting {
        if material.unlit {
            return Lighting::None;
        }
        let frame = |n: Vec3, vtx: Option<u32>| match (vtx, self.tangents) {
            (Some(i), Some(t)) => {
                let t = t[i as usize];
                tangent_frame(n, t.truncate(), t.w)
            }
            _ => tangent_frame(n, orthonormal_tangent(n), 1.0),
        };
        match self.mode {
            ShadingMode::Flat => {
                let c = (pos[0] + pos[1] + pos[2]) / 3.0;
                let v = (self.eye - c).try_normalize().unwrap_or(face);
                let (t, b) = frame(face, None);
                Lighting::Flat(illuminate(
                    &material.illumination,
                    self.lights,
                    c,
                    face,
                    t,
                    b,
                    v,
                ))
            }
            ShadingMode::Gouraud => Lighting::Gouraud(std::array::from_fn(|k| {
                // Renormalised as Phong shading does per fragment: the
                // scene's normals need not be unit, and an unnormalised
                // one (1e29 long, found by fuzzing) overflowed the
                // reflection vector to inf - inf = NaN. Too long or
                // too short to normalise: the face normal.
                let n = (mesh.normals[idx[k] as usize] * sign)
                    .try_normalize()
                    .unwrap_or(face);
                let v = (self.eye - pos[k]).try_normalize().unwrap_or(n);
                let (t, b) = frame(n, Some(idx[k]));
                illuminate(&material.illumination, self.lights, pos[k], n, t, b, v)
            })),
            ShadingMode::Phong => Lighting::PerFragment,
        }
    }
}
