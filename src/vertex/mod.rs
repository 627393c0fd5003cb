//! The vertex stage, shared by both back ends: the view (camera and
//! lights, chosen once), homogeneous clipping, the window transform and
//! the placeability check ([`clip`]), per-vertex and per-triangle lighting
//! ([`lighting`]) and tangent frames ([`tangents`]).
//!
//! The CPU back end runs all of it on the host (`cpu/setup.rs` then snaps
//! the clipped triangles for its rasterizer); the GPU back end takes the
//! view and tangents from here and runs the per-vertex half in
//! `gpu/shaders/vertex.wgsl`, with the clipping of [`clip`] mirrored in
//! `gpu/shaders/clip.wgsl` where its resolve rebuilds fragments.

pub mod clip;
pub mod lighting;
pub mod tangents;

use crate::scene::{Light, Scene};
use glam::{Mat4, Vec3};
pub use lighting::Lighting;

/// The view of a scene for one frame size: camera and lights.
#[derive(Clone, Debug)]
pub struct View {
    /// Eye position.
    pub eye: Vec3,
    /// World-to-view matrix.
    pub view: Mat4,
    /// World-to-clip matrix (Vulkan's depth range, `0 <= z <= w`).
    pub view_proj: Mat4,
    /// Lights in use: the scene's, or the defaults when it has none.
    pub lights: Vec<Light>,
}

impl View {
    /// The scene's camera (or one framing it) and lights for a `width` x
    /// `height` frame.
    pub fn new(scene: &Scene, width: u32, height: u32) -> View {
        let cam = scene.camera_or_framing();
        let view = cam.view();
        View {
            eye: cam.eye,
            view,
            view_proj: cam.projection(width as f32 / height as f32) * view,
            lights: if scene.lights.is_empty() {
                Scene::default_lights()
            } else {
                scene.lights.clone()
            },
        }
    }
}

/// A triangle after setup, indexed by primitive id.
#[derive(Clone, Debug)]
pub struct Triangle {
    /// Mesh index.
    pub mesh: u32,
    /// Vertex indices in the mesh.
    pub verts: [u32; 3],
    /// Unit face normal, towards the viewer's side when the back face is shown.
    pub face: Vec3,
    /// Whether the back face is shown (normals flipped).
    pub flipped: bool,
    /// Lighting of this triangle.
    pub lighting: Lighting,
}
