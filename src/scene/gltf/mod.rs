//! glTF 2.0 import: `.gltf` (external or embedded base64 data) and `.glb`,
//! flattened into a [`Scene`] of world-space triangle meshes.
//!
//! # What is read, and how it maps onto the scene model
//!
//! 1. **Nodes.** The default scene, else the first scene, else every root
//!    node (a node nobody lists as a child) is walked depth first. A node's
//!    world transform is the product of its ancestors' local transforms and
//!    its own. Positions go through it; normals through its cofactor matrix
//!    (the inverse-transpose scaled by the determinant, which stays defined for
//!    a singular transform), renormalised; tangents through its linear part,
//!    with `w` multiplied by the sign of the determinant (a mirror flips the
//!    handedness of the tangent frame). A transform with a negative
//!    determinant swaps two indices of every triangle, so that front faces
//!    stay front. Skins and morph targets are ignored (the rest pose is
//!    imported), as are animations and `EXT_mesh_gpu_instancing`.
//! 2. **Primitives.** Each (node, primitive) pair becomes one [`Mesh`], named
//!    like `node 'Duck' / mesh 'LOD3spShape' primitive 0` (`node 3` when
//!    unnamed). `TRIANGLES`, `TRIANGLE_STRIP` and `TRIANGLE_FAN` are imported
//!    (strips and fans converted with the winding the specification gives).
//!    `POINTS` and the `LINES` modes are skipped and listed in
//!    [`LoadReport::skipped_primitives`]: they enclose no area, so there is
//!    nothing in them to composite. Non-indexed primitives get sequential
//!    indices.
//! 3. **Attributes.** `POSITION` (required), `NORMAL` (area-weighted
//!    [`vertex_normals`] when absent, and for any vertex whose stored normal
//!    has zero length), `TANGENT`, `TEXCOORD_0` and `COLOR_0`. Every
//!    component type is accepted and converted to `f32` following the
//!    specification: normalized integers map to [0, 1] (unsigned) or
//!    [-1, 1] (signed), other integers are cast (`KHR_mesh_quantization`).
//!    Accessors are decoded by this module rather than by the `gltf` crate's
//!    readers, whose wrappers panic on several kinds of malformed files
//!    (see rule 8); the conversions are the same.
//! 4. **Materials.** `baseColorFactor` (linear RGBA) times `baseColorTexture`
//!    (decoded to a [`Texture`]: colour from sRGB to linear with
//!    [`srgb_to_linear`], alpha kept linear, rows top first, sampler wrap
//!    modes mapped to [`Wrap`]; a mip chain is built unless the sampler's
//!    minification filter is `NEAREST` or `LINEAR`, and sampling is then
//!    trilinear whatever the `*_MIPMAP_*` filter asks, bilinear otherwise;
//!    the magnification filter is ignored, magnified textures are bilinear).
//!    Only `TEXCOORD_0` is supported: a texture that names another set falls
//!    back to set 0, with a line in [`LoadReport::notes`]. `alphaMode` maps to
//!    [`AlphaMode`] (`alphaCutoff` defaults to 0.5), `doubleSided` to
//!    `double_sided`, `KHR_materials_unlit` to `unlit`, `emissiveFactor` to
//!    `emissive` (the emissive texture is ignored, as are normal, occlusion
//!    and metallic-roughness textures). A primitive without a material gets a
//!    default one (white, opaque), appended after the file's materials.
//! 5. **Illumination.** Imported materials use the Blinn-Phong model of
//!    [`Illumination::DEFAULT`], with the metallic-roughness parameters mapped
//!    crudely onto it: `shininess = 2 / r^4 - 2` (the Blinn-Phong exponent
//!    whose lobe matches a Beckmann distribution of roughness `r^2`), clamped
//!    to [1, 1e4]; `ks = 0.04 + 0.96 m` (dielectric to metal reflectance);
//!    `kd = 1 - 0.75 m` (a metal keeps a quarter of its diffuse so that its
//!    colour still shows, since the Blinn-Phong lobe is white). Shading mode
//!    Phong.
//! 6. **Opacity.** A surface alpha `a` (factor times texture times vertex
//!    colour) stands for an optical depth `-ln(1 - a)` (see [`Material`] and
//!    `shading::opacity`): the exact opacity model gives back `a` itself, the
//!    linearised one gives `min(-ln(1 - a), 1)`, which exceeds `a` (by
//!    `a^2/2` for small `a`). `KHR_materials_volume` adds
//!    `absorption * thickness` to it per channel, with
//!    `absorption_c = -ln(attenuationColor_c) / attenuationDistance` (0 where
//!    the colour is 1 or the distance infinite; [`FULL_ABSORPTION`]` /
//!    distance` where the colour is 0, a large finite value) and
//!    `thickness = thicknessFactor` (thickness texture ignored).
//!    `KHR_materials_transmission` with `transmissionFactor t > 0` makes the
//!    material [`AlphaMode::Blend`] with its alpha multiplied by `1 - t`
//!    (the transmission texture is ignored).
//! 7. **Camera and lights.** The first node with a perspective camera, in the
//!    depth-first order of the walk, gives the camera: eye at the node's
//!    origin, looking down its -Z, up its +Y; `yfov` and `znear` from the
//!    file, `zfar` from the file or, for an infinite projection, the larger of
//!    `1000 * znear` and twice the distance from the eye to the farthest
//!    corner of the scene's bounds. The target (the point an orbit turns
//!    about) is the point of the view ray nearest the centre of the
//!    scene's bounds when that lies beyond `znear`, else a unit in front of
//!    the eye. The aspect ratio is the renderer's.
//!    Orthographic cameras are ignored (a line in [`LoadReport::notes`]).
//!    Without a camera [`Scene::camera`] is `None` and the renderer frames the
//!    bounds. Lights are not imported: the scene's light list stays empty,
//!    so the renderer uses [`Scene::default_lights`].
//! 8. **Bad input is an error, never a panic.** The container (GLB header and
//!    chunks) and accessors are parsed here with checked arithmetic and
//!    bounds-checked slices; `data:` URIs are decoded with the `base64`
//!    crate and relative URIs' `%XX` escapes with `percent-encoding`, after
//!    checking that every escape is well formed. The JSON is deserialised
//!    with `gltf-json` (serde) alone: the `gltf` crate is not a dependency,
//!    because its `Document` validation and wrappers index without checking
//!    in places (a `POSITION` accessor index out of range, a perspective
//!    camera without its properties, an image with neither URI nor buffer
//!    view, a GLB length field under 12, a relative URI whose percent-escapes
//!    are not UTF-8, an accessor of count 0). Every object reference is
//!    resolved with `get`. The result is checked with [`Scene::validate`],
//!    whose error is returned as [`Error::Gltf`] with the file name.
//! 9. **Degenerate triangles.** glTF allows triangles with a repeated index or
//!    zero area; [`Scene::validate`] rejects them. The importer returns an
//!    [`Error::Gltf`] naming the mesh, primitive and triangle (the policy
//!    chosen after checking that the shared test files contain none; see
//!    `tests/gltf.rs`). [`LoadReport::degenerate_triangles_skipped`] stays in
//!    the report for a future lenient mode and is 0 today.
//! 10. **Size limits.** At most [`MAX_VERTICES`] vertices and
//!     [`MAX_TRIANGLES`] triangles after flattening (an accessor without a
//!     buffer view is all zeros and costs no file bytes, so its count alone
//!     is bounded), and textures of at most [`MAX_TEXTURE_SIZE`] texels a
//!     side, so that a small hostile file cannot ask for unbounded memory.
//!
//! # Files
//!
//! This file holds the entry points and the importer's state; each concern
//! has its own file: `container.rs` (GLB chunks, buffers, URIs), `accessors.rs`
//! (typed, sparse and index reads), `nodes.rs` (hierarchy, transforms,
//! camera), `primitives.rs` (triangles and vertex attributes to a [`Mesh`]),
//! `materials.rs` (materials and their KHR extensions) and `textures.rs`
//! (textures, samplers, images).
//!
//! [`AlphaMode`]: crate::scene::AlphaMode
//! [`AlphaMode::Blend`]: crate::scene::AlphaMode::Blend
//! [`Illumination::DEFAULT`]: crate::scene::Illumination::DEFAULT
//! [`Material`]: crate::scene::Material
//! [`Mesh`]: crate::scene::Mesh
//! [`Texture`]: crate::scene::Texture
//! [`srgb_to_linear`]: crate::frame::srgb_to_linear
//! [`vertex_normals`]: crate::scene::vertex_normals

