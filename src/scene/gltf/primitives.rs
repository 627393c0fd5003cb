//! One (node, primitive) pair to one [`Mesh`] (module docs, rules 1 to 3,
//! 9 and 10), in named steps: which accessors feed it, the vertex budget,
//! the attributes read and counted, the triangles assembled by mode and
//! range-checked, the world transform applied (cofactor matrix for normals,
//! winding swapped under a mirror), degenerate triangles refused, and the
//! mesh built with its material.

use super::{Importer, MAX_TRIANGLES, MAX_VERTICES};
use crate::error::Result;
use crate::scene::{vertex_normals, Mesh};
use glam::{DVec3, Mat3, Mat4, Vec2, Vec3, Vec4};
use gltf_json::accessor::Type;
use gltf_json::mesh::{Mode, Semantic};
use gltf_json::validation::Checked;

/// The accessors (and material) a triangle primitive draws from.
struct Sources {
    mode: Mode,
    position: usize,
    normal: Option<usize>,
    tangent: Option<usize>,
    uv: Option<usize>,
    color: Option<usize>,
    indices: Option<usize>,
    material: Option<usize>,
}

/// Vertex attributes as read from the file, in the primitive's own space.
struct Attributes {
    positions: Vec<f32>,
    normals: Option<Vec<f32>>,
    tangents: Option<Vec<f32>>,
    uvs: Option<Vec<f32>>,
    /// Components per colour (3 or 4) and the colours.
    colors: Option<(usize, Vec<f32>)>,
}

impl Attributes {
    fn vertex_count(&self) -> usize {
        self.positions.len() / 3
    }
}

/// A node's world transform and what normals and tangents need of it.
struct WorldTransform {
    world: Mat4,
    /// The linear part, which moves tangents.
    lin: Mat3,
    /// -1 under a mirror (negative determinant), else 1.
    sign: f32,
    /// Cofactor matrix: det * inverse-transpose, defined even when det = 0;
    /// times `sign`, so that it keeps normals' orientation.
    cof: Mat3,
}

impl WorldTransform {
    fn new(world: Mat4) -> Self {
        let lin = Mat3::from_mat4(world);
        let sign = if lin.determinant() < 0.0 { -1.0 } else { 1.0 };
        let cof = Mat3::from_cols(
            lin.y_axis.cross(lin.z_axis),
            lin.z_axis.cross(lin.x_axis),
            lin.x_axis.cross(lin.y_axis),
        ) * sign;
        WorldTransform {
            world,
            lin,
            sign,
            cof,
        }
    }

    fn mirrors(&self) -> bool {
        self.sign < 0.0
    }

    fn positions(&self, pos: &[f32]) -> Vec<Vec3> {
        pos.chunks_exact(3)
            .map(|c| self.world.transform_point3(Vec3::new(c[0], c[1], c[2])))
            .collect()
    }

    /// World normals; a stored normal that does not survive the transform
    /// (zero length) is replaced by the area-weighted vertex normal.
    fn normals(&self, stored: Option<&[f32]>, positions: &[Vec3], tris: &[[u32; 3]]) -> Vec<Vec3> {
        let Some(v) = stored else {
            return vertex_normals(positions, tris);
        };
        let mut out: Vec<Option<Vec3>> = v
            .chunks_exact(3)
            .map(|c| (self.cof * Vec3::new(c[0], c[1], c[2])).try_normalize())
            .collect();
        if out.iter().any(Option::is_none) {
            let computed = vertex_normals(positions, tris);
            for (o, c) in out.iter_mut().zip(computed) {
                o.get_or_insert(c);
            }
        }
        out.into_iter().map(|o| o.unwrap_or(Vec3::Z)).collect()
    }

