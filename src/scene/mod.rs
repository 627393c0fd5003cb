//! The scene model: indexed triangle meshes in world space (node transforms
//! are flattened at load), materials, lights and a perspective camera.
//!
//! Scenes come from glTF files ([`gltf`](crate::scene::gltf)), from the
//! built-in [`presets`], or are built by hand. [`Scene::validate`] checks
//! everything a renderer relies on, so that bad data is an [`Error`], never a
//! panic or a NaN in a frame.

pub mod extreme;
pub mod field;
pub mod gltf;
mod illumination;
pub mod mipmap;
pub mod presets;

pub use illumination::Illumination;
pub use mipmap::MipLevel;

use crate::error::{Error, Result};
use glam::{Mat4, Vec2, Vec3, Vec4};

/// How normals vary across a triangle (see `shading::interpolate`).
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash, serde::Serialize, serde::Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum ShadingMode {
    /// One colour per primitive, lit with the face normal at the centroid.
    Flat,
    /// Illumination per vertex (averaged vertex normals), colours
    /// interpolated affinely in screen space.
    Gouraud,
    /// Normals interpolated perspective-correctly, renormalised, lit per fragment.
    Phong,
}

impl ShadingMode {
    /// All modes, in a fixed order.
    pub const ALL: [ShadingMode; 3] = [ShadingMode::Flat, ShadingMode::Gouraud, ShadingMode::Phong];
    /// Lower-case name, as the CLI writes it.
    pub fn name(self) -> &'static str {
        match self {
            ShadingMode::Flat => "flat",
            ShadingMode::Gouraud => "gouraud",
            ShadingMode::Phong => "phong",
        }
    }
}

impl std::str::FromStr for ShadingMode {
    type Err = Error;
    fn from_str(s: &str) -> Result<Self> {
        ShadingMode::ALL
            .into_iter()
            .find(|m| m.name() == s)
            .ok_or_else(|| Error::UnknownName {
                kind: "shading mode",
                name: s.to_string(),
                known: "flat, gouraud, phong".into(),
            })
    }
}

/// How the material's alpha is used (glTF `alphaMode`).
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum AlphaMode {
    /// Fully opaque: alpha is ignored.
    Opaque,
    /// Opaque where alpha >= cutoff, discarded elsewhere.
    Mask { cutoff: f32 },
    /// Translucent: composited by the chosen strategy.
    Blend,
}

/// A surface material. Opacity of a translucent fragment comes from an
/// optical depth per RGB channel:
/// `tau_c = -ln(1 - alpha) + absorption_c * thickness`, which the opacity
/// model (`shading::opacity`) turns into an opacity. With no absorption, the
/// exact model gives back `alpha` itself.
#[derive(Clone, Debug, PartialEq)]
pub struct Material {
    /// Name, for error messages and reports.
    pub name: String,
    /// Linear RGBA base colour factor (alpha included).
    pub base_color: Vec4,
    /// Index into [`Scene::textures`]: sRGB colour, linear alpha, multiplied with the factor.
    pub base_color_texture: Option<usize>,
    /// Linear emitted colour, added after lighting.
    pub emissive: Vec3,
    /// Illumination model and its parameters.
    pub illumination: Illumination,
    /// Shading mode (the render options may override it).
    pub shading: ShadingMode,
    /// Opaque, masked or blended.
    pub alpha_mode: AlphaMode,
    /// Absorption coefficient per RGB channel, per unit of length (>= 0).
    pub absorption: Vec3,
    /// Thickness of the slab the surface stands for, in scene units (>= 0).
    pub thickness: f32,
    /// Whether back faces are drawn (with flipped normals) or culled.
    pub double_sided: bool,
    /// No lighting: the colour is the base colour (KHR_materials_unlit).
    pub unlit: bool,
}

impl Default for Material {
    fn default() -> Self {
        Material {
            name: "default".into(),
            base_color: Vec4::ONE,
            base_color_texture: None,
            emissive: Vec3::ZERO,
            illumination: Illumination::DEFAULT,
            shading: ShadingMode::Phong,
            alpha_mode: AlphaMode::Opaque,
            absorption: Vec3::ZERO,
            thickness: 0.0,
            double_sided: false,
            unlit: false,
        }
    }
}