mod accessors;
mod container;
mod materials;
mod nodes;
mod primitives;
mod textures;

use crate::error::{Error, Result};
use crate::scene::{Scene, Wrap};
use gltf_json as json;
use std::collections::HashMap;
use std::path::Path;
use textures::{Decoded, ImageKey};

/// Most vertices a scene may have after flattening (all meshes together).
pub const MAX_VERTICES: usize = 1 << 24;
/// Most triangles a scene may have after flattening (all meshes together).
pub const MAX_TRIANGLES: usize = 1 << 24;
/// Largest texture width or height accepted, in texels.
pub const MAX_TEXTURE_SIZE: u32 = 8192;
/// Absorption times attenuation distance used for a channel whose
/// `attenuationColor` is 0 (which would be infinite): `e^-1e4` is 0 in f32,
/// so any slab a thousandth of the distance thick is opaque in that channel.
pub const FULL_ABSORPTION: f32 = 1e4;

/// What the importer left out or changed, beside the [`Scene`] it returns.
#[derive(Clone, Debug, Default, PartialEq)]
#[non_exhaustive]
pub struct LoadReport {
    /// Triangles dropped because they had a repeated index or zero area in
    /// world space. Always 0 at present: such triangles are an error (see
    /// the module documentation, rule 9).
    pub degenerate_triangles_skipped: usize,
    /// Primitives not imported, each as `mesh name: reason` (points and
    /// lines, primitives left without triangles).
    pub skipped_primitives: Vec<String>,
    /// Everything else worth knowing: ignored cameras, texture coordinate
    /// sets that fell back to `TEXCOORD_0`, trailing indices dropped.
    pub notes: Vec<String>,
}

