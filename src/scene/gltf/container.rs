//! The glTF container: the GLB header and chunks (or plain JSON text), the
//! `asset` and `extensionsRequired` checks, buffers and the bytes behind
//! their URIs (`data:` base64, or files relative to the glTF file, their
//! `%XX` escapes decoded), and bounds-checked buffer views.

use super::Importer;
use crate::error::Result;
use base64::engine::{DecodePaddingMode, GeneralPurpose, GeneralPurposeConfig};
use base64::Engine;

/// Extensions that a file may list in `extensionsRequired`.
const SUPPORTED_REQUIRED: [&str; 4] = [
    "KHR_materials_unlit",
    "KHR_materials_volume",
    "KHR_materials_transmission",
    "KHR_mesh_quantization",
];

/// Length of the GLB header: magic, version, total length.
const GLB_HEADER: usize = 12;

/// Splits GLB into its JSON and BIN chunks, or returns JSON text as is.
pub(super) fn split(bytes: &[u8]) -> std::result::Result<(&[u8], Option<&[u8]>), String> {
    if bytes.is_empty() {
        return Err("empty input (neither GLB nor JSON)".into());
    }
    if !bytes.starts_with(b"glTF") {
        // JSON glTF; a UTF-8 byte order mark is tolerated.
        return Ok((bytes.strip_prefix(b"\xEF\xBB\xBF").unwrap_or(bytes), None));
    }
    let length = glb_length(bytes)?;
    let mut at = GLB_HEADER;
    let mut json = None;
    let mut bin = None;
    let mut chunk = 0;
    while at < length {
        let (kind, data) = glb_chunk(bytes, at, length, chunk)?;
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
        at += 8 + data.len();
        at = at.saturating_add(3) & !3;
    }
    match json {
        Some(j) => Ok((j, bin)),
        None => Err("GLB without a JSON chunk".into()),
    }
}

/// The little-endian `u32` at byte `at`, if the data reaches that far.
fn word(bytes: &[u8], at: usize) -> Option<u32> {
    bytes
        .get(at..at.checked_add(4)?)?
        .try_into()
        .ok()
        .map(u32::from_le_bytes)
}

/// Checks the GLB header's version and returns its total length, which lies
/// within the data.
fn glb_length(bytes: &[u8]) -> std::result::Result<usize, String> {
    let (Some(version), Some(length)) = (word(bytes, 4), word(bytes, 8)) else {
        return Err(format!(
            "truncated GLB header ({} bytes, {GLB_HEADER} needed)",
            bytes.len()
        ));
    };
    if version != 2 {
        return Err(format!("GLB version {version} is not supported (only 2)"));
    }
    let length = length as usize;
    if length < GLB_HEADER || length > bytes.len() {
        return Err(format!(
            "GLB header gives a length of {length} bytes but the data has {} (truncated file?)",
            bytes.len()
        ));
    }
    Ok(length)
}

/// The type and data of GLB chunk number `chunk`, whose header starts at
/// byte `at`; the data must end within the file's `length`.
fn glb_chunk(
    bytes: &[u8],
    at: usize,
    length: usize,
    chunk: usize,
) -> std::result::Result<(&[u8], &[u8]), String> {
    let (Some(len), Some(kind)) = (word(bytes, at), bytes.get(at + 4..at + 8)) else {
        return Err(format!("truncated GLB chunk header at byte {at}"));
    };
    let start = at + 8;
    let end = start.checked_add(len as usize).filter(|&e| e <= length);
    let Some(data) = end.and_then(|e| bytes.get(start..e)) else {
        return Err(format!(
            "GLB chunk {chunk} at byte {at} claims {len} bytes, past the end of the data ({length} bytes; truncated file?)"
        ));
    };
    Ok((kind, data))
}

/// Base64 as `data:` URIs carry it: the standard alphabet (the URL-safe
/// one is mapped onto it first), padding optional, stray bits after the
/// last whole byte ignored.
const BASE64: GeneralPurpose = GeneralPurpose::new(
    &base64::alphabet::STANDARD,
    GeneralPurposeConfig::new()
        .with_decode_padding_mode(DecodePaddingMode::Indifferent)
        .with_decode_allow_trailing_bits(true),
);

/// Decodes the base64 payload of a `data:` URI. ASCII whitespace is
/// skipped and the URL-safe `-` and `_` read as `+` and `/`; the error is
/// the `base64` crate's description of the first bad symbol (its offset
/// counted with whitespace removed) or of a bad length.
fn decode_base64(payload: &str) -> std::result::Result<Vec<u8>, String> {
    let standard: Vec<u8> = payload
        .bytes()
        .filter(|c| !matches!(c, b' ' | b'\t' | b'\r' | b'\n'))
        .map(|c| match c {
            b'-' => b'+',
            b'_' => b'/',
            c => c,
        })
        .collect();
    BASE64.decode(standard).map_err(|e| e.to_string())
}

