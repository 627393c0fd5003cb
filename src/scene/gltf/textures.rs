//! Base colour textures (module docs, rule 4): the sampler's wrap modes
//! and whether its minification filter asks for a mip chain, the image
//! behind the texture (a buffer view or a URI) decoded once from PNG or
//! JPEG to linear texels, and the scene [`Texture`] made of both.

use super::{label, Importer, MAX_TEXTURE_SIZE};
use crate::error::Result;
use crate::frame::srgb_to_linear;
use crate::scene::{Texture, Wrap};
use glam::Vec4;
use gltf_json as json;
use gltf_json::validation::Checked;
use std::rc::Rc;

/// Where an image's bytes come from (images sharing a source decode once).
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash)]
pub(super) enum ImageKey {
    View(usize),
    Image(usize),
}

/// A decoded image: width, height, linear texels.
pub(super) type Decoded = Rc<(u32, u32, Vec<Vec4>)>;

/// How a texture is sampled: wrap in u and v, and whether it is mipmapped.
type Sampling = (Wrap, Wrap, bool);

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

impl Importer<'_> {
    /// Scene texture index of glTF texture `ti`, decoding its image on first use.
    pub(super) fn texture(&mut self, ti: usize, mat_label: &str) -> Result<usize> {
        let what = ("base colour texture", ti, "textures");
        let tex = self.find(&self.root.textures, what, mat_label)?;
        let tex_label = format!(
            "{mat_label} / {}",
            label("texture", ti, tex.name.as_deref())
        );
        let sampling = self.sampling(tex.sampler.map(|s| s.value()), &tex_label)?;
        let src = tex.source.value();
        let image = self.find(&self.root.images, ("image", src, "images"), &tex_label)?;
        let key = image
            .buffer_view
            .map_or(ImageKey::Image(src), |v| ImageKey::View(v.value()));
        let (wrap_u, wrap_v, mipmapped) = sampling;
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
        let decoded = self.decoded_image(key, src, &tex_label)?;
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

    /// Sampler `s`'s wrap modes and mip choice; glTF's defaults without one.
    fn sampling(&self, s: Option<usize>, tex_label: &str) -> Result<Sampling> {
        let Some(s) = s else {
            return Ok((Wrap::Repeat, Wrap::Repeat, true));
        };
        let sampler = self
            .root
            .samplers
            .get(s)
            .ok_or_else(|| self.err(tex_label, format!("sampler {s} does not exist")))?;
        match (wrap_mode(&sampler.wrap_s), wrap_mode(&sampler.wrap_t)) {
            (Some(u), Some(v)) => Ok((u, v, mipmapped(&sampler.min_filter))),
            _ => Err(self.err(tex_label, format!("sampler {s} has an unknown wrap mode"))),
        }
    }

    /// Image `src` decoded, from the cache when its source was decoded before.
    fn decoded_image(&mut self, key: ImageKey, src: usize, tex_label: &str) -> Result<Decoded> {
        if let Some(d) = self.images.get(&key) {
            return Ok(d.clone());
        }
        let d = Rc::new(self.decode_image(src, tex_label)?);
        self.images.insert(key, d.clone());
        Ok(d)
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
