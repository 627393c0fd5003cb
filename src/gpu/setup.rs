//! The scene as the GPU sees it: the host half of the vertex stage. Camera,
//! lights and tangents come from `vertex/` (as the CPU's do); vertices, triangles, materials, lights and
//! texels are flattened into the [`layout`](super::layout) structs; the draw
//! order buffer lists the opaque primitives, then the translucent ones in
//! primitive order, then (for the painters) the painter's order.
//! Transforming, clipping and lighting per vertex happen in `vertex.wgsl`.

use super::layout::*;
use super::variants::ShaderFeatures;
use crate::composite::painter::{object_order, triangle_order};
use crate::options::{RenderOptions, Strategy};
use crate::scene::{AlphaMode, Illumination, Light, Scene, ShadingMode, Wrap};
use crate::shading::opacity::OpacityModel;
use glam::Vec4;
use std::ops::Range;

/// The scene flattened for upload, and the draw ranges.
pub struct SceneData {
    /// Per-frame constants.
    pub globals: Globals,
    /// All vertices, mesh after mesh.
    pub vertices: Vec<GpuVertex>,
    /// All triangles, by primitive id.
    pub triangles: Vec<GpuTriangle>,
    /// Materials.
    pub materials: Vec<GpuMaterial>,
    /// Lights in use (the scene's or the defaults).
    pub lights: Vec<GpuLight>,
    /// Texture descriptors.
    pub textures: Vec<GpuTexture>,
    /// All texels.
    pub texels: Vec<[f32; 4]>,
    /// Primitive ids to draw: opaque, translucent, painter's order.
    pub order: Vec<u32>,
    /// Slots of `order` holding the opaque primitives.
    pub opaque: Range<u32>,
    /// Slots holding the translucent primitives in primitive order.
    pub translucent: Range<u32>,
    /// Slots holding the painter's order (empty for other strategies).
    pub painter: Range<u32>,
    /// Whether some translucent material can have unequal opacities per
    /// channel (coloured absorption): the painters then need dual-source blending.
    pub coloured_opacity: bool,
    /// What the shaders need: the models and features of the materials of
    /// the drawn meshes (the shader variant).
    pub features: ShaderFeatures,
}

fn shading_index(m: ShadingMode) -> u32 {
    match m {
        ShadingMode::Flat => 0,
        ShadingMode::Gouraud => 1,
        ShadingMode::Phong => 2,
    }
}

fn wrap_index(w: Wrap) -> u32 {
    match w {
        Wrap::Repeat => 0,
        Wrap::MirroredRepeat => 1,
        Wrap::ClampToEdge => 2,
    }
}

fn v4(v: glam::Vec3, w: f32) -> [f32; 4] {
    v.extend(w).to_array()
}

