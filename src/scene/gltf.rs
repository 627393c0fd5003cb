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
//!    corner of the scene's bounds. The aspect ratio is the renderer's.
//!    Orthographic cameras are ignored (a line in [`LoadReport::notes`]).
//!    Without a camera [`Scene::camera`] is `None` and the renderer frames the
//!    bounds. Lights are not imported: the scene's light list stays empty,
//!    so the renderer uses [`Scene::default_lights`].
//! 8. **Bad input is an error, never a panic.** The container (GLB header and
//!    chunks), base64 data and accessors are parsed here with checked
//!    arithmetic and bounds-checked slices; the JSON is deserialised with
//!    `gltf::json` (serde) but not passed through `gltf::Document`, because
//!    the crate's validation and wrappers index without checking in places
//!    (a `POSITION` accessor index out of range, a perspective camera without
//!    its properties, an image with neither URI nor buffer view, a GLB
//!    length field under 12, a relative URI whose percent-escapes are not
//!    UTF-8, an accessor of count 0). Every object reference is resolved with
//!    `get`. The result is checked with [`Scene::validate`], whose error is
//!    returned as [`Error::Gltf`] with the file name.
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

use crate::error::{Error, Result};
use crate::frame::srgb_to_linear;
use crate::scene::{
    vertex_normals, AlphaMode, Camera, Illumination, Material, Mesh, Scene, ShadingMode, Texture,
    Wrap,
};
use glam::{DVec3, Mat3, Mat4, Quat, Vec2, Vec3, Vec4};
use gltf::json;
use gltf::json::accessor::{ComponentType, GenericComponentType, Type as AccessorType};
use gltf::json::mesh::{Mode, Semantic};
use gltf::json::validation::Checked;
use std::collections::HashMap;
use std::path::Path;
use std::rc::Rc;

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

/// Extensions that a file may list in `extensionsRequired`.
const SUPPORTED_REQUIRED: [&str; 4] = [
    "KHR_materials_unlit",
    "KHR_materials_volume",
    "KHR_materials_transmission",
    "KHR_mesh_quantization",
];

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
    let (json_bytes, bin) = split_container(bytes).map_err(|m| fail("container", m))?;
    let root: json::Root =
        json::deserialize::from_slice(json_bytes).map_err(|e| fail("JSON", e.to_string()))?;
    let mut im = Importer {
        file: file.clone(),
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
    };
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

/// Splits GLB into its JSON and BIN chunks, or returns JSON text as is.
fn split_container(bytes: &[u8]) -> std::result::Result<(&[u8], Option<&[u8]>), String> {
    if bytes.is_empty() {
        return Err("empty input (neither GLB nor JSON)".into());
    }
    if !bytes.starts_with(b"glTF") {
        // JSON glTF; a UTF-8 byte order mark is tolerated.
        return Ok((bytes.strip_prefix(b"\xEF\xBB\xBF").unwrap_or(bytes), None));
    }
    let word = |at: usize| -> Option<u32> {
        bytes
            .get(at..at + 4)?
            .try_into()
            .ok()
            .map(u32::from_le_bytes)
    };
    let (Some(version), Some(length)) = (word(4), word(8)) else {
        return Err(format!(
            "truncated GLB header ({} bytes, 12 needed)",
            bytes.len()
        ));
    };
    if version != 2 {
        return Err(format!("GLB version {version} is not supported (only 2)"));
    }
    let length = length as usize;
    if length < 12 || length > bytes.len() {
        return Err(format!(
            "GLB header gives a length of {length} bytes but the data has {} (truncated file?)",
            bytes.len()
        ));
    }
    let mut at = 12;
    let mut json = None;
    let mut bin = None;
    let mut chunk = 0;
    while at < length {
        let (Some(len), Some(kind)) = (word(at), bytes.get(at + 4..at + 8)) else {
            return Err(format!("truncated GLB chunk header at byte {at}"));
        };
        let start = at + 8;
        let end = start.checked_add(len as usize).filter(|&e| e <= length);
        let Some(data) = end.and_then(|e| bytes.get(start..e)) else {
            return Err(format!(
                "GLB chunk {chunk} at byte {at} claims {len} bytes, past the end of the data ({length} bytes; truncated file?)"
            ));
        };
        match (chunk, kind) {
            (0, b"JSON") => json = Some(data),
            (0, _) => {
                return Err(format!(
                    "the first GLB chunk must be JSON, found {:?}",
                    String::from_utf8_lossy(kind)
                ))
            }
            (1, b"BIN\0") => bin = Some(data),
            // Unknown chunks are ignored, as the specification asks.
            _ => {}
        }
        chunk += 1;
        // Chunks are 4-byte aligned; a writer that forgot the padding is tolerated.
        at = start + data.len();
        at = at.saturating_add(3) & !3;
    }
    match json {
        Some(j) => Ok((j, bin)),
        None => Err("GLB without a JSON chunk".into()),
    }
}