impl Material {
    /// Whether fragments of this material go to the compositor (rather than
    /// the opaque depth pass).
    pub fn is_translucent(&self) -> bool {
        matches!(self.alpha_mode, AlphaMode::Blend)
    }
}

/// How texture coordinates outside [0, 1] are wrapped.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Wrap {
    /// Tile the texture.
    Repeat,
    /// Tile it, mirrored every other time.
    MirroredRepeat,
    /// Repeat the edge texels.
    ClampToEdge,
}

/// An RGBA texture, decoded to linear f32 (colour from sRGB, alpha as is).
#[derive(Clone, Debug, PartialEq)]
pub struct Texture {
    /// Name, for error messages.
    pub name: String,
    /// Width in texels (> 0).
    pub width: u32,
    /// Height in texels (> 0).
    pub height: u32,
    /// Row-major texels, top row first, linear RGBA.
    pub texels: Vec<Vec4>,
    /// Wrap mode along u.
    pub wrap_u: Wrap,
    /// Wrap mode along v.
    pub wrap_v: Wrap,
    /// Mip levels 1, 2, ... below the base level (see [`mipmap`]), built by
    /// [`Texture::new`] or [`Texture::build_mips`]; sampling is trilinear
    /// over them. Empty: sampled bilinearly from the base level only (glTF's
    /// `NEAREST` and `LINEAR` minification filters), and minified textures alias.
    pub mips: Vec<MipLevel>,
}

/// A light. Radiometric quantities are linear RGB; a white Lambertian
/// surface facing a directional light of `irradiance` 1 reflects 1/pi of it,
/// so presets use irradiance pi for a unit result.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum Light {
    /// Parallel light travelling along `direction` (normalised at use).
    Directional { direction: Vec3, irradiance: Vec3 },
    /// Point light with inverse-square falloff.
    Point { position: Vec3, intensity: Vec3 },
    /// Constant ambient light, weighted by the material's ambient term.
    Ambient { radiance: Vec3 },
}

/// A perspective camera (right-handed, looking down -Z in view space).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Camera {
    /// Eye position in world space.
    pub eye: Vec3,
    /// Point looked at.
    pub target: Vec3,
    /// Up direction.
    pub up: Vec3,
    /// Vertical field of view, radians, in (0, pi).
    pub yfov: f32,
    /// Near plane distance (> 0).
    pub znear: f32,
    /// Far plane distance (> znear).
    pub zfar: f32,
}

impl Camera {
    /// World-to-view matrix.
    pub fn view(&self) -> Mat4 {
        Mat4::look_at_rh(self.eye, self.target, self.up)
    }
    /// View-to-clip matrix with Vulkan/wgpu conventions (depth in [0, 1]).
    pub fn projection(&self, aspect: f32) -> Mat4 {
        Mat4::perspective_rh(self.yfov, aspect, self.znear, self.zfar)
    }
    /// A camera that frames the bounding box `[lo, hi]` from the +Z side,
    /// slightly above, with the whole box in view.
    pub fn framing(lo: Vec3, hi: Vec3) -> Camera {
        let center = (lo + hi) * 0.5;
        let radius = ((hi - lo).length() * 0.5).max(1e-6);
        let yfov = 45f32.to_radians();
        let dist = radius / (yfov * 0.5).sin() * 1.05;
        let dir = Vec3::new(0.35, 0.45, 1.0).normalize();
        Camera {
            eye: center + dir * dist,
            target: center,
            up: Vec3::Y,
            yfov,
            znear: (dist - radius * 1.5).max(dist * 1e-3),
            zfar: dist + radius * 1.5,
        }
    }
}

