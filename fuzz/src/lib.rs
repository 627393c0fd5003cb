//! What the fuzz targets check, shared by `fuzz_targets/*.rs`: a small
//! scene description that `arbitrary` can build from bytes and its
//! conversion to an [`oit::Scene`], and the properties every render must
//! have (no panic, no invalid value, peel-until-done equal to the A-buffer
//! bit for bit).
//!
//! Numbers come from [`Num`]: mostly small fixed-point values (so that the
//! fuzzer reaches scenes that pass `Scene::validate` and put triangles in
//! view), sometimes any `f32` bit pattern (NaN, infinities, subnormals,
//! 1e38), which must then be an `Err`, never a panic or a NaN.

use arbitrary::Arbitrary;
use glam::{Vec3, Vec4};
use oit::scene::{AlphaMode, Camera, Illumination, Light, Material, Mesh, Scene, ShadingMode};
use oit::{Frame, OpacityModel, RenderOptions, Strategy};

/// Most meshes, vertices per mesh, triangles in all, and lights.
pub const MAX_MESHES: usize = 4;
pub const MAX_VERTICES: usize = 16;
pub const MAX_TRIANGLES: usize = 16;
pub const MAX_LIGHTS: usize = 4;

/// A number: small fixed point most of the time, else raw bits.
#[derive(Arbitrary, Clone, Copy, Debug)]
pub enum Num {
    /// `v / 16`: -8 .. 8 in steps of 1/16.
    Small(i8),
    /// `v / 1024`: -32 .. 32 in steps of 1/1024.
    Fine(i16),
    /// Any `f32`, NaN and infinities included.
    Raw(f32),
}

impl Num {
    pub fn get(self) -> f32 {
        match self {
            Num::Small(v) => v as f32 / 16.0,
            Num::Fine(v) => v as f32 / 1024.0,
            Num::Raw(v) => v,
        }
    }
}

fn v3(v: [Num; 3]) -> Vec3 {
    Vec3::new(v[0].get(), v[1].get(), v[2].get())
}

#[derive(Arbitrary, Debug)]
pub enum AlphaModeDesc {
    Opaque,
    Mask(Num),
    Blend,
}

#[derive(Arbitrary, Debug)]
pub enum ShadingDesc {
    Flat,
    Gouraud,
    Phong,
}

#[derive(Arbitrary, Debug)]
pub enum IlluminationDesc {
    Phong([Num; 4]),
    BlinnPhong([Num; 4]),
    CookTorrance {
        roughness: Num,
        f0: [Num; 3],
        kd: Num,
    },
    AshikhminShirley {
        nu: Num,
        nv: Num,
        rs: [Num; 3],
        rd: Num,
    },
}

#[derive(Arbitrary, Debug)]
pub struct MaterialDesc {
    pub color: [Num; 3],
    pub alpha: Num,
    pub emissive: Option<[Num; 3]>,
    pub absorption: [Num; 3],
    pub thickness: Num,
    pub alpha_mode: AlphaModeDesc,
    pub shading: ShadingDesc,
    pub illumination: IlluminationDesc,
    pub double_sided: bool,
    pub unlit: bool,
}

#[derive(Arbitrary, Debug)]
pub struct MeshDesc {
    /// Vertex positions (at most [`MAX_VERTICES`] used).
    pub positions: Vec<[Num; 3]>,
    /// Triangles, indices taken modulo the vertex count.
    pub triangles: Vec<[u8; 3]>,
    /// Raw vertex normals (zero and unnormalised ones included); `None`:
    /// area-weighted ones from the positions.
    pub normals: Option<Vec<[Num; 3]>>,
    /// Vertex colours (RGBA).
    pub colors: Option<Vec<[Num; 4]>>,
    pub material: MaterialDesc,
}

#[derive(Arbitrary, Debug)]
pub struct CameraDesc {
    pub eye: [Num; 3],
    pub target: [Num; 3],
    pub up: [Num; 3],
    pub yfov: Num,
    pub znear: Num,
    pub zfar: Num,
}

