//! Tangent frames for anisotropic illumination: from the file, else
//! generated from the texture coordinates, chosen once for both back ends.

use crate::scene::{Mesh, Scene};
use crate::shading::interpolate::{orthonormal_tangent, tangent_frame};
use glam::{Vec3, Vec4};

/// Per mesh: its tangents where its material's illumination model is
/// anisotropic (and they exist or can be generated), else `None`.
pub fn for_scene(scene: &Scene) -> Vec<Option<Vec<Vec4>>> {
    scene
        .meshes
        .iter()
        .map(|m| {
            let anisotropic = scene
                .materials
                .get(m.material)
                .is_some_and(|mat| mat.illumination.is_anisotropic());
            if anisotropic {
                generate_tangents(m)
            } else {
                None
            }
        })
        .collect()
}

/// Tangents for a mesh: from the file, else per-triangle from the UV
/// derivatives summed per vertex, else `None` (frames are then generated per
/// fragment from the normal).
pub fn generate_tangents(mesh: &Mesh) -> Option<Vec<Vec4>> {
    if let Some(t) = &mesh.tangents {
        return Some(t.clone());
    }
    let uvs = mesh.uvs.as_ref()?;
    let mut tan = vec![Vec3::ZERO; mesh.positions.len()];
    let mut bit = vec![Vec3::ZERO; mesh.positions.len()];
    for t in &mesh.indices {
        let [a, b, c] = t.map(|i| i as usize);
        let (e1, e2) = (
            mesh.positions[b] - mesh.positions[a],
            mesh.positions[c] - mesh.positions[a],
        );
        let (d1, d2) = (uvs[b] - uvs[a], uvs[c] - uvs[a]);
        let det = d1.x * d2.y - d2.x * d1.y;
        if det.abs() < 1e-20 {
            continue;
        }
        let r = 1.0 / det;
        let s = (e1 * d2.y - e2 * d1.y) * r;
        let u = (e2 * d1.x - e1 * d2.x) * r;
        for i in [a, b, c] {
            tan[i] += s;
            bit[i] += u;
        }
    }
    Some(
        tan.iter()
            .zip(&bit)
            .zip(&mesh.normals)
            .map(|((t, b), n)| {
                let (t, _) = tangent_frame(*n, *t, 1.0);
                let t = if t.is_finite() {
                    t
                } else {
                    orthonormal_tangent(*n)
                };
                let sign = if n.cross(t).dot(*b) < 0.0 { -1.0 } else { 1.0 };
                t.extend(sign)
            })
            .collect(),
    )
}