/// One triangle mesh in world space: a primitive of a node, with its material.
/// Painter's object order sorts whole meshes.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct Mesh {
    /// Where it came from, e.g. `node 'Duck' / mesh 'LOD3spShape' primitive 0`.
    pub name: String,
    /// Positions, world space.
    pub positions: Vec<Vec3>,
    /// Unit normals, world space (computed at load when the file has none).
    pub normals: Vec<Vec3>,
    /// Tangents (xyz, w = bitangent sign), world space, when the file has them.
    pub tangents: Option<Vec<Vec4>>,
    /// Texture coordinates.
    pub uvs: Option<Vec<Vec2>>,
    /// Linear RGBA vertex colours.
    pub colors: Option<Vec<Vec4>>,
    /// Triangles as vertex index triples.
    pub indices: Vec<[u32; 3]>,
    /// Index into [`Scene::materials`].
    pub material: usize,
}

/// A scene ready to render.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct Scene {
    /// Name (preset name or file name).
    pub name: String,
    /// Meshes, in submission order.
    pub meshes: Vec<Mesh>,
    /// Materials.
    pub materials: Vec<Material>,
    /// Textures.
    pub textures: Vec<Texture>,
    /// Lights (a scene without any is lit by [`Scene::default_lights`]).
    pub lights: Vec<Light>,
    /// Camera; `None` frames the scene's bounds.
    pub camera: Option<Camera>,
}

/// Area-weighted vertex normals: each face adds its unnormalised cross
/// product (twice its area times its unit normal) to its three vertices.
/// Vertices touched by no non-degenerate face get +Z.
pub fn vertex_normals(positions: &[Vec3], indices: &[[u32; 3]]) -> Vec<Vec3> {
    let mut n = vec![Vec3::ZERO; positions.len()];
    for t in indices {
        let [a, b, c] = t.map(|i| positions[i as usize]);
        let f = (b - a).cross(c - a);
        for &i in t {
            n[i as usize] += f;
        }
    }
    n.into_iter()
        .map(|v| v.try_normalize().unwrap_or(Vec3::Z))
        .collect()
}

/// Loads a scene by the name a user gives it: a `.gltf`/`.glb` file (by its
/// extension, or any existing file), else a preset spec
/// ([`presets::build`]: `name` or `name:key=value,...`).
pub fn load(spec: &str) -> Result<Scene> {
    let path = std::path::Path::new(spec);
    let is_file = path
        .extension()
        .is_some_and(|e| e.eq_ignore_ascii_case("gltf") || e.eq_ignore_ascii_case("glb"))
        || path.is_file();
    if is_file {
        gltf::load(path)
    } else {
        presets::build(spec)
    }
}

/// [`load`], then every material made translucent with `force_alpha`
/// where one is given ([`Scene::force_alpha`]).
pub fn load_with_alpha(spec: &str, force_alpha: Option<f32>) -> Result<Scene> {
    let mut scene = load(spec)?;
    if let Some(a) = force_alpha {
        scene.force_alpha(a)?;
    }
    Ok(scene)
}

impl Scene {
    /// Total triangle count.
    pub fn triangle_count(&self) -> usize {
        self.meshes.iter().map(|m| m.indices.len()).sum()
    }

    /// Axis-aligned bounds of all positions, `None` for an empty scene.
    pub fn bounds(&self) -> Option<(Vec3, Vec3)> {
        let mut it = self.meshes.iter().flat_map(|m| m.positions.iter().copied());
        let first = it.next()?;
        Some(it.fold((first, first), |(lo, hi), p| (lo.min(p), hi.max(p))))
    }

    /// The scene's camera, or one that frames its bounds.
    pub fn camera_or_framing(&self) -> Camera {
        self.camera.unwrap_or_else(|| {
            let (lo, hi) = self
                .bounds()
                .unwrap_or((Vec3::splat(-1.0), Vec3::splat(1.0)));
            Camera::framing(lo, hi)
        })
    }

    /// The lights used when a scene has none: a key light from the upper
    /// left behind the camera, a dimmer fill, and some ambient.
    pub fn default_lights() -> Vec<Light> {
        vec![
            Light::Directional {
                direction: Vec3::new(0.4, -0.7, -0.6),
                irradiance: Vec3::splat(2.4),
            },
            Light::Directional {
                direction: Vec3::new(-0.6, -0.2, -0.5),
                irradiance: Vec3::splat(0.8),
            },
            Light::Ambient {
                radiance: Vec3::splat(0.25),
            },
        ]
    }