#[derive(Arbitrary, Debug)]
pub enum LightDesc {
    Directional {
        direction: [Num; 3],
        irradiance: [Num; 3],
    },
    Point {
        position: [Num; 3],
        intensity: [Num; 3],
    },
    Ambient {
        radiance: [Num; 3],
    },
}

/// The fuzz-side scene description.
#[derive(Arbitrary, Debug)]
pub struct SceneDesc {
    pub meshes: Vec<MeshDesc>,
    pub camera: Option<CameraDesc>,
    pub lights: Vec<LightDesc>,
}

impl MaterialDesc {
    fn to_material(&self, i: usize) -> Material {
        let p4 = |p: &[Num; 4]| (p[0].get(), p[1].get(), p[2].get(), p[3].get());
        let illumination = match &self.illumination {
            IlluminationDesc::Phong(p) => {
                let (ka, kd, ks, shininess) = p4(p);
                Illumination::Phong {
                    ka,
                    kd,
                    ks,
                    shininess,
                }
            }
            IlluminationDesc::BlinnPhong(p) => {
                let (ka, kd, ks, shininess) = p4(p);
                Illumination::BlinnPhong {
                    ka,
                    kd,
                    ks,
                    shininess,
                }
            }
            IlluminationDesc::CookTorrance { roughness, f0, kd } => Illumination::CookTorrance {
                roughness: roughness.get(),
                f0: v3(*f0),
                kd: kd.get(),
            },
            IlluminationDesc::AshikhminShirley { nu, nv, rs, rd } => {
                Illumination::AshikhminShirley {
                    nu: nu.get(),
                    nv: nv.get(),
                    rs: v3(*rs),
                    rd: rd.get(),
                }
            }
        };
        Material {
            name: format!("fuzz material {i}"),
            base_color: v3(self.color).extend(self.alpha.get()),
            base_color_texture: None,
            emissive: self.emissive.map_or(Vec3::ZERO, v3),
            illumination,
            shading: match self.shading {
                ShadingDesc::Flat => ShadingMode::Flat,
                ShadingDesc::Gouraud => ShadingMode::Gouraud,
                ShadingDesc::Phong => ShadingMode::Phong,
            },
            alpha_mode: match self.alpha_mode {
                AlphaModeDesc::Opaque => AlphaMode::Opaque,
                AlphaModeDesc::Mask(c) => AlphaMode::Mask { cutoff: c.get() },
                AlphaModeDesc::Blend => AlphaMode::Blend,
            },
            absorption: v3(self.absorption),
            thickness: self.thickness.get(),
            double_sided: self.double_sided,
            unlit: self.unlit,
        }
    }
}