/// Decodes standard or URL-safe base64, ignoring ASCII whitespace; `None`
/// on any other character, data after padding, or a dangling character.
fn decode_base64(s: &str) -> Option<Vec<u8>> {
    let mut out = Vec::with_capacity(s.len() / 4 * 3 + 3);
    let (mut acc, mut bits, mut padded) = (0u32, 0u32, false);
    for c in s.bytes() {
        let v = match c {
            b'A'..=b'Z' => c - b'A',
            b'a'..=b'z' => c - b'a' + 26,
            b'0'..=b'9' => c - b'0' + 52,
            b'+' | b'-' => 62,
            b'/' | b'_' => 63,
            b'=' => {
                padded = true;
                continue;
            }
            b' ' | b'\t' | b'\r' | b'\n' => continue,
            _ => return None,
        };
        if padded {
            return None;
        }
        acc = (acc << 6) | u32::from(v);
        bits += 6;
        if bits >= 8 {
            bits -= 8;
            out.push((acc >> bits) as u8);
            acc &= (1 << bits) - 1;
        }
    }
    (bits < 6).then_some(out)
}

/// Decodes `%XX` escapes of a relative URI; `None` if they do not form UTF-8.
fn percent_decode(uri: &str) -> Option<String> {
    let b = uri.as_bytes();
    let mut out = Vec::with_capacity(b.len());
    let mut i = 0;
    while let Some(&c) = b.get(i) {
        if c == b'%' {
            let hex = b
                .get(i + 1..i + 3)
                .and_then(|h| std::str::from_utf8(h).ok());
            out.push(u8::from_str_radix(hex?, 16).ok()?);
            i += 3;
        } else {
            out.push(c);
            i += 1;
        }
    }
    String::from_utf8(out).ok()
}

/// Where an image's bytes come from (images sharing a source decode once).
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash)]
enum ImageKey {
    View(usize),
    Image(usize),
}

/// A decoded image: width, height, linear texels.
type Decoded = Rc<(u32, u32, Vec<Vec4>)>;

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

/// Raw layout of an accessor's elements, bounds already checked.
struct Layout<'b> {
    /// The buffer view's bytes (empty without a view).
    data: &'b [u8],
    offset: usize,
    stride: usize,
    count: usize,
    dims: usize,
    ct: ComponentType,
    normalized: bool,
}

fn read_component(b: &[u8], ct: ComponentType, normalized: bool) -> Option<f32> {
    Some(match ct {
        ComponentType::F32 => f32::from_le_bytes(b.try_into().ok()?),
        ComponentType::U8 => {
            let v = f32::from(*b.first()?);
            if normalized {
                v / 255.0
            } else {
                v
            }
        }
        ComponentType::I8 => {
            let v = f32::from(*b.first()? as i8);
            if normalized {
                (v / 127.0).max(-1.0)
            } else {
                v
            }
        }
        ComponentType::U16 => {
            let v = f32::from(u16::from_le_bytes(b.try_into().ok()?));
            if normalized {
                v / 65535.0
            } else {
                v
            }
        }
        ComponentType::I16 => {
            let v = f32::from(i16::from_le_bytes(b.try_into().ok()?));
            if normalized {
                (v / 32767.0).max(-1.0)
            } else {
                v
            }
        }
        ComponentType::U32 => {
            let v = u32::from_le_bytes(b.try_into().ok()?) as f64;
            (if normalized { v / u32::MAX as f64 } else { v }) as f32
        }
    })
}

fn read_index(b: &[u8], ct: ComponentType) -> Option<u32> {
    match ct {
        ComponentType::U8 => b.first().map(|&v| u32::from(v)),
        ComponentType::U16 => Some(u32::from(u16::from_le_bytes(b.try_into().ok()?))),
        ComponentType::U32 => Some(u32::from_le_bytes(b.try_into().ok()?)),
        _ => None,
    }
}

fn label(kind: &str, index: usize, name: Option<&str>) -> String {
    match name {
        Some(n) => format!("{kind} '{n}'"),
        None => format!("{kind} {index}"),
    }
}

fn wrap_mode(w: &Checked<json::texture::WrappingMode>) -> Option<Wrap> {
    use json::texture::WrappingMode as W;
    match w {
        Checked::Valid(W::Repeat) => Some(Wrap::Repeat),
        Checked::Valid(W::MirroredRepeat) => Some(Wrap::MirroredRepeat),
        Checked::Valid(W::ClampToEdge) => Some(Wrap::ClampToEdge),
        Checked::Invalid => None,
    }
}

/// Whether a sampler's minification filter uses mipmaps: absent (glTF
/// leaves the choice to the renderer) and the four `*_MIPMAP_*` filters
/// are sampled trilinearly; `NEAREST` and `LINEAR` from the base level
/// only, bilinearly (an unknown value is treated as absent).
fn mipmapped(f: &Option<Checked<json::texture::MinFilter>>) -> bool {
    use json::texture::MinFilter as F;
    !matches!(f, Some(Checked::Valid(F::Nearest | F::Linear)))
}

/// Blinn-Phong parameters from metallic `m` and roughness `r` (module docs, rule 5).
fn blinn_phong_from_pbr(m: f32, r: f32) -> Illumination {
    let ka = match Illumination::DEFAULT {
        Illumination::BlinnPhong { ka, .. } => ka,
        _ => 0.15,
    };
    let m = if m.is_nan() { 0.0 } else { m.clamp(0.0, 1.0) };
    let r = if r.is_nan() { 1.0 } else { r.clamp(0.0, 1.0) };
    // r = 0 gives +inf, clamped to the sharpest lobe.
    let shininess = (2.0 / r.powi(4) - 2.0).clamp(1.0, 1e4);
    Illumination::BlinnPhong {
        ka,
        kd: 1.0 - 0.75 * m,
        ks: 0.04 + 0.96 * m,
        shininess,
    }
}