/// Loads a `.gltf` or `.glb` file. External buffers and images are resolved
/// relative to the file's folder.
pub fn load(path: &Path) -> Result<Scene> {
    load_with_report(path).map(|r| r.0)
}

/// [`load`], with the [`LoadReport`] of what was skipped or changed.
pub fn load_with_report(path: &Path) -> Result<(Scene, LoadReport)> {
    let bytes = std::fs::read(path).map_err(|source| Error::Io {
        path: path.to_path_buf(),
        source,
    })?;
    let file = path.display().to_string();
    let name = path
        .file_name()
        .map(|n| n.to_string_lossy().into_owned())
        .unwrap_or_else(|| file.clone());
    let base = match path.parent() {
        Some(p) if !p.as_os_str().is_empty() => p,
        _ => Path::new("."),
    };
    import(&bytes, file, name, Some(base))
}

/// Loads glTF from memory: a GLB, or JSON glTF whose buffers and images are
/// embedded (`data:` URIs or the GLB's binary chunk). An external URI is an
/// error that names it. `name` names the scene and appears in errors.
///
/// Never panics, whatever the bytes.
///
/// ```
/// let err = oit::scene::gltf::load_slice(b"", "empty").unwrap_err();
/// assert!(err.to_string().contains("empty"));
/// ```
pub fn load_slice(bytes: &[u8], name: &str) -> Result<Scene> {
    load_slice_with_report(bytes, name).map(|r| r.0)
}

