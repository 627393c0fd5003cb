//! Accessor reads: an accessor's layout checked against its buffer view,
//! elements decoded to `f32` (normalised integers to [0, 1] or [-1, 1],
//! other integers cast, as `KHR_mesh_quantization` asks), sparse
//! substitutions applied, and index lists read exactly as `u32`.

use super::{Importer, MAX_TRIANGLES, MAX_VERTICES};
use crate::error::Result;
use gltf_json::accessor::{ComponentType, GenericComponentType, IndexComponentType, Type};
use gltf_json::validation::Checked;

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

/// One component as `f32`, `None` if `b` has the wrong length.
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

/// One unsigned index, `None` for a signed or float type or a wrong length.
fn read_index(b: &[u8], ct: ComponentType) -> Option<u32> {
    match ct {
        ComponentType::U8 => b.first().map(|&v| u32::from(v)),
        ComponentType::U16 => Some(u32::from(u16::from_le_bytes(b.try_into().ok()?))),
        ComponentType::U32 => Some(u32::from_le_bytes(b.try_into().ok()?)),
        _ => None,
    }
}

impl Importer<'_> {
    /// Checks accessor `a` against its buffer view and returns its layout.
    fn layout(&self, a: usize, allowed: &[Type], location: &str) -> Result<Layout<'_>> {
        let acc = self.find(&self.root.accessors, ("accessor", a, "accessors"), location)?;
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
            Some(v) => self.strided_view(a, v.value(), (count, esize, offset), location)?,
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

    /// Buffer view `v`'s bytes and stride, checked to hold accessor `a`'s
    /// `count` elements of `esize` bytes from byte `offset` on.
    fn strided_view(
        &self,
        a: usize,
        v: usize,
        (count, esize, offset): (usize, usize, u64),
        location: &str,
    ) -> Result<(&[u8], usize)> {
        let at = |m: String| self.err(location, format!("accessor {a}: {m}"));
        let (data, stride) = self.view_bytes(v, location)?;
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
                "{count} elements of {esize} bytes (stride {stride}, offset {offset}) are out of bounds of buffer view {v} ({} bytes)",
                data.len()
            )));
        }
        Ok((data, stride))
    }

    /// Decodes accessor `a` to `f32`, `dims` components per element.
    pub(super) fn read_floats(
        &self,
        a: usize,
        allowed: &[Type],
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
        let Checked::Valid(IndexComponentType(ict)) = sparse.indices.component_type else {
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
    pub(super) fn read_indices(&self, a: usize, location: &str) -> Result<Vec<u32>> {
        let l = self.layout(a, &[Type::Scalar], location)?;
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
        let sparse = self
            .root
            .accessors
            .get(a)
            .is_some_and(|acc| acc.sparse.is_some());
        if l.data.is_empty() || sparse {
            return self.read_indices_through_f32(a, location);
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

    /// Index accessors without a view or with sparse substitutions, rare
    /// enough not to need exact `u32`s: decoded through `f32`, rejecting
    /// what `f32` cannot hold exactly.
    fn read_indices_through_f32(&self, a: usize, location: &str) -> Result<Vec<u32>> {
        let (_, f) = self.read_floats(a, &[Type::Scalar], location)?;
        f.into_iter()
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
            .collect()
    }
}
