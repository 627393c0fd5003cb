//! The view-dependent half of `pipeline::analysis`, on the CPU rasterizer: per
//! pixel, the translucent fragments in front of the opaque surface, their
//! count (depth complexity), and whether each painter's draw order is the
//! per-pixel depth order. Nothing is shaded.

use super::opaque::opaque_visibility;
use super::setup::Prepared;
use super::tiles::{self, Tile};
use crate::composite::painter::{object_order, triangle_order};
use crate::fragment::sort_key;
use rayon::prelude::*;

/// Where a painter's order first disagrees with the per-pixel depth order.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct Violation {
    /// Pixel column.
    pub x: u32,
    /// Pixel row.
    pub y: u32,
    /// Primitive in front at that pixel (by depth, then id).
    pub front: u32,
    /// Primitive just behind it, which the painter draws after it.
    pub behind: u32,
}

/// What the census found.
#[derive(Clone, Debug, Default)]
pub struct Census {
    /// `histogram[k]`: pixels with exactly k translucent fragments.
    pub histogram: Vec<u64>,
    /// Translucent fragments in front of the opaque surfaces.
    pub fragments: u64,
    /// First violation of the object order, if any.
    pub object: Option<Violation>,
    /// First violation of the triangle order, if any.
    pub triangle: Option<Violation>,
    /// Per pixel (row-major over the frame), its translucent fragments in
    /// front of the opaque surface: the depth complexity the histogram counts.
    pub depth: Vec<u32>,
}

fn ranks(order: &[u32], prims: usize) -> Vec<u32> {
    let mut r = vec![u32::MAX; prims];
    for (i, &p) in order.iter().enumerate() {
        r[p as usize] = i as u32;
    }
    r
}

fn check(keys: &[u64], prep: &Prepared, rank: &[u32], x: u32, y: u32) -> Option<Violation> {
    keys.windows(2).find_map(|w| {
        let (f, b) = (
            prep.subs[(w[0] & 0xffff_ffff) as usize].prim,
            prep.subs[(w[1] & 0xffff_ffff) as usize].prim,
        );
        // The painter draws the front fragment last: its rank must be higher.
        (rank[f as usize] <= rank[b as usize]).then_some(Violation {
            x,
            y,
            front: f,
            behind: b,
        })
    })
}

fn tile_census(
    prep: &Prepared,
    tile: &Tile,
    opaque: &[u32],
    translucent: &[u32],
    ro: &[u32],
    rt: &[u32],
) -> Census {
    let (okeys, _, _) = opaque_visibility(prep, tile, opaque);
    let mut lists: Vec<Vec<u64>> = vec![Vec::new(); tile.len()];
    for &s in translucent {
        let sub = &prep.subs[s as usize];
        sub.tri
            .raster(tile.x0, tile.y0, tile.x1, tile.y1, |x, y, e| {
                let i = tile.local(x, y);
                let k = sort_key(super::shade::depth_at(sub, e), s);
                if k < okeys[i] {
                    lists[i].push(k);
                }
            });
    }
    let mut c = Census::default();
    for (i, l) in lists.iter_mut().enumerate() {
        l.sort_unstable();
        let (x, y) = (
            tile.x0 + i as u32 % tile.width(),
            tile.y0 + i as u32 / tile.width(),
        );
        if c.histogram.len() <= l.len() {
            c.histogram.resize(l.len() + 1, 0);
        }
        c.histogram[l.len()] += 1;
        c.depth.push(l.len() as u32);
        c.fragments += l.len() as u64;
        if c.object.is_none() {
            c.object = check(l, prep, ro, x, y);
        }
        if c.triangle.is_none() {
            c.triangle = check(l, prep, rt, x, y);
        }
    }
    c
}

/// Runs the census over the whole view.
pub fn census(prep: &Prepared) -> Census {
    let (tiles_x, tiles) = tiles::grid(prep.width, prep.height);
    let [opaque_lists, lists] = tiles::bin_opaque_translucent(prep, tiles_x, tiles.len());
    let n = prep.tris.len();
    let ro = ranks(&object_order(prep.scene, prep.view), n);
    let rt = ranks(&triangle_order(prep.scene, prep.view), n);
    let parts: Vec<Census> = tiles
        .par_iter()
        .map(|t| tile_census(prep, t, &opaque_lists[t.index], &lists[t.index], &ro, &rt))
        .collect();
    // Merge in tile order, so the first violation reported is deterministic.
    let mut out = Census {
        depth: vec![0; prep.width as usize * prep.height as usize],
        ..Census::default()
    };
    for (t, p) in tiles.iter().zip(parts) {
        for (i, &d) in p.depth.iter().enumerate() {
            let (x, y) = (t.x0 + i as u32 % t.width(), t.y0 + i as u32 / t.width());
            out.depth[(y * prep.width + x) as usize] = d;
        }
        if out.histogram.len() < p.histogram.len() {
            out.histogram.resize(p.histogram.len(), 0);
        }
        for (k, v) in p.histogram.iter().enumerate() {
            out.histogram[k] += v;
        }
        out.fragments += p.fragments;
        out.object = out.object.or(p.object);
        out.triangle = out.triangle.or(p.triangle);
    }
    out
}