/// Decodes the `%XX` escapes of a relative URI. Every `%` must start a
/// two-digit hex escape (the `percent-encoding` crate would keep a
/// malformed one as literal text), and the result must be UTF-8.
fn percent_decode(uri: &str) -> std::result::Result<String, String> {
    let b = uri.as_bytes();
    for (i, _) in uri.match_indices('%') {
        let hex = b.get(i + 1..i + 3);
        if !hex.is_some_and(|h| h.iter().all(u8::is_ascii_hexdigit)) {
            return Err(format!("'%' at byte {i} is not followed by two hex digits"));
        }
    }
    percent_encoding::percent_decode_str(uri)
        .decode_utf8()
        .map(|s| s.into_owned())
        .map_err(|e| format!("the escapes do not decode to UTF-8 ({e})"))
}

impl Importer<'_> {
    /// Checks the glTF version and that every required extension is one
    /// this importer implements.
    pub(super) fn check_asset(&self) -> Result<()> {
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
    pub(super) fn read_uri(&self, uri: &str, location: &str) -> Result<Vec<u8>> {
        if let Some(rest) = uri.strip_prefix("data:") {
            let Some((_, payload)) = rest.split_once(";base64,") else {
                return Err(self.err(
                    location,
                    "data URI without base64 encoding is not supported",
                ));
            };
            return decode_base64(payload)
                .map_err(|e| self.err(location, format!("invalid base64 in data URI: {e}")));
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
        let rel = percent_decode(uri).map_err(|e| {
            self.err(
                location,
                format!("URI '{uri}' has invalid percent-escapes: {e}"),
            )
        })?;
        let path = base.join(rel);
        std::fs::read(&path).map_err(|e| {
            self.err(
                location,
                format!("cannot read '{}' (URI '{uri}'): {e}", path.display()),
            )
        })
    }

    /// Reads every buffer, each cut to its `byteLength`; the first may live
    /// in the GLB's `BIN` chunk.
    pub(super) fn load_buffers(&mut self, mut bin: Option<&[u8]>) -> Result<()> {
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

    /// The bytes of buffer view `v`, bounds-checked, and its byte stride.
    pub(super) fn view_bytes(&self, v: usize, location: &str) -> Result<(&[u8], Option<usize>)> {
        let view = self.find(
            &self.root.buffer_views,
            ("buffer view", v, "views"),
            location,
        )?;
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
        let data = start
            .checked_add(len)
            .and_then(|end| buf.get(usize::try_from(start).ok()?..usize::try_from(end).ok()?))
            .ok_or_else(|| {
                self.err(
                    location,
                    format!(
                        "buffer view {v} (offset {start}, length {len}) exceeds buffer {b} ({} bytes)",
                        buf.len()
                    ),
                )
            })?;
        Ok((data, view.byte_stride.map(|s| s.0)))
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn base64_round_trips_and_rejects_garbage() {
        assert_eq!(decode_base64("aGVsbG8=").as_deref(), Ok(&b"hello"[..]));
        assert_eq!(decode_base64("aGVsbG8").as_deref(), Ok(&b"hello"[..]));
        assert_eq!(decode_base64("aGVs\nbG8=").as_deref(), Ok(&b"hello"[..]));
        // 0xfb 0xff in the standard and the URL-safe alphabet.
        assert_eq!(decode_base64("+/8=").as_deref(), Ok(&[0xfb, 0xff][..]));
        assert_eq!(decode_base64("-_8=").as_deref(), Ok(&[0xfb, 0xff][..]));
        assert_eq!(decode_base64("").as_deref(), Ok(&b""[..]));
        assert!(decode_base64("a").is_err());
        assert!(decode_base64("aGVs*G8=").is_err());
        assert!(decode_base64("aG==VsbG8").is_err());
    }

    #[test]
    fn percent_decoding() {
        assert_eq!(percent_decode("a%20b.bin").as_deref(), Ok("a b.bin"));
        assert_eq!(percent_decode("plain.bin").as_deref(), Ok("plain.bin"));
        assert!(percent_decode("%FF").is_err());
        assert!(percent_decode("%4").is_err());
        assert!(percent_decode("a%4").is_err());
        assert!(percent_decode("%zz").is_err());
        assert!(percent_decode("%").is_err());
    }

    #[test]
    fn glb_headers_with_bad_lengths_are_errors() {
        assert!(split(b"glTF").is_err());
        let mut h = b"glTF".to_vec();
        h.extend(2u32.to_le_bytes());
        h.extend(4u32.to_le_bytes());
        assert!(split(&h).is_err());
        h.truncate(8);
        h.extend(u32::MAX.to_le_bytes());
        assert!(split(&h).is_err());
    }
}