    /// Makes every material translucent with opacity `alpha` (texture alpha
    /// is ignored, absorption kept): the user who wants to look inside an
    /// opaque model. Materials become double-sided so that the inside shows.
    pub fn force_alpha(&mut self, alpha: f32) -> Result<()> {
        if !(0.0..=1.0).contains(&alpha) {
            return Err(Error::option(
                "force-alpha",
                format!("{alpha} is not in [0, 1]"),
            ));
        }
        for m in &mut self.materials {
            m.alpha_mode = AlphaMode::Blend;
            m.base_color.w = alpha;
            m.double_sided = true;
        }
        for t in &mut self.textures {
            for texel in &mut t.texels {
                texel.w = 1.0;
            }
            for texel in t.mips.iter_mut().flat_map(|l| &mut l.texels) {
                texel.w = 1.0;
            }
        }
        Ok(())
    }

    /// Checks everything the renderers rely on; the error names the mesh,
    /// triangle or vertex and what was wrong.
    pub fn validate(&self) -> Result<()> {
        for (mi, m) in self.materials.iter().enumerate() {
            let at = || format!("material {mi} '{}'", m.name);
            let finite4 =
                m.base_color.is_finite() && m.emissive.is_finite() && m.absorption.is_finite();
            if !finite4 || !m.thickness.is_finite() {
                return Err(Error::scene(
                    at(),
                    "non-finite colour, emission, absorption or thickness",
                ));
            }
            if !(0.0..=1.0).contains(&m.base_color.w) {
                return Err(Error::scene(
                    at(),
                    format!("opacity {} is outside [0, 1]", m.base_color.w),
                ));
            }
            if m.base_color.truncate().min_element() < 0.0 || m.emissive.min_element() < 0.0 {
                return Err(Error::scene(at(), "negative colour or emission"));
            }
            if m.absorption.min_element() < 0.0 || m.thickness < 0.0 {
                return Err(Error::scene(
                    at(),
                    format!(
                        "negative absorption {:?} or thickness {}",
                        m.absorption.to_array(),
                        m.thickness
                    ),
                ));
            }
            if let AlphaMode::Mask { cutoff } = m.alpha_mode {
                if !cutoff.is_finite() {
                    return Err(Error::scene(at(), "non-finite alpha cutoff"));
                }
            }
            if let Some(t) = m.base_color_texture {
                if t >= self.textures.len() {
                    return Err(Error::scene(
                        at(),
                        format!(
                            "texture {t} does not exist ({} textures)",
                            self.textures.len()
                        ),
                    ));
                }
            }
            m.illumination
                .validate()
                .map_err(|e| Error::scene(at(), e))?;
        }
        for (ti, t) in self.textures.iter().enumerate() {
            if t.width == 0
                || t.height == 0
                || t.texels.len() != t.width as usize * t.height as usize
            {
                return Err(Error::scene(
                    format!("texture {ti} '{}'", t.name),
                    format!(
                        "size {}x{} with {} texels",
                        t.width,
                        t.height,
                        t.texels.len()
                    ),
                ));
            }
            if t.mips.len() >= mipmap::MAX_MIP_LEVELS {
                return Err(Error::scene(
                    format!("texture {ti} '{}'", t.name),
                    format!(
                        "{} mip levels below the base, at most {}",
                        t.mips.len(),
                        mipmap::MAX_MIP_LEVELS - 1
                    ),
                ));
            }
            for (k, l) in t.mips.iter().enumerate() {
                let want = mipmap::level_size(t.width, t.height, k + 1);
                if (l.width, l.height) != want
                    || l.texels.len() != l.width as usize * l.height as usize
                {
                    return Err(Error::scene(
                        format!("texture {ti} '{}' mip level {}", t.name, k + 1),
                        format!(
                            "size {}x{} with {} texels, expected {}x{}",
                            l.width,
                            l.height,
                            l.texels.len(),
                            want.0,
                            want.1
                        ),
                    ));
                }
            }
        }
        for m in &self.meshes {
            validate_mesh(m, self.materials.len())?;
        }
        for (li, l) in self.lights.iter().enumerate() {
            let ok = match *l {
                Light::Directional {
                    direction,
                    irradiance,
                } => {
                    direction.is_finite()
                        && direction.length_squared() > 0.0
                        && irradiance.is_finite()
                        && irradiance.min_element() >= 0.0
                }
                Light::Point {
                    position,
                    intensity,
                } => {
                    position.is_finite() && intensity.is_finite() && intensity.min_element() >= 0.0
                }
                Light::Ambient { radiance } => {
                    radiance.is_finite() && radiance.min_element() >= 0.0
                }
            };
            if !ok {
                return Err(Error::scene(
                    format!("light {li}"),
                    "non-finite or negative value, or zero direction",
                ));
            }
        }
        if let Some(c) = &self.camera {
            let ok = c.eye.is_finite()
                && c.target.is_finite()
                && c.up.is_finite()
                && (c.target - c.eye).length_squared() > 0.0
                && (c.target - c.eye).cross(c.up).length_squared() > 0.0
                && c.yfov > 0.0
                && c.yfov < std::f32::consts::PI
                && c.znear > 0.0
                && c.zfar > c.znear
                && c.zfar.is_finite();
            if !ok {
                return Err(Error::scene("camera", format!("degenerate camera {c:?}")));
            }
        }
        Ok(())
    }
}

