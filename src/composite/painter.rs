//! Painter's orders, computed on the CPU for both back ends.
//!
//! * Object order: translucent meshes sorted back to front by the view depth
//!   (distance along the view direction) of their bounding box's centre;
//!   triangles within a mesh in submission order.
//! * Triangle order: every translucent triangle sorted back to front by the
//!   view depth of its centroid.
//!
//! Ties in depth are drawn higher id first, so that the lower id ends up in
//! front: the same tie rule as the (depth, primitive id) order of the exact
//! strategies (three.js breaks ties the other way; we chose agreement with
//! the A-buffer, so that a painter on coplanar layers can be exact).
//!
//! Both are wrong where geometry interpenetrates or overlaps cyclically,
//! as in real renderers; nothing here sorts per pixel.

use crate::scene::Scene;
use glam::{Mat4, Vec3};

/// Primitive ids of translucent triangles in back-to-front object order.
pub fn object_order(scene: &Scene, view: Mat4) -> Vec<u32> {
    let mut first = 0u32;
    let mut objects = Vec::new();
    for m in &scene.meshes {
        let n = m.indices.len() as u32;
        if scene.materials[m.material].is_translucent() && n > 0 {
            let (lo, hi) = m
                .positions
                .iter()
                .fold((Vec3::INFINITY, Vec3::NEG_INFINITY), |(lo, hi), p| {
                    (lo.min(*p), hi.max(*p))
                });
            let depth = -view.transform_point3((lo + hi) * 0.5).z;
            objects.push((depth, first, n));
        }
        first += n;
    }
    objects.sort_by(|a, b| b.0.total_cmp(&a.0).then(b.1.cmp(&a.1)));
    objects
        .into_iter()
        .flat_map(|(_, first, n)| first..first + n)
        .collect()
}

/// Primitive ids of translucent triangles in back-to-front centroid order.
pub fn triangle_order(scene: &Scene, view: Mat4) -> Vec<u32> {
    let mut tris = Vec::new();
    let mut prim = 0u32;
    for m in &scene.meshes {
        let translucent = scene.materials[m.material].is_translucent();
        for t in &m.indices {
            if translucent {
                let c = t.iter().map(|&i| m.positions[i as usize]).sum::<Vec3>() / 3.0;
                tris.push((-view.transform_point3(c).z, prim));
            }
            prim += 1;
        }
    }
    tris.sort_by(|a, b| b.0.total_cmp(&a.0).then(b.1.cmp(&a.1)));
    tris.into_iter().map(|(_, p)| p).collect()
}