/// [`load_slice`], with the [`LoadReport`] of what was skipped or changed.
pub fn load_slice_with_report(bytes: &[u8], name: &str) -> Result<(Scene, LoadReport)> {
    import(bytes, name.to_string(), name.to_string(), None)
}

/// The import, step by step: container, JSON, asset check, buffers, node
/// walk (meshes, materials, textures and camera on the way), far plane,
/// validation.
fn import(
    bytes: &[u8],
    file: String,
    name: String,
    base: Option<&Path>,
) -> Result<(Scene, LoadReport)> {
    let fail = |location: &str, message: String| Error::Gltf {
        file: file.clone(),
        location: location.into(),
        message,
    };
    let (json_bytes, bin) = container::split(bytes).map_err(|m| fail("container", m))?;
    let root: json::Root =
        json::deserialize::from_slice(json_bytes).map_err(|e| fail("JSON", e.to_string()))?;
    let mut im = Importer::new(file.clone(), root, base, name);
    im.check_asset()?;
    im.load_buffers(bin)?;
    im.walk()?;
    im.finish_camera();
    let Importer { scene, report, .. } = im;
    scene.validate().map_err(|e| match e {
        Error::InvalidScene { location, message } => Error::Gltf {
            file,
            location,
            message,
        },
        other => other,
    })?;
    Ok((scene, report))
}

/// The importer's state: the parsed file, what has been converted so far
/// (each glTF object at most once), and the scene being built.
struct Importer<'p> {
    file: String,
    root: json::Root,
    /// Buffer contents, each cut to its `byteLength`.
    buffers: Vec<Vec<u8>>,
    base: Option<&'p Path>,
    scene: Scene,
    report: LoadReport,
    /// glTF material index to scene material index, filled lazily.
    materials: Vec<Option<usize>>,
    default_material: Option<usize>,
    /// (image, wrap u, wrap v, mipmapped) and the scene texture made of it (few
    /// entries: a linear search, and `Wrap` need not be `Hash`).
    textures: Vec<((ImageKey, Wrap, Wrap, bool), usize)>,
    images: HashMap<ImageKey, Decoded>,
    vertices: usize,
    triangles: usize,
    camera_seen: bool,
}

impl<'p> Importer<'p> {
    fn new(file: String, root: json::Root, base: Option<&'p Path>, name: String) -> Self {
        Importer {
            file,
            root,
            buffers: Vec::new(),
            base,
            scene: Scene {
                name,
                ..Scene::default()
            },
            report: LoadReport::default(),
            materials: Vec::new(),
            default_material: None,
            textures: Vec::new(),
            images: HashMap::new(),
            vertices: 0,
            triangles: 0,
            camera_seen: false,
        }
    }

    /// Element `i` of the file's `list` of objects, or an error at
    /// `location` saying that `what i` does not exist among so many `plural`.
    fn find<'a, T>(
        &self,
        list: &'a [T],
        (what, i, plural): (&str, usize, &str),
        location: impl Into<String>,
    ) -> Result<&'a T> {
        list.get(i).ok_or_else(|| {
            self.err(
                location,
                format!("{what} {i} does not exist ({} {plural})", list.len()),
            )
        })
    }

    /// An [`Error::Gltf`] of this file at `location`.
    fn err(&self, location: impl Into<String>, message: impl Into<String>) -> Error {
        Error::Gltf {
            file: self.file.clone(),
            location: location.into(),
            message: message.into(),
        }
    }
}

/// `kind 'name'` for a named glTF object, `kind index` otherwise.
fn label(kind: &str, index: usize, name: Option<&str>) -> String {
    match name {
        Some(n) => format!("{kind} '{n}'"),
        None => format!("{kind} {index}"),
    }
}