fn validate_mesh(m: &Mesh, materials: usize) -> Result<()> {
    let at = |what: String| format!("{}: {what}", m.name);
    let n = m.positions.len();
    if m.material >= materials {
        return Err(Error::scene(
            at("material".into()),
            format!(
                "material {} does not exist ({materials} materials)",
                m.material
            ),
        ));
    }
    if m.normals.len() != n {
        return Err(Error::scene(
            at("normals".into()),
            format!("{} normals for {n} positions", m.normals.len()),
        ));
    }
    let lens = [
        ("tangents", m.tangents.as_ref().map(Vec::len)),
        ("uvs", m.uvs.as_ref().map(Vec::len)),
        ("colors", m.colors.as_ref().map(Vec::len)),
    ];
    for (name, len) in lens {
        if let Some(len) = len {
            if len != n {
                return Err(Error::scene(
                    at(name.into()),
                    format!("{len} values for {n} positions"),
                ));
            }
        }
    }
    if let Some(i) = m.positions.iter().position(|p| !p.is_finite()) {
        return Err(Error::scene(
            at(format!("vertex {i}")),
            format!("non-finite position {:?}", m.positions[i].to_array()),
        ));
    }
    if let Some(i) = m.normals.iter().position(|p| !p.is_finite()) {
        return Err(Error::scene(at(format!("vertex {i}")), "non-finite normal"));
    }
    if let Some(i) = m.uvs.iter().flatten().position(|p| !p.is_finite()) {
        return Err(Error::scene(
            at(format!("vertex {i}")),
            "non-finite texture coordinate",
        ));
    }
    if let Some(i) = m.colors.iter().flatten().position(|p| !p.is_finite()) {
        return Err(Error::scene(
            at(format!("vertex {i}")),
            "non-finite vertex colour",
        ));
    }
    for (ti, t) in m.indices.iter().enumerate() {
        if let Some(&bad) = t.iter().find(|&&i| i as usize >= n) {
            return Err(Error::scene(
                at(format!("triangle {ti}")),
                format!("index {bad} out of range ({n} vertices)"),
            ));
        }
        // In f64 so that tiny but valid triangles (scale 1e-20) do not underflow.
        let [a, b, c] = t.map(|i| m.positions[i as usize].as_dvec3());
        if (b - a).cross(c - a) == glam::DVec3::ZERO {
            return Err(Error::scene(
                at(format!("triangle {ti}")),
                format!("zero-area triangle (vertices {} {} {})", t[0], t[1], t[2]),
            ));
        }
    }
    Ok(())
}