impl SceneDesc {
    /// The scene, with at most [`MAX_MESHES`] meshes, [`MAX_TRIANGLES`]
    /// triangles and [`MAX_LIGHTS`] lights. It may well fail `validate`.
    pub fn to_scene(&self) -> Scene {
        let mut scene = Scene {
            name: "fuzz".into(),
            ..Scene::default()
        };
        let mut budget = MAX_TRIANGLES;
        for (mi, m) in self.meshes.iter().take(MAX_MESHES).enumerate() {
            let positions: Vec<Vec3> = m
                .positions
                .iter()
                .take(MAX_VERTICES)
                .map(|p| v3(*p))
                .collect();
            let n = positions.len();
            if n == 0 {
                continue;
            }
            let indices: Vec<[u32; 3]> = m
                .triangles
                .iter()
                .take(budget)
                .map(|t| t.map(|i| (i as usize % n) as u32))
                .collect();
            budget -= indices.len();
            let normals = match &m.normals {
                Some(v) => (0..n)
                    .map(|i| v.get(i).map_or(Vec3::Z, |p| v3(*p)))
                    .collect(),
                None => oit::scene::vertex_normals(&positions, &indices),
            };
            let colors = m.colors.as_ref().map(|v| {
                (0..n)
                    .map(|i| {
                        v.get(i).map_or(Vec4::ONE, |c| {
                            Vec4::new(c[0].get(), c[1].get(), c[2].get(), c[3].get())
                        })
                    })
                    .collect()
            });
            scene.materials.push(m.material.to_material(mi));
            scene.meshes.push(Mesh {
                name: format!("fuzz mesh {mi}"),
                positions,
                normals,
                tangents: None,
                uvs: None,
                colors,
                indices,
                material: scene.materials.len() - 1,
            });
        }
        scene.lights = self
            .lights
            .iter()
            .take(MAX_LIGHTS)
            .map(|l| match l {
                LightDesc::Directional {
                    direction,
                    irradiance,
                } => Light::Directional {
                    direction: v3(*direction),
                    irradiance: v3(*irradiance),
                },
                LightDesc::Point {
                    position,
                    intensity,
                } => Light::Point {
                    position: v3(*position),
                    intensity: v3(*intensity),
                },
                LightDesc::Ambient { radiance } => Light::Ambient {
                    radiance: v3(*radiance),
                },
            })
            .collect();
        scene.camera = self.camera.as_ref().map(|c| Camera {
            eye: v3(c.eye),
            target: v3(c.target),
            up: v3(c.up),
            yfov: c.yfov.get(),
            znear: c.znear.get(),
            zfar: c.zfar.get(),
        });
        scene
    }
}

/// The strategies `scene_render` runs.
pub const STRATEGIES: [Strategy; 7] = Strategy::EVERY_KIND;

thread_local! {
    /// One single-threaded renderer for the whole run: building a rayon
    /// pool per input would dominate the time per execution.
    static RENDERER: oit::cpu::CpuRenderer =
        oit::cpu::CpuRenderer::new(Some(1)).expect("a one-thread pool builds");
}

/// Renders on the CPU; panics (a finding) on an invalid value.
pub fn render(scene: &Scene, opts: &RenderOptions) -> Option<Frame> {
    let frame = RENDERER.with(|r| r.render(scene, opts)).ok()?;
    let bad = frame.count_invalid();
    assert_eq!(
        bad, 0,
        "{bad} invalid values with {} / {:?}",
        opts.strategy, opts.opacity
    );
    Some(frame)
}

/// `gltf_load`: loading never panics; a loaded scene renders without
/// invalid values.
pub fn check_gltf(data: &[u8]) {
    let Ok(scene) = oit::scene::gltf::load_slice(data, "fuzz") else {
        return;
    };
    let opts = RenderOptions {
        width: 16,
        height: 16,
        strategy: Strategy::ABuffer,
        ..RenderOptions::default()
    };
    render(&scene, &opts);
}

/// `scene_render`: every strategy and opacity model, no panic, no invalid
/// value, and peel-until-done equal to the A-buffer bit for bit.
pub fn check_scene(desc: &SceneDesc) {
    let scene = desc.to_scene();
    if std::env::var_os("OIT_FUZZ_PRINT").is_some() {
        eprintln!("{scene:#?}");
    }
    if scene.validate().is_err() {
        return;
    }
    for opacity in [OpacityModel::Exact, OpacityModel::Linear] {
        let mut abuffer = None;
        for strategy in STRATEGIES {
            let opts = RenderOptions {
                width: 8,
                height: 8,
                strategy,
                opacity,
                ..RenderOptions::default()
            };
            let frame = render(&scene, &opts);
            match strategy {
                Strategy::ABuffer => abuffer = frame,
                Strategy::Peel { max_layers: None } => {
                    if let (Some(a), Some(p)) = (&abuffer, &frame) {
                        let bits = |f: &Frame| -> Vec<u32> {
                            f.pixels.iter().flatten().map(|v| v.to_bits()).collect()
                        };
                        assert!(
                            bits(a) == bits(p),
                            "peel differs from the A-buffer ({opacity:?}):\n{:?}\n{:?}",
                            a.pixels,
                            p.pixels
                        );
                    }
                }
                _ => {}
            }
        }
    }
}