impl SceneData {
    /// Flattens a (validated) scene for a render with `opts`.
    pub fn new(scene: &Scene, opts: &RenderOptions) -> SceneData {
        let v = crate::vertex::View::new(scene, opts.width, opts.height);
        let (view, vp) = (v.view, v.view_proj);
        let mesh_tangents = crate::vertex::tangents::for_scene(scene);
        let lights: Vec<GpuLight> = v
            .lights
            .iter()
            .map(|l| match *l {
                Light::Directional {
                    direction,
                    irradiance,
                } => GpuLight {
                    kind: 0,
                    vector: v4(direction, 0.0),
                    value: v4(irradiance, 0.0),
                    ..Default::default()
                },
                Light::Point {
                    position,
                    intensity,
                } => GpuLight {
                    kind: 1,
                    vector: v4(position, 1.0),
                    value: v4(intensity, 0.0),
                    ..Default::default()
                },
                Light::Ambient { radiance } => GpuLight {
                    kind: 2,
                    value: v4(radiance, 0.0),
                    ..Default::default()
                },
            })
            .collect();
        let materials: Vec<GpuMaterial> = scene
            .materials
            .iter()
            .map(|m| {
                let (model, params, spec) = match m.illumination {
                    Illumination::Phong {
                        ka,
                        kd,
                        ks,
                        shininess,
                    } => (0, [ka, kd, ks, shininess], [0.0; 4]),
                    Illumination::BlinnPhong {
                        ka,
                        kd,
                        ks,
                        shininess,
                    } => (1, [ka, kd, ks, shininess], [0.0; 4]),
                    Illumination::CookTorrance { roughness, f0, kd } => {
                        (2, [roughness, kd, 0.0, 0.0], v4(f0, 0.0))
                    }
                    Illumination::AshikhminShirley { nu, nv, rs, rd } => {
                        (3, [nu, nv, rd, 0.0], v4(rs, 0.0))
                    }
                };
                let (alpha_mode, cutoff) = match m.alpha_mode {
                    AlphaMode::Opaque => (0, 0.0),
                    AlphaMode::Mask { cutoff } => (1, cutoff),
                    AlphaMode::Blend => (2, 0.0),
                };
                GpuMaterial {
                    base_color: m.base_color.to_array(),
                    emissive: v4(m.emissive, 0.0),
                    absorption: v4(m.absorption, m.thickness),
                    spec_color: spec,
                    params,
                    model,
                    shading: shading_index(m.shading),
                    alpha_mode,
                    cutoff,
                    texture: m.base_color_texture.map_or(-1, |t| t as i32),
                    double_sided: m.double_sided as u32,
                    unlit: m.unlit as u32,
                    pad0: 0,
                }
            })
            .collect();
        let mut textures = Vec::with_capacity(scene.textures.len());
        let mut texels = Vec::new();
        for t in &scene.textures {
            // Every level, base first (validation bounds the count).
            let mut level_offsets = [0; MAX_MIP_LEVELS];
            for (k, offset) in level_offsets.iter_mut().take(t.level_count()).enumerate() {
                *offset = texels.len() as u32;
                texels.extend(t.level(k).2.iter().map(|c| c.to_array()));
            }
            textures.push(GpuTexture {
                width: t.width,
                height: t.height,
                wrap_u: wrap_index(t.wrap_u),
                wrap_v: wrap_index(t.wrap_v),
                levels: t.level_count() as u32,
                level_offsets,
                ..Default::default()
            });
        }
        let mut vertices = Vec::new();
        let mut triangles = Vec::with_capacity(scene.triangle_count());
        let (mut opaque, mut translucent) = (Vec::new(), Vec::new());
        let features = ShaderFeatures::of_scene(scene);
        for (m, tangents) in scene.meshes.iter().zip(&mesh_tangents) {
            let mat = &scene.materials[m.material];
            let base = vertices.len() as u32;
            for i in 0..m.positions.len() {
                vertices.push(GpuVertex {
                    position: v4(m.positions[i], 1.0),
                    normal: v4(m.normals[i], 0.0),
                    tangent: tangents.as_ref().map_or([0.0; 4], |t| t[i].to_array()),
                    color: m.colors.as_ref().map_or(Vec4::ONE, |c| c[i]).to_array(),
                    uv: m
                        .uvs
                        .as_ref()
                        .map_or([0.0; 4], |u| [u[i].x, u[i].y, 0.0, 0.0]),
                });
            }
            let flags = if tangents.is_some() { FLAG_TANGENTS } else { 0 }
                | if m.colors.is_some() { FLAG_COLORS } else { 0 }
                | if m.uvs.is_some() { FLAG_UVS } else { 0 };
            for t in &m.indices {
                let prim = triangles.len() as u32;
                if mat.is_translucent() {
                    translucent.push(prim);
                } else {
                    opaque.push(prim);
                }
                triangles.push(GpuTriangle {
                    v0: base + t[0],
                    v1: base + t[1],
                    v2: base + t[2],
                    material: m.material as u32,
                    flags,
                    ..Default::default()
                });
            }
        }
        let painter = match opts.strategy {
            Strategy::PainterObject => object_order(scene, view),
            Strategy::PainterTriangle => triangle_order(scene, view),
            _ => Vec::new(),
        };
        let n_opaque = opaque.len() as u32;
        let n_translucent = translucent.len() as u32;
        let n_painter = painter.len() as u32;
        let mut order = opaque;
        order.extend(translucent);
        order.extend(painter);
        let coloured_opacity = scene.materials.iter().any(|m| {
            let a = m.absorption * m.thickness;
            m.is_translucent() && (a.x != a.y || a.y != a.z)
        });
        let globals = Globals {
            view_proj: vp.to_cols_array_2d(),
            eye: v4(v.eye, 1.0),
            width: opts.width,
            height: opts.height,
            light_count: lights.len() as u32,
            opacity_model: match opts.opacity {
                OpacityModel::Exact => 0,
                OpacityModel::Linear => 1,
            },
            grazing: opts.grazing as u32,
            shading_override: opts.shading.map_or(0, |m| 1 + shading_index(m)),
            pad0: 0,
            pad1: 0,
        };
        SceneData {
            globals,
            vertices,
            triangles,
            materials,
            lights,
            textures,
            texels,
            order,
            opaque: 0..n_opaque,
            translucent: n_opaque..n_opaque + n_translucent,
            painter: n_opaque + n_translucent..n_opaque + n_translucent + n_painter,
            coloured_opacity,
            features,
        }
    }
}
