//! The node hierarchy (module docs, rules 1 and 7): which nodes are roots,
//! the depth-first walk that composes local transforms into world ones and
//! hands each mesh's primitives to the primitive import, and the first
//! perspective camera with its far plane.

use super::{label, Importer};
use crate::error::Result;
use crate::scene::Camera;
use glam::{Mat4, Quat, Vec3, Vec4};
use gltf_json as json;
use gltf_json::validation::Checked;

impl Importer<'_> {
    /// The nodes to walk: the default scene's, the first scene's, or all roots.
    fn root_nodes(&self) -> Result<Vec<usize>> {
        let scene = match self.root.scene {
            Some(s) => Some(self.root.scenes.get(s.value()).ok_or_else(|| {
                self.err(
                    "scene",
                    format!("default scene {} does not exist", s.value()),
                )
            })?),
            None => self.root.scenes.first(),
        };
        if let Some(scene) = scene {
            return Ok(scene.nodes.iter().map(|n| n.value()).collect());
        }
        let mut is_child = vec![false; self.root.nodes.len()];
        for n in &self.root.nodes {
            for c in n.children.iter().flatten() {
                if let Some(flag) = is_child.get_mut(c.value()) {
                    *flag = true;
                }
            }
        }
        Ok(is_child
            .iter()
            .enumerate()
            .filter(|(_, &c)| !c)
            .map(|(i, _)| i)
            .collect())
    }

    /// Walks the node hierarchy depth first, importing meshes and the camera.
    pub(super) fn walk(&mut self) -> Result<()> {
        let mut visited = vec![false; self.root.nodes.len()];
        let mut stack: Vec<(usize, Mat4)> = self
            .root_nodes()?
            .into_iter()
            .rev()
            .map(|n| (n, Mat4::IDENTITY))
            .collect();
        while let Some((n, parent)) = stack.pop() {
            let node = self.root.nodes.get(n).ok_or_else(|| {
                self.err(
                    format!("node {n}"),
                    format!("node does not exist ({} nodes)", self.root.nodes.len()),
                )
            })?;
            let node_label = label("node", n, node.name.as_deref());
            match visited.get_mut(n) {
                Some(v) if !*v => *v = true,
                _ => {
                    return Err(self.err(
                        node_label,
                        "node is reached twice (the node hierarchy must be a tree)",
                    ))
                }
            }
            let world = parent * self.local_transform(node, &node_label)?;
            for c in node.children.iter().flatten().rev() {
                stack.push((c.value(), world));
            }
            let (camera, mesh) = (node.camera, node.mesh);
            if let Some(c) = camera {
                self.camera(c.value(), world, &node_label)?;
            }
            if let Some(m) = mesh {
                self.mesh(m.value(), world, &node_label)?;
            }
        }
        Ok(())
    }

    /// Imports every primitive of mesh `m`, placed by `world`.
    fn mesh(&mut self, m: usize, world: Mat4, node_label: &str) -> Result<()> {
        let mesh = self.find(&self.root.meshes, ("mesh", m, "meshes"), node_label)?;
        let mesh_label = label("mesh", m, mesh.name.as_deref());
        for p in 0..mesh.primitives.len() {
            self.primitive(
                m,
                p,
                world,
                format!("{node_label} / {mesh_label} primitive {p}"),
            )?;
        }
        Ok(())
    }

    /// A node's `matrix`, or its translation, rotation and scale composed.
    fn local_transform(&self, node: &json::Node, node_label: &str) -> Result<Mat4> {
        if let Some(m) = node.matrix {
            return Ok(Mat4::from_cols_array(&m));
        }
        let t = Vec3::from_array(node.translation.unwrap_or([0.0; 3]));
        let s = Vec3::from_array(node.scale.unwrap_or([1.0; 3]));
        let r = match &node.rotation {
            None => Quat::IDENTITY,
            Some(q) => Quat::from_vec4(Vec4::from_array(q.0).try_normalize().ok_or_else(|| {
                self.err(
                    node_label,
                    format!("rotation {:?} is not a unit quaternion", q.0),
                )
            })?),
        };
        Ok(Mat4::from_scale_rotation_translation(s, r, t))
    }

    /// Takes the first perspective camera; notes the others.
    fn camera(&mut self, c: usize, world: Mat4, node_label: &str) -> Result<()> {
        let cam = self.find(&self.root.cameras, ("camera", c, "cameras"), node_label)?;
        let cam_label = format!("{node_label} / {}", label("camera", c, cam.name.as_deref()));
        let p = match (&cam.type_, &cam.perspective) {
            (Checked::Valid(json::camera::Type::Perspective), Some(p)) => p.clone(),
            (Checked::Valid(json::camera::Type::Perspective), None) => {
                return Err(self.err(
                    cam_label,
                    "perspective camera without its perspective properties",
                ))
            }
            (Checked::Valid(json::camera::Type::Orthographic), _) => {
                self.report
                    .notes
                    .push(format!("{cam_label}: orthographic camera ignored"));
                return Ok(());
            }
            (Checked::Invalid, _) => return Err(self.err(cam_label, "unknown camera type")),
        };
        if self.camera_seen {
            self.report.notes.push(format!(
                "{cam_label}: ignored (only the first camera is used)"
            ));
            return Ok(());
        }
        self.camera_seen = true;
        let eye = world.transform_point3(Vec3::ZERO);
        let (Some(fwd), Some(up)) = (
            world.transform_vector3(-Vec3::Z).try_normalize(),
            world.transform_vector3(Vec3::Y).try_normalize(),
        ) else {
            self.report.notes.push(format!(
                "{cam_label}: ignored (its node transform is degenerate)"
            ));
            return Ok(());
        };
        // zfar = NaN marks an infinite projection, resolved from the bounds at the end.
        self.scene.camera = Some(Camera {
            eye,
            target: eye + fwd,
            up,
            yfov: p.yfov,
            znear: p.znear,
            zfar: p.zfar.unwrap_or(f32::NAN),
        });
        Ok(())
    }

    /// Gives an infinite-projection camera a far plane past the scene, and
    /// moves the camera's target along its view ray to the point nearest
    /// the centre of the scene's bounds (where the ray passes the scene in
    /// front of the eye), so that an orbit turns about the scene, not
    /// about a point a unit in front of the eye.
    pub(super) fn finish_camera(&mut self) {
        let bounds = self.scene.bounds();
        if let Some(c) = &mut self.scene.camera {
            if let (Some((lo, hi)), Some(fwd)) = (bounds, (c.target - c.eye).try_normalize()) {
                let along = ((lo + hi) * 0.5 - c.eye).dot(fwd);
                if along.is_finite() && along > c.znear {
                    c.target = c.eye + fwd * along;
                }
            }
            if c.zfar.is_nan() {
                let mut far = 1000.0 * c.znear;
                if let Some((lo, hi)) = bounds {
                    for i in 0..8 {
                        let corner = Vec3::new(
                            if i & 1 == 0 { lo.x } else { hi.x },
                            if i & 2 == 0 { lo.y } else { hi.y },
                            if i & 4 == 0 { lo.z } else { hi.z },
                        );
                        far = far.max(2.0 * corner.distance(c.eye));
                    }
                }
                c.zfar = far;
            }
        }
    }
}
