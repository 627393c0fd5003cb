//! Extreme scenes with closed-form answers: full-screen stacks of unlit
//! slabs whose composite is known exactly (`stability::closed_form`).
//!
//! * `stiff`: per-layer optical depth from 1e-8 to 1e4, grey or coloured
//!   absorption; `tau=0` and `alpha=1` give opacities exactly 0 and 1.
//! * `deep`: thousands of layers (4096 of opacity 1/256 by default).
//! * `coplanar`: layers at exactly the same depth (ties broken by primitive
//!   id), or `ulps` apart in view-space depth.
//! * `far`: near plane 1e-4, far plane 1e6, layers from 1e-3 to 1e5 times
//!   `scale`, plus a triangle crossing the near plane (no closed form: it is
//!   checked for finiteness only).

use super::{AlphaMode, Camera, Material, Mesh, Scene, ShadingMode};
use glam::{Vec2, Vec3};

/// One full-screen slab.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Layer {
    /// Unlit colour (the slab's source radiance).
    pub color: Vec3,
    /// Surface alpha.
    pub alpha: f32,
    /// Absorption per unit length (thickness is 1).
    pub absorption: Vec3,
    /// Distance from the eye along the view axis.
    pub distance: f32,
}

/// A stack of layers and its view.
#[derive(Clone, Debug, PartialEq)]
pub struct LayerStack {
    /// Layers in submission order (primitive ids follow it).
    pub layers: Vec<Layer>,
    /// Near plane.
    pub znear: f32,
    /// Far plane.
    pub zfar: f32,
    /// Whether the closed form covers the whole image (no extra geometry).
    pub exact_reference: bool,
}

fn palette(i: usize) -> Vec3 {
    const P: [[f32; 3]; 4] = [
        [0.9, 0.3, 0.2],
        [0.2, 0.8, 0.3],
        [0.25, 0.35, 0.95],
        [0.85, 0.85, 0.8],
    ];
    Vec3::from(P[i % 4])
}

/// `stiff`: `layers` slabs of optical depth `tau` each (grey, or coloured
/// with per-channel factors 0.25, 1, 4), at alpha `alpha` (0 unless given).
pub fn stiff(tau: f32, layers: u32, coloured: bool, alpha: f32) -> LayerStack {
    let k = if coloured {
        Vec3::new(0.25, 1.0, 4.0)
    } else {
        Vec3::ONE
    };
    LayerStack {
        layers: (0..layers as usize)
            .map(|i| Layer {
                color: palette(i),
                alpha,
                absorption: k * tau,
                distance: 1.0 + 0.25 * i as f32,
            })
            .collect(),
        znear: 0.1,
        zfar: 100.0,
        exact_reference: true,
    }
}

/// `deep`: `layers` white slabs of alpha `alpha`, submitted back to front.
pub fn deep(layers: u32, alpha: f32) -> LayerStack {
    LayerStack {
        layers: (0..layers)
            .rev()
            .map(|i| Layer {
                color: Vec3::ONE,
                alpha,
                absorption: Vec3::ZERO,
                distance: 1.0 + 4.0 * i as f32 / layers.max(1) as f32,
            })
            .collect(),
        znear: 0.5,
        zfar: 10.0,
        exact_reference: true,
    }
}

/// `coplanar`: `layers` slabs of different colours at distance 2, each
/// `ulps` f32 steps *nearer* than the previous (0: exactly coincident).
/// Submitted far to near, so where projection rounds two depths to the same
/// value the primitive-id tie-break puts them in the wrong order: the error
/// against the closed form shows the depth precision, it is not hidden.
pub fn coplanar(layers: u32, ulps: u32) -> LayerStack {
    let mut d = 2.0f32;
    let mut out = Vec::new();
    for i in 0..layers as usize {
        out.push(Layer {
            color: palette(i),
            alpha: 0.4,
            absorption: Vec3::ZERO,
            distance: d,
        });
        for _ in 0..ulps {
            d = f32::from_bits(d.to_bits() - 1);
        }
    }
    LayerStack {
        layers: out,
        znear: 0.1,
        zfar: 100.0,
        exact_reference: true,
    }
}

/// `far`: near 1e-4 and far 1e6 times `scale`, five layers from 1e-3 to 1e5
/// times `scale`.
pub fn far(scale: f32) -> LayerStack {
    let layers = [1e-3f32, 1e-1, 10.0, 1e3, 1e5]
        .iter()
        .enumerate()
        .map(|(i, d)| Layer {
            color: palette(i),
            alpha: 0.5,
            absorption: Vec3::ZERO,
            distance: d * scale,
        })
        .collect();
    LayerStack {
        layers,
        znear: 1e-4 * scale,
        zfar: 1e6 * scale,
        exact_reference: true,
    }
}

/// The scene of a stack: a 90-degree camera at the origin looking down -Z;
/// each layer a quad overfilling the view at its distance.
pub fn stack_scene(s: &LayerStack) -> Scene {
    let mut scene = Scene {
        camera: Some(Camera {
            eye: Vec3::ZERO,
            target: -Vec3::Z,
            up: Vec3::Y,
            yfov: std::f32::consts::FRAC_PI_2,
            znear: s.znear,
            zfar: s.zfar,
        }),
        ..Scene::default()
    };
    for (i, l) in s.layers.iter().enumerate() {
        scene.materials.push(Material {
            name: format!("layer {i}"),
            base_color: l.color.extend(l.alpha),
            alpha_mode: AlphaMode::Blend,
            absorption: l.absorption,
            thickness: 1.0,
            unlit: true,
            double_sided: true,
            shading: ShadingMode::Flat,
            ..Material::default()
        });
        let (d, h) = (l.distance, l.distance * 1.5);
        scene.meshes.push(Mesh {
            name: format!("layer {i} at {d}"),
            positions: vec![
                Vec3::new(-h, -h, -d),
                Vec3::new(h, -h, -d),
                Vec3::new(h, h, -d),
                Vec3::new(-h, h, -d),
            ],
            normals: vec![Vec3::Z; 4],
            uvs: Some(vec![Vec2::ZERO; 4]),
            indices: vec![[0, 1, 2], [0, 2, 3]],
            material: i,
            ..Mesh::default()
        });
    }
    scene
}

/// Adds a translucent triangle that crosses the camera plane (one vertex
/// behind the eye) to a scene.
pub fn add_near_crossing(scene: &mut Scene, scale: f32) {
    scene.materials.push(Material {
        name: "crossing".into(),
        base_color: Vec3::new(1.0, 1.0, 0.0).extend(0.5),
        alpha_mode: AlphaMode::Blend,
        unlit: true,
        double_sided: true,
        ..Material::default()
    });
    let p = vec![
        Vec3::new(-1.0, -1.0, -2.0) * scale,
        Vec3::new(1.0, -1.0, -2.0) * scale,
        Vec3::new(0.0, 0.3, 2.0) * scale,
    ];
    scene.meshes.push(Mesh {
        name: "crossing the near plane".into(),
        normals: super::vertex_normals(&p, &[[0, 1, 2]]),
        positions: p,
        indices: vec![[0, 1, 2]],
        material: scene.materials.len() - 1,
        ..Mesh::default()
    });
}