    /// World tangents, `w` flipped under a mirror.
    fn tangents(&self, v: &[f32]) -> Vec<Vec4> {
        v.chunks_exact(4)
            .map(|c| {
                let t = self.lin * Vec3::new(c[0], c[1], c[2]);
                t.try_normalize().unwrap_or(t).extend(c[3] * self.sign)
            })
            .collect()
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
    /// Imports primitive `p` of mesh `m` under the world transform `world`.
    pub(super) fn primitive(
        &mut self,
        m: usize,
        p: usize,
        world: Mat4,
        name: String,
    ) -> Result<()> {
        let Some(src) = self.sources(m, p, &name)? else {
            return Ok(());
        };
        self.check_vertex_budget(src.position, &name)?;
        let attrs = self.attributes(&src, &name)?;
        let n = attrs.vertex_count();
        let mut tris = self.triangles(src.mode, src.indices, n, &name)?;
        let xf = WorldTransform::new(world);
        let positions = xf.positions(&attrs.positions);
        if xf.mirrors() {
            for t in &mut tris {
                t.swap(1, 2);
            }
        }
        self.check_degenerate(&positions, &tris, &name)?;
        if tris.is_empty() {
            self.report
                .skipped_primitives
                .push(format!("{name}: no triangles"));
            return Ok(());
        }
        let normals = xf.normals(attrs.normals.as_deref(), &positions, &tris);
        let tangents = attrs.tangents.map(|v| xf.tangents(&v));
        let uvs = attrs
            .uvs
            .map(|v| v.chunks_exact(2).map(|c| Vec2::new(c[0], c[1])).collect());
        let colors = attrs.colors.map(|(d, v)| {
            v.chunks_exact(d)
                .map(|c| Vec4::new(c[0], c[1], c[2], c.get(3).copied().unwrap_or(1.0)))
                .collect()
        });
        let material = match src.material {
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

    /// The accessors of a triangle primitive; `None` (and a line in the
    /// report) for points and lines.
    fn sources(&mut self, m: usize, p: usize, name: &str) -> Result<Option<Sources>> {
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
                return Ok(None);
            }
            Checked::Invalid => return Err(self.err(name, "unknown primitive mode")),
        };
        let attr = |s: Semantic| prim.attributes.get(&Checked::Valid(s)).map(|a| a.value());
        let Some(position) = attr(Semantic::Positions) else {
            return Err(self.err(name, "primitive has no POSITION attribute"));
        };
        Ok(Some(Sources {
            mode,
            position,
            normal: attr(Semantic::Normals),
            tangent: attr(Semantic::Tangents),
            uv: attr(Semantic::TexCoords(0)),
            color: attr(Semantic::Colors(0)),
            indices: prim.indices.map(|i| i.value()),
            material: prim.material.map(|i| i.value()),
        }))
    }

    /// The vertex limit, checked on the declared count before anything is
    /// allocated.
    fn check_vertex_budget(&self, position: usize, name: &str) -> Result<()> {
        let declared = self.root.accessors.get(position).map_or(0, |a| a.count.0);
        if (self.vertices as u64).saturating_add(declared) > MAX_VERTICES as u64 {
            return Err(self.err(
                name,
                format!("the scene would have more than {MAX_VERTICES} vertices"),
            ));
        }
        Ok(())
    }

    /// Reads the vertex attributes, each with as many elements as positions.
    fn attributes(&self, src: &Sources, name: &str) -> Result<Attributes> {
        let read = |a: Option<usize>, ty: &[Type], what: &str| match a {
            Some(a) => self
                .read_floats(a, ty, &format!("{name}: {what}"))
                .map(Some),
            None => Ok(None),
        };
        let (_, positions) =
            self.read_floats(src.position, &[Type::Vec3], &format!("{name}: POSITION"))?;
        let attrs = Attributes {
            positions,
            normals: read(src.normal, &[Type::Vec3], "NORMAL")?.map(|r| r.1),
            tangents: read(src.tangent, &[Type::Vec4], "TANGENT")?.map(|r| r.1),
            uvs: read(src.uv, &[Type::Vec2], "TEXCOORD_0")?.map(|r| r.1),
            colors: read(src.color, &[Type::Vec3, Type::Vec4], "COLOR_0")?,
        };
        let n = attrs.vertex_count();
        let same_count = |what: &str, len: usize| -> Result<()> {
            if len == n {
                Ok(())
            } else {
                Err(self.err(name, format!("{what} has {len} elements for {n} positions")))
            }
        };
        if let Some(v) = &attrs.normals {
            same_count("NORMAL", v.len() / 3)?;
        }
        if let Some(v) = &attrs.tangents {
            same_count("TANGENT", v.len() / 4)?;
        }
        if let Some(v) = &attrs.uvs {
            same_count("TEXCOORD_0", v.len() / 2)?;
        }
        if let Some((d, v)) = &attrs.colors {
            same_count("COLOR_0", v.len() / d)?;
        }
        Ok(attrs)
    }

    /// The primitive's triangles over `n` vertices: indices read (or
    /// sequential), assembled by mode, within the triangle budget and in
    /// range.
    fn triangles(
        &mut self,
        mode: Mode,
        indices: Option<usize>,
        n: usize,
        name: &str,
    ) -> Result<Vec<[u32; 3]>> {
        let raw = match indices {
            Some(a) => self.read_indices(a, &format!("{name}: indices"))?,
            None => (0..n as u32).collect(),
        };
        if mode == Mode::Triangles && raw.len() % 3 != 0 {
            self.report.notes.push(format!(
                "{name}: {} trailing indices (not a whole triangle) dropped",
                raw.len() % 3
            ));
        }
        let tris = assemble(mode, &raw);
        if self.triangles + tris.len() > MAX_TRIANGLES {
            return Err(self.err(
                name,
                format!("the scene would have more than {MAX_TRIANGLES} triangles"),
            ));
        }
        for (t, tri) in tris.iter().enumerate() {
            if let Some(&bad) = tri.iter().find(|&&i| i as usize >= n) {
                return Err(self.err(
                    name,
                    format!("triangle {t}: index {bad} out of range ({n} vertices)"),
                ));
            }
        }
        Ok(tris)
    }

    /// Degenerate triangles are an error (module docs, rule 9). The test is
    /// the one `Scene::validate` applies, in f64.
    fn check_degenerate(&self, positions: &[Vec3], tris: &[[u32; 3]], name: &str) -> Result<()> {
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
                    name,
                    format!(
                        "triangle {t} (vertices {} {} {}): {why}",
                        tri[0], tri[1], tri[2]
                    ),
                ));
            }
        }
        Ok(())
    }
}

#[cfg(test)]
mod tests {
    use super::*;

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
}