/// Absorption coefficient of one channel (module docs, rule 6).
fn absorption(color: f32, distance: f32) -> f32 {
    if color >= 1.0 || distance == f32::INFINITY {
        0.0
    } else if color <= 0.0 {
        FULL_ABSORPTION / distance
    } else {
        -color.ln() / distance
    }
}

/// Triangle vertex triples of a primitive's index list, by mode.
fn assemble(mode: Mode, idx: &[u32]) -> Vec<[u32; 3]> {
    match mode {
        Mode::TriangleStrip => idx
            .windows(3)
            .enumerate()
            .filter_map(|(i, w)| match *w {
                [a, b, c] if i % 2 == 0 => Some([a, b, c]),
                [a, b, c] => Some([b, a, c]),
                _ => None,
            })
            .collect(),
        Mode::TriangleFan => match idx.split_first() {
            Some((&first, rest)) => rest
                .windows(2)
                .filter_map(|w| match *w {
                    [b, c] => Some([b, c, first]),
                    _ => None,
                })
                .collect(),
            None => Vec::new(),
        },
        _ => idx
            .chunks_exact(3)
            .filter_map(|c| match *c {
                [a, b, c] => Some([a, b, c]),
                _ => None,
            })
            .collect(),
    }
}

impl Importer<'_> {
    fn err(&self, location: impl Into<String>, message: impl Into<String>) -> Error {
        Error::Gltf {
            file: self.file.clone(),
            location: location.into(),
            message: message.into(),
        }
    }

    fn check_asset(&self) -> Result<()> {
        let v = &self.root.asset.version;
        if !v.starts_with("2.") {
            return Err(self.err(
                "asset",
                format!("glTF version '{v}' is not supported (only 2.x)"),
            ));
        }
        if let Some(ext) = self
            .root
            .extensions_required
            .iter()
            .find(|e| !SUPPORTED_REQUIRED.contains(&e.as_str()))
        {
            return Err(self.err(
                "extensionsRequired",
                format!("the file requires extension {ext}, which oit does not implement"),
            ));
        }
        Ok(())
    }

    /// Reads the bytes behind a URI: `data:` (base64) or a file relative
    /// to the glTF file's folder.
    fn read_uri(&self, uri: &str, location: &str) -> Result<Vec<u8>> {
        if let Some(rest) = uri.strip_prefix("data:") {
            let Some((_, payload)) = rest.split_once(";base64,") else {
                return Err(self.err(
                    location,
                    "data URI without base64 encoding is not supported",
                ));
            };
            return decode_base64(payload)
                .ok_or_else(|| self.err(location, "invalid base64 in data URI"));
        }
        if uri.contains(':') {
            return Err(self.err(
                location,
                format!("URI scheme of '{uri}' is not supported (only data: and relative paths)"),
            ));
        }
        let Some(base) = self.base else {
            return Err(self.err(
                location,
                format!("external URI '{uri}' cannot be resolved when loading from memory (embed it as a data: URI or in a GLB)"),
            ));
        };
        let rel = percent_decode(uri).ok_or_else(|| {
            self.err(location, format!("URI '{uri}' has invalid percent-escapes"))
        })?;
        let path = base.join(rel);
        std::fs::read(&path).map_err(|e| {
            self.err(
                location,
                format!("cannot read '{}' (URI '{uri}'): {e}", path.display()),
            )
        })
    }

    fn load_buffers(&mut self, mut bin: Option<&[u8]>) -> Result<()> {
        let mut buffers = Vec::with_capacity(self.root.buffers.len());
        for (i, b) in self.root.buffers.iter().enumerate() {
            let location = format!("buffer {i}");
            let mut data = match &b.uri {
                Some(uri) => self.read_uri(uri, &location)?,
                // Only the first buffer may live in the GLB's BIN chunk.
                None => match (i, bin.take()) {
                    (0, Some(d)) => d.to_vec(),
                    _ => {
                        return Err(self.err(
                            location,
                            "buffer has no URI and there is no GLB binary chunk for it",
                        ))
                    }
                },
            };
            let want = b.byte_length.0;
            if (data.len() as u64) < want {
                return Err(self.err(
                    location,
                    format!(
                        "byteLength is {want} but only {} bytes are there",
                        data.len()
                    ),
                ));
            }
            data.truncate(want as usize);
            buffers.push(data);
        }
        self.buffers = buffers;
        Ok(())
    }

    /// The bytes of buffer view `v`, bounds-checked.
    fn view_bytes(&self, v: usize, location: &str) -> Result<(&[u8], Option<usize>)> {
        let view = self.root.buffer_views.get(v).ok_or_else(|| {
            self.err(
                location,
                format!(
                    "buffer view {v} does not exist ({} views)",
                    self.root.buffer_views.len()
                ),
            )
        })?;
        let b = view.buffer.value();
        let buf = self.buffers.get(b).ok_or_else(|| {
            self.err(
                location,
                format!(
                    "buffer view {v} names buffer {b}, which does not exist ({} buffers)",
                    self.buffers.len()
                ),
            )
        })?;
        let start = view.byte_offset.map_or(0, |o| o.0);
        let len = view.byte_length.0;
        let data =
            start.checked_add(len).and_then(|end| buf.get(usize::try_from(start).ok()?..usize::try_from(end).ok()?)).ok_or_else(|| {
                self.err(location, format!("buffer view {v} (offset {start}, length {len}) exceeds buffer {b} ({} bytes)", buf.len()))
            })?;
        Ok((data, view.byte_stride.map(|s| s.0)))
    }

    /// Checks accessor `a` against its buffer view and returns its layout.
    fn layout(&self, a: usize, allowed: &[AccessorType], location: &str) -> Result<Layout<'_>> {
        let acc = self.root.accessors.get(a).ok_or_else(|| {
            self.err(
                location,
                format!(
                    "accessor {a} does not exist ({} accessors)",
                    self.root.accessors.len()
                ),
            )
        })?;
        let at = |m: String| self.err(location, format!("accessor {a}: {m}"));
        let Checked::Valid(GenericComponentType(ct)) = acc.component_type else {
            return Err(at("unknown component type".into()));
        };
        let Checked::Valid(ty) = acc.type_ else {
            return Err(at("unknown type".into()));
        };
        if !allowed.contains(&ty) {
            return Err(at(format!("type {ty:?} where {allowed:?} is expected")));
        }
        let dims = ty.multiplicity();
        let count = usize::try_from(acc.count.0)
            .ok()
            .filter(|&c| c >= 1 && c <= MAX_VERTICES.max(3 * MAX_TRIANGLES));
        let Some(count) = count else {
            return Err(at(format!("count {} is 0 or too large", acc.count.0)));
        };
        let esize = ct.size() * dims;
        let offset = acc.byte_offset.map_or(0, |o| o.0);
        let (data, stride) = match acc.buffer_view {
            None => (&[][..], esize),
            Some(v) => {
                let (data, stride) = self.view_bytes(v.value(), location)?;
                let stride = stride.unwrap_or(esize);
                if stride < esize {
                    return Err(at(format!(
                        "byte stride {stride} is smaller than the element size {esize}"
                    )));
                }
                let need = (stride as u64)
                    .checked_mul(count as u64 - 1)
                    .and_then(|n| n.checked_add(offset))
                    .and_then(|n| n.checked_add(esize as u64));
                if need.is_none_or(|n| n > data.len() as u64) {
                    return Err(at(format!(
                        "{count} elements of {esize} bytes (stride {stride}, offset {offset}) are out of bounds of buffer view {} ({} bytes)",
                        v.value(),
                        data.len()
                    )));
                }
                (data, stride)
            }
        };
        Ok(Layout {
            data,
            offset: offset as usize,
            stride,
            count,
            dims,
            ct,
            normalized: acc.normalized,
        })
    }

    /// Decodes accessor `a` to `f32`, `dims` components per element.
    fn read_floats(
        &self,
        a: usize,
        allowed: &[AccessorType],
        location: &str,
    ) -> Result<(usize, Vec<f32>)> {
        let l = self.layout(a, allowed, location)?;
        let csize = l.ct.size();
        let bad = || self.err(location, format!("accessor {a}: element out of bounds"));
        let mut out = Vec::with_capacity(l.count * l.dims);
        if l.data.is_empty() {
            out.resize(l.count * l.dims, 0.0);
        } else {
            for i in 0..l.count {
                let at = l.offset + i * l.stride;
                for c in 0..l.dims {
                    let s = at + c * csize;
                    let b = l.data.get(s..s + csize).ok_or_else(bad)?;
                    out.push(read_component(b, l.ct, l.normalized).ok_or_else(bad)?);
                }
            }
        }
        self.apply_sparse(a, &l, &mut out, location)?;
        Ok((l.dims, out))
    }

    /// Overwrites the elements a sparse accessor replaces.
    fn apply_sparse(
        &self,
        a: usize,
        l: &Layout<'_>,
        out: &mut [f32],
        location: &str,
    ) -> Result<()> {
        let Some(sparse) = self
            .root
            .accessors
            .get(a)
            .and_then(|acc| acc.sparse.as_ref())
        else {
            return Ok(());
        };
        let at = |m: String| self.err(location, format!("accessor {a} (sparse): {m}"));
        let n = usize::try_from(sparse.count.0)
            .ok()
            .filter(|&n| n >= 1 && n <= l.count);
        let Some(n) = n else {
            return Err(at(format!(
                "count {} is 0 or more than the accessor's {}",
                sparse.count.0, l.count
            )));
        };
        let Checked::Valid(json::accessor::IndexComponentType(ict)) = sparse.indices.component_type
        else {
            return Err(at("unknown index component type".into()));
        };
        let (idata, _) = self.view_bytes(sparse.indices.buffer_view.value(), location)?;
        let (vdata, _) = self.view_bytes(sparse.values.buffer_view.value(), location)?;
        let (isize, esize, csize) = (ict.size(), l.ct.size() * l.dims, l.ct.size());
        let ioff = usize::try_from(sparse.indices.byte_offset.0).unwrap_or(usize::MAX);
        let voff = usize::try_from(sparse.values.byte_offset.0).unwrap_or(usize::MAX);
        let fits = |off: usize, size: usize, len: usize| {
            size.checked_mul(n)
                .and_then(|b| b.checked_add(off))
                .is_some_and(|e| e <= len)
        };
        if !fits(ioff, isize, idata.len()) || !fits(voff, esize, vdata.len()) {
            return Err(at(
                "indices or values are out of bounds of their buffer views".into(),
            ));
        }
        let bad = || at("element out of bounds".into());
        for k in 0..n {
            let s = ioff + k * isize;
            let i =
                read_index(idata.get(s..s + isize).ok_or_else(bad)?, ict).ok_or_else(bad)? as usize;
            if i >= l.count {
                return Err(at(format!("index {i} out of range ({} elements)", l.count)));
            }
            for c in 0..l.dims {
                let s = voff + k * esize + c * csize;
                let v =
                    read_component(vdata.get(s..s + csize).ok_or_else(bad)?, l.ct, l.normalized)
                        .ok_or_else(bad)?;
                *out.get_mut(i * l.dims + c).ok_or_else(bad)? = v;
            }
        }
        Ok(())
    }

    /// Decodes an index accessor (unsigned integer scalars) exactly.
    fn read_indices(&self, a: usize, location: &str) -> Result<Vec<u32>> {
        let l = self.layout(a, &[AccessorType::Scalar], location)?;
        if !matches!(
            l.ct,
            ComponentType::U8 | ComponentType::U16 | ComponentType::U32
        ) {
            return Err(self.err(
                location,
                format!(
                    "index accessor {a} has component type {:?} (unsigned integers only)",
                    l.ct
                ),
            ));
        }
        if l.data.is_empty()
            || self
                .root
                .accessors
                .get(a)
                .is_some_and(|acc| acc.sparse.is_some())
        {
            // Rare enough not to need exact u32s: decode through f32 and
            // reject what f32 cannot hold exactly.
            let (_, f) = self.read_floats(a, &[AccessorType::Scalar], location)?;
            return f
                .into_iter()
                .map(|v| {
                    if v < 16_777_216.0 {
                        Ok(v as u32)
                    } else {
                        Err(self.err(
                            location,
                            format!("sparse index accessor {a}: index {v} is too large"),
                        ))
                    }
                })
                .collect();
        }
        let csize = l.ct.size();
        let bad = || self.err(location, format!("accessor {a}: element out of bounds"));
        (0..l.count)
            .map(|i| {
                let s = l.offset + i * l.stride;
                read_index(l.data.get(s..s + csize).ok_or_else(bad)?, l.ct).ok_or_else(bad)
            })
            .collect()
    }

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
    fn walk(&mut self) -> Result<()> {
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
            let local = self.local_transform(node, &node_label)?;
            let world = parent * local;
            for c in node.children.iter().flatten().rev() {
                stack.push((c.value(), world));
            }
            let (camera, mesh) = (node.camera, node.mesh);
            if let Some(c) = camera {
                self.camera(c.value(), world, &node_label)?;
            }
            if let Some(m) = mesh {
                let m = m.value();
                let mesh = self.root.meshes.get(m).ok_or_else(|| {
                    self.err(
                        &node_label,
                        format!(
                            "mesh {m} does not exist ({} meshes)",
                            self.root.meshes.len()
                        ),
                    )
                })?;
                let mesh_label = label("mesh", m, mesh.name.as_deref());
                for p in 0..mesh.primitives.len() {
                    self.primitive(
                        m,
                        p,
                        world,
                        format!("{node_label} / {mesh_label} primitive {p}"),
                    )?;
                }
            }
        }
        Ok(())
    }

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
        let cam = self.root.cameras.get(c).ok_or_else(|| {
            self.err(
                node_label,
                format!(
                    "camera {c} does not exist ({} cameras)",
                    self.root.cameras.len()
                ),
            )
        })?;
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

    /// Gives an infinite-projection camera a far plane past the scene.
    fn finish_camera(&mut self) {
        let bounds = self.scene.bounds();
        if let Some(c) = &mut self.scene.camera {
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

    /// Imports primitive `p` of mesh `m` under the world transform `world`.
    fn primitive(&mut self, m: usize, p: usize, world: Mat4, name: String) -> Result<()> {
        let Some(prim) = self
            .root
            .meshes
            .get(m)
            .and_then(|mesh| mesh.primitives.get(p))
        else {
            return Err(self.err(name, "primitive does not exist"));
        };
        let mode = match prim.mode {
            Checked::Valid(mode @ (Mode::Triangles | Mode::TriangleStrip | Mode::TriangleFan)) => {
                mode
            }
            Checked::Valid(other) => {
                self.report.skipped_primitives.push(format!(
                    "{name}: mode {other:?} (only triangles are imported)"
                ));
                return Ok(());
            }
            Checked::Invalid => return Err(self.err(name, "unknown primitive mode")),
        };
        let attr = |s: Semantic| prim.attributes.get(&Checked::Valid(s)).map(|a| a.value());
        let Some(pos_acc) = attr(Semantic::Positions) else {
            return Err(self.err(name, "primitive has no POSITION attribute"));
        };
        let (normal_acc, tangent_acc, uv_acc, color_acc) = (
            attr(Semantic::Normals),
            attr(Semantic::Tangents),
            attr(Semantic::TexCoords(0)),
            attr(Semantic::Colors(0)),
        );
        let (indices_acc, material) = (
            prim.indices.map(|i| i.value()),
            prim.material.map(|i| i.value()),
        );

        // The limit is checked on the declared count, before anything is allocated.
        let declared = self.root.accessors.get(pos_acc).map_or(0, |a| a.count.0);
        if (self.vertices as u64).saturating_add(declared) > MAX_VERTICES as u64 {
            return Err(self.err(
                name,
                format!("the scene would have more than {MAX_VERTICES} vertices"),
            ));
        }
        let (_, pos) =
            self.read_floats(pos_acc, &[AccessorType::Vec3], &format!("{name}: POSITION"))?;
        let n = pos.len() / 3;
        let same_count = |what: &str, len: usize| -> Result<()> {
            if len == n {
                Ok(())
            } else {
                Err(self.err(
                    &name,
                    format!("{what} has {len} elements for {n} positions"),
                ))
            }
        };
        let normals = match normal_acc {
            Some(a) => Some(
                self.read_floats(a, &[AccessorType::Vec3], &format!("{name}: NORMAL"))?
                    .1,
            ),
            None => None,
        };
        let tangents = match tangent_acc {
            Some(a) => Some(
                self.read_floats(a, &[AccessorType::Vec4], &format!("{name}: TANGENT"))?
                    .1,
            ),
            None => None,
        };
        let uvs = match uv_acc {
            Some(a) => Some(
                self.read_floats(a, &[AccessorType::Vec2], &format!("{name}: TEXCOORD_0"))?
                    .1,
            ),
            None => None,
        };
        let colors = match color_acc {
            Some(a) => Some(self.read_floats(
                a,
                &[AccessorType::Vec3, AccessorType::Vec4],
                &format!("{name}: COLOR_0"),
            )?),
            None => None,
        };
        if let Some(v) = &normals {
            same_count("NORMAL", v.len() / 3)?;
        }
        if let Some(v) = &tangents {
            same_count("TANGENT", v.len() / 4)?;
        }
        if let Some(v) = &uvs {
            same_count("TEXCOORD_0", v.len() / 2)?;
        }
        if let Some((d, v)) = &colors {
            same_count("COLOR_0", v.len() / d)?;
        }

        let raw = match indices_acc {
            Some(a) => self.read_indices(a, &format!("{name}: indices"))?,
            None => (0..n as u32).collect(),
        };
        if mode == Mode::Triangles && raw.len() % 3 != 0 {
            self.report.notes.push(format!(
                "{name}: {} trailing indices (not a whole triangle) dropped",
                raw.len() % 3
            ));
        }
        let mut tris = assemble(mode, &raw);
        if self.triangles + tris.len() > MAX_TRIANGLES {
            return Err(self.err(
                name,
                format!("the scene would have more than {MAX_TRIANGLES} triangles"),
            ));
        }
        for (t, tri) in tris.iter().enumerate() {
            if let Some(&bad) = tri.iter().find(|&&i| i as usize >= n) {
                return Err(self.err(
                    &name,
                    format!("triangle {t}: index {bad} out of range ({n} vertices)"),
                ));
            }
        }

        // Transform to world space.
        let lin = Mat3::from_mat4(world);
        let det = lin.determinant();
        let sign = if det < 0.0 { -1.0 } else { 1.0 };
        // Cofactor matrix: det * inverse-transpose, defined even when det = 0.
        let cof = Mat3::from_cols(
            lin.y_axis.cross(lin.z_axis),
            lin.z_axis.cross(lin.x_axis),
            lin.x_axis.cross(lin.y_axis),
        ) * sign;
        let positions: Vec<Vec3> = pos
            .chunks_exact(3)
            .map(|c| world.transform_point3(Vec3::new(c[0], c[1], c[2])))
            .collect();
        if det < 0.0 {
            for t in &mut tris {
                t.swap(1, 2);
            }
        }
        // Degenerate triangles: an error (module docs, rule 9). The test is
        // the one `Scene::validate` applies, in f64.
        for (t, tri) in tris.iter().enumerate() {
            let [a, b, c] = tri.map(|i| {
                positions
                    .get(i as usize)
                    .copied()
                    .unwrap_or(Vec3::ZERO)
                    .as_dvec3()
            });
            let repeated = tri[0] == tri[1] || tri[1] == tri[2] || tri[0] == tri[2];
            if repeated || (b - a).cross(c - a) == DVec3::ZERO {
                let why = if repeated {
                    "repeated vertex index"
                } else {
                    "zero area in world space"
                };
                return Err(self.err(
                    &name,
                    format!(
                        "triangle {t} (vertices {} {} {}): {why}",
                        tri[0], tri[1], tri[2]
                    ),
                ));
            }
        }
        if tris.is_empty() {
            self.report
                .skipped_primitives
                .push(format!("{name}: no triangles"));
            return Ok(());
        }

        let normals = match normals {
            None => vertex_normals(&positions, &tris),
            Some(v) => {
                let mut out: Vec<Option<Vec3>> = v
                    .chunks_exact(3)
                    .map(|c| (cof * Vec3::new(c[0], c[1], c[2])).try_normalize())
                    .collect();
                if out.iter().any(Option::is_none) {
                    let computed = vertex_normals(&positions, &tris);
                    for (o, c) in out.iter_mut().zip(computed) {
                        o.get_or_insert(c);
                    }
                }
                out.into_iter().map(|o| o.unwrap_or(Vec3::Z)).collect()
            }
        };
        let tangents = tangents.map(|v| {
            v.chunks_exact(4)
                .map(|c| {
                    let t = lin * Vec3::new(c[0], c[1], c[2]);
                    t.try_normalize().unwrap_or(t).extend(c[3] * sign)
                })
                .collect()
        });
        let uvs = uvs.map(|v| v.chunks_exact(2).map(|c| Vec2::new(c[0], c[1])).collect());
        let colors = colors.map(|(d, v)| {
            v.chunks_exact(d)
                .map(|c| Vec4::new(c[0], c[1], c[2], c.get(3).copied().unwrap_or(1.0)))
                .collect()
        });

        let material = match material {
            Some(mi) => self.material(mi, &name)?,
            None => self.default_material(),
        };
        self.vertices += n;
        self.triangles += tris.len();
        self.scene.meshes.push(Mesh {
            name,
            positions,
            normals,
            tangents,
            uvs,
            colors,
            indices: tris,
            material,
        });
        Ok(())
    }

    fn default_material(&mut self) -> usize {
        *self.default_material.get_or_insert_with(|| {
            self.scene.materials.push(Material {
                name: "default (no material in the file)".into(),
                ..Material::default()
            });
            self.scene.materials.len() - 1
        })
    }

    /// Scene material index of glTF material `mi`, converting it on first use.
    fn material(&mut self, mi: usize, prim_name: &str) -> Result<usize> {
        if self.materials.len() < self.root.materials.len() {
            self.materials.resize(self.root.materials.len(), None);
        }
        if let Some(Some(done)) = self.materials.get(mi) {
            return Ok(*done);
        }
        let Some(mat) = self.root.materials.get(mi) else {
            return Err(self.err(
                prim_name,
                format!(
                    "material {mi} does not exist ({} materials)",
                    self.root.materials.len()
                ),
            ));
        };
        let mat_label = label("material", mi, mat.name.as_deref());
        let pbr = &mat.pbr_metallic_roughness;
        let mut base_color = Vec4::from_array(pbr.base_color_factor.0);
        let alpha_mode = match mat.alpha_mode {
            Checked::Valid(json::material::AlphaMode::Opaque) => AlphaMode::Opaque,
            Checked::Valid(json::material::AlphaMode::Mask) => AlphaMode::Mask {
                cutoff: mat.alpha_cutoff.map_or(0.5, |c| c.0),
            },
            Checked::Valid(json::material::AlphaMode::Blend) => AlphaMode::Blend,
            Checked::Invalid => return Err(self.err(mat_label, "unknown alphaMode")),
        };
        let info = pbr
            .base_color_texture
            .as_ref()
            .map(|i| (i.index.value(), i.tex_coord));
        let ext = mat.extensions.as_ref();
        let unlit = ext.is_some_and(|e| e.unlit.is_some());
        let volume = ext.and_then(|e| e.volume.as_ref()).map(|v| {
            (
                v.attenuation_color.0,
                v.attenuation_distance.0,
                v.thickness_factor.0,
            )
        });
        let transmission = ext
            .and_then(|e| e.transmission.as_ref())
            .map(|t| t.transmission_factor.0);
        let mut material = Material {
            name: mat.name.clone().unwrap_or_else(|| format!("material {mi}")),
            base_color,
            base_color_texture: None,
            emissive: Vec3::from_array(mat.emissive_factor.0),
            illumination: blinn_phong_from_pbr(pbr.metallic_factor.0, pbr.roughness_factor.0),
            shading: ShadingMode::Phong,
            alpha_mode,
            absorption: Vec3::ZERO,
            thickness: 0.0,
            double_sided: mat.double_sided,
            unlit,
        };
        if let Some((color, distance, thickness)) = volume {
            if distance.is_nan() || distance <= 0.0 {
                return Err(self.err(
                    mat_label,
                    format!("KHR_materials_volume attenuationDistance {distance} is not > 0"),
                ));
            }
            if color.iter().any(|c| c.is_nan()) {
                return Err(self.err(mat_label, "KHR_materials_volume attenuationColor is NaN"));
            }
            material.absorption = Vec3::from_array(color.map(|c| absorption(c, distance)));
            material.thickness = thickness;
        }
        if let Some(t) = transmission {
            if t > 0.0 {
                material.alpha_mode = AlphaMode::Blend;
                base_color.w *= 1.0 - t.min(1.0);
                material.base_color = base_color;
            }
        }
        if let Some((ti, set)) = info {
            if set != 0 {
                self.report.notes.push(format!("{mat_label}: base colour texture uses TEXCOORD_{set}; TEXCOORD_0 is used instead"));
            }
            material.base_color_texture = Some(self.texture(ti, &mat_label)?);
        }
        self.scene.materials.push(material);
        let index = self.scene.materials.len() - 1;
        if let Some(slot) = self.materials.get_mut(mi) {
            *slot = Some(index);
        }
        Ok(index)
    }

    /// Scene texture index of glTF texture `ti`, decoding its image on first use.
    fn texture(&mut self, ti: usize, mat_label: &str) -> Result<usize> {
        let Some(tex) = self.root.textures.get(ti) else {
            return Err(self.err(
                mat_label,
                format!(
                    "base colour texture {ti} does not exist ({} textures)",
                    self.root.textures.len()
                ),
            ));
        };
        let tex_label = format!(
            "{mat_label} / {}",
            label("texture", ti, tex.name.as_deref())
        );
        let (wrap_u, wrap_v, mipmapped) =
            match tex.sampler.map(|s| s.value()) {
                None => (Wrap::Repeat, Wrap::Repeat, true),
                Some(s) => {
                    let sampler = self.root.samplers.get(s).ok_or_else(|| {
                        self.err(&tex_label, format!("sampler {s} does not exist"))
                    })?;
                    match (wrap_mode(&sampler.wrap_s), wrap_mode(&sampler.wrap_t)) {
                        (Some(u), Some(v)) => (u, v, mipmapped(&sampler.min_filter)),
                        _ => {
                            return Err(self
                                .err(&tex_label, format!("sampler {s} has an unknown wrap mode")))
                        }
                    }
                }
            };
        let src = tex.source.value();
        let Some(image) = self.root.images.get(src) else {
            return Err(self.err(
                tex_label,
                format!(
                    "image {src} does not exist ({} images)",
                    self.root.images.len()
                ),
            ));
        };
        let key = image
            .buffer_view
            .map_or(ImageKey::Image(src), |v| ImageKey::View(v.value()));
        if let Some(&(_, done)) = self
            .textures
            .iter()
            .find(|(k, _)| *k == (key, wrap_u, wrap_v, mipmapped))
        {
            return Ok(done);
        }
        let name = tex
            .name
            .clone()
            .or_else(|| image.name.clone())
            .unwrap_or_else(|| format!("texture {ti}"));
        let decoded = match self.images.get(&key) {
            Some(d) => d.clone(),
            None => {
                let d = Rc::new(self.decode_image(src, &tex_label)?);
                self.images.insert(key, d.clone());
                d
            }
        };
        let (width, height, texels) = (decoded.0, decoded.1, decoded.2.clone());
        let mut texture = Texture::base_only(name, width, height, texels, wrap_u, wrap_v);
        if mipmapped {
            texture.build_mips();
        }
        self.scene.textures.push(texture);
        let index = self.scene.textures.len() - 1;
        self.textures
            .push(((key, wrap_u, wrap_v, mipmapped), index));
        Ok(index)
    }

    /// Decodes image `src` (PNG or JPEG) to linear RGBA texels, top row first.
    fn decode_image(&self, src: usize, tex_label: &str) -> Result<(u32, u32, Vec<Vec4>)> {
        let location = format!("{tex_label} / image {src}");
        let image = self
            .root
            .images
            .get(src)
            .ok_or_else(|| self.err(&location, "image does not exist"))?;
        let owned;
        let bytes: &[u8] = match (&image.buffer_view, &image.uri) {
            (Some(v), _) => self.view_bytes(v.value(), &location)?.0,
            (None, Some(uri)) => {
                owned = self.read_uri(uri, &location)?;
                &owned
            }
            (None, None) => {
                return Err(self.err(location, "image has neither a URI nor a buffer view"))
            }
        };
        let format = match image::guess_format(bytes) {
            Ok(f @ (image::ImageFormat::Png | image::ImageFormat::Jpeg)) => f,
            Ok(f) => {
                return Err(self.err(
                    location,
                    format!("image format {f:?} is not allowed by glTF (PNG or JPEG only)"),
                ))
            }
            Err(_) => return Err(self.err(location, "image data is neither PNG nor JPEG")),
        };
        let mut reader = image::ImageReader::with_format(std::io::Cursor::new(bytes), format);
        let mut limits = image::Limits::default();
        limits.max_image_width = Some(MAX_TEXTURE_SIZE);
        limits.max_image_height = Some(MAX_TEXTURE_SIZE);
        reader.limits(limits);
        let img = reader
            .decode()
            .map_err(|e| self.err(&location, format!("image failed to decode: {e}")))?;
        let (w, h) = (img.width(), img.height());
        if w == 0 || h == 0 {
            return Err(self.err(location, format!("image has size {w}x{h}")));
        }
        let texels = img
            .into_rgba32f()
            .pixels()
            .map(|p| {
                let [r, g, b, a] = p.0;
                Vec4::new(srgb_to_linear(r), srgb_to_linear(g), srgb_to_linear(b), a)
            })
            .collect();
        Ok((w, h, texels))
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn base64_round_trips_and_rejects_garbage() {
        assert_eq!(decode_base64("aGVsbG8=").as_deref(), Some(&b"hello"[..]));
        assert_eq!(decode_base64("aGVsbG8").as_deref(), Some(&b"hello"[..]));
        assert_eq!(decode_base64("").as_deref(), Some(&b""[..]));
        assert!(decode_base64("a").is_none());
        assert!(decode_base64("aGVs*G8=").is_none());
        assert!(decode_base64("aG==VsbG8").is_none());
    }

    #[test]
    fn percent_decoding() {
        assert_eq!(percent_decode("a%20b.bin").as_deref(), Some("a b.bin"));
        assert!(percent_decode("%FF").is_none());
        assert!(percent_decode("%4").is_none());
        assert!(percent_decode("%zz").is_none());
    }

    #[test]
    fn strips_and_fans_follow_the_specification() {
        assert_eq!(
            assemble(Mode::TriangleStrip, &[0, 1, 2, 3]),
            vec![[0, 1, 2], [2, 1, 3]]
        );
        assert_eq!(
            assemble(Mode::TriangleFan, &[0, 1, 2, 3]),
            vec![[1, 2, 0], [2, 3, 0]]
        );
        assert_eq!(assemble(Mode::Triangles, &[0, 1, 2, 3]), vec![[0, 1, 2]]);
        assert!(assemble(Mode::TriangleFan, &[]).is_empty());
    }

    #[test]
    fn glb_headers_with_bad_lengths_are_errors() {
        assert!(split_container(b"glTF").is_err());
        let mut h = b"glTF".to_vec();
        h.extend(2u32.to_le_bytes());
        h.extend(4u32.to_le_bytes());
        assert!(split_container(&h).is_err());
        h.truncate(8);
        h.extend(u32::MAX.to_le_bytes());
        assert!(split_container(&h).is_err());
    }

    #[test]
    fn absorption_mapping() {
        assert_eq!(absorption(1.0, 2.0), 0.0);
        assert_eq!(absorption(0.5, f32::INFINITY), 0.0);
        assert!((absorption(0.5, 2.0) - std::f32::consts::LN_2 / 2.0).abs() < 1e-7);
        assert_eq!(absorption(0.0, 2.0), FULL_ABSORPTION / 2.0);
    }
}
