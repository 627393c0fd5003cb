//! Screen tiles and binning: which screen triangles touch which tile, in a
//! given order. Tiles are processed in parallel and independently.

use super::raster::TILE;
use super::setup::Prepared;

/// A tile's inclusive pixel rectangle.
#[derive(Clone, Copy, Debug)]
pub struct Tile {
    /// Index in the tile grid, row-major.
    pub index: usize,
    /// Left column.
    pub x0: u32,
    /// Top row.
    pub y0: u32,
    /// Right column (inclusive).
    pub x1: u32,
    /// Bottom row (inclusive).
    pub y1: u32,
}

impl Tile {
    /// Width in pixels.
    pub fn width(&self) -> u32 {
        self.x1 - self.x0 + 1
    }
    /// Height in pixels.
    pub fn height(&self) -> u32 {
        self.y1 - self.y0 + 1
    }
    /// Pixels in the tile (never 0: the bounds are inclusive).
    #[allow(clippy::len_without_is_empty)]
    pub fn len(&self) -> usize {
        (self.width() * self.height()) as usize
    }
    /// Tile-local index of pixel (x, y).
    #[inline]
    pub fn local(&self, x: u32, y: u32) -> usize {
        ((y - self.y0) * self.width() + (x - self.x0)) as usize
    }
}

/// The number of tiles covering a `width` x `height` frame.
pub fn count(width: u32, height: u32) -> u64 {
    u64::from(width.div_ceil(TILE)) * u64::from(height.div_ceil(TILE))
}

/// The tile grid of a `width x height` viewport.
pub fn grid(width: u32, height: u32) -> (u32, Vec<Tile>) {
    let tx = width.div_ceil(TILE);
    let ty = height.div_ceil(TILE);
    let tiles = (0..ty)
        .flat_map(|j| (0..tx).map(move |i| (i, j)))
        .enumerate()
        .map(|(index, (i, j))| Tile {
            index,
            x0: i * TILE,
            y0: j * TILE,
            x1: ((i + 1) * TILE).min(width) - 1,
            y1: ((j + 1) * TILE).min(height) - 1,
        })
        .collect();
    (tx, tiles)
}

/// Per-tile lists of screen triangles (indices into `prep.subs`), all in
/// one buffer: tile `t`'s list is `bins[t]`, in the order binned.
#[derive(Clone, Debug, Default, PartialEq, Eq)]
pub struct Bins {
    /// Per tile, the first entry of its list in `items` (n + 1 entries).
    starts: Vec<usize>,
    items: Vec<u32>,
}

impl Bins {
    /// The number of tiles.
    pub fn tiles(&self) -> usize {
        self.starts.len().saturating_sub(1)
    }
}

impl std::ops::Index<usize> for Bins {
    type Output = [u32];
    #[inline]
    fn index(&self, tile: usize) -> &[u32] {
        &self.items[self.starts[tile]..self.starts[tile + 1]]
    }
}

/// The inclusive tile rectangle `(tx0, ty0, tx1, ty1)` a screen triangle's
/// bounds overlap.
#[inline]
fn tile_rect(t: &super::raster::ScreenTri) -> (u32, u32, u32, u32) {
    (t.x0 / TILE, t.y0 / TILE, t.x1 / TILE, t.y1 / TILE)
}

/// Entries of `order` a binning task takes at a time, at the least.
const BIN_CHUNK: usize = 8192;

/// Bins screen triangles (indices into `prep.subs`, in the order given) to
/// the tiles their bounds overlap, each into the `K` sets of lists that
/// `class` names for it (`None`: none). Every tile's list keeps the given
/// order.
///
/// In parallel over chunks of `order`: each chunk counts its entries per
/// set and tile, places them tile by tile into a buffer of its own (a
/// counting sort, stable), and the tiles' lists are then joined from the
/// chunks' pieces in chunk order, tiles in parallel. `class` is made once
/// per chunk by `make_class` (it may keep state, such as the mesh of the
/// last primitive seen). (The sequential loop this replaced pushed into a
/// vector per tile, and each of its two passes, opaque and translucent,
/// classified every screen triangle.)
pub fn bin_by<const K: usize, C>(
    prep: &Prepared,
    tiles_x: u32,
    n_tiles: usize,
    order: &[u32],
    make_class: impl Fn() -> C + Sync,
) -> [Bins; K]
where
    C: FnMut(u32) -> Option<usize>,
{
    use rayon::prelude::*;
    // A chunk notes each entry's set in a byte (`u8::MAX`: none).
    const { assert!(K < u8::MAX as usize) };
    // At most a few chunks per worker, and none shorter than its `K`
    // counts per tile: the counts then take no more than a word per entry
    // of `order` (a large frame of few triangles on many workers bins in
    // fewer chunks).
    let chunk = BIN_CHUNK.max(K * n_tiles).max(
        order
            .len()
            .div_ceil(4 * rayon::current_num_threads().max(1)),
    );
    let at = |tx: u32, ty: u32| (ty * tiles_x + tx) as usize;
    // Per chunk: per set and tile, the start of its piece (K * n_tiles + 1
    // entries), and the pieces.
    let parts: Vec<(Vec<usize>, Vec<u32>)> = order
        .par_chunks(chunk)
        .map(|part| {
            let mut class = make_class();
            let mut classes = Vec::with_capacity(part.len());
            let mut starts = vec![0usize; K * n_tiles + 1];
            for &s in part {
                let k = class(s).filter(|&k| k < K);
                classes.push(k.map_or(u8::MAX, |k| k as u8));
                if let Some(k) = k {
                    let (tx0, ty0, tx1, ty1) = tile_rect(&prep.subs[s as usize].tri);
                    for ty in ty0..=ty1 {
                        for tx in tx0..=tx1 {
                            starts[k * n_tiles + at(tx, ty) + 1] += 1;
                        }
                    }
                }
            }
            for i in 0..K * n_tiles {
                starts[i + 1] += starts[i];
            }
            let mut items = vec![0u32; starts[K * n_tiles]];
            // `next[i]` walks piece i (starts shifted by one).
            let mut next = starts.clone();
            for (&s, &k) in part.iter().zip(&classes) {
                if k == u8::MAX {
                    continue;
                }
                let (tx0, ty0, tx1, ty1) = tile_rect(&prep.subs[s as usize].tri);
                for ty in ty0..=ty1 {
                    for tx in tx0..=tx1 {
                        let p = &mut next[k as usize * n_tiles + at(tx, ty)];
                        items[*p] = s;
                        *p += 1;
                    }
                }
            }
            (starts, items)
        })
        .collect();
    std::array::from_fn(|k| {
        fn piece(p: &(Vec<usize>, Vec<u32>), i: usize) -> &[u32] {
            &p.1[p.0[i]..p.0[i + 1]]
        }
        let mut starts = Vec::with_capacity(n_tiles + 1);
        starts.push(0);
        for t in 0..n_tiles {
            let n: usize = parts.iter().map(|p| piece(p, k * n_tiles + t).len()).sum();
            starts.push(starts[t] + n);
        }
        let mut items = vec![0u32; starts[n_tiles]];
        // Split the buffer into the tiles' lists, then fill them in parallel.
        let mut lists = Vec::with_capacity(n_tiles);
        let mut rest = items.as_mut_slice();
        for t in 0..n_tiles {
            let (list, tail) = rest.split_at_mut(starts[t + 1] - starts[t]);
            lists.push(list);
            rest = tail;
        }
        lists.into_par_iter().enumerate().for_each(|(t, list)| {
            let mut o = 0;
            for p in &parts {
                let src = piece(p, k * n_tiles + t);
                list[o..o + src.len()].copy_from_slice(src);
                o += src.len();
            }
        });
        Bins { starts, items }
    })
}

/// Bins screen triangles (indices into `prep.subs`, in the order given) to
/// the tiles their bounds overlap. Each tile's list keeps the given order.
pub fn bin(prep: &Prepared, tiles_x: u32, n_tiles: usize, order: &[u32]) -> Bins {
    let [bins] = bin_by::<1, _>(prep, tiles_x, n_tiles, order, || |_| Some(0));
    bins
}

/// Every screen triangle binned in id order, opaque ones into the first
/// set of lists and translucent ones into the second.
pub fn bin_opaque_translucent(prep: &Prepared, tiles_x: u32, n_tiles: usize) -> [Bins; 2] {
    let ids: Vec<u32> = prep.subs.ids().collect();
    // Per mesh, whether its material is translucent; a screen triangle's
    // mesh is found from its primitive, ids being in primitive order.
    let scene = prep.scene;
    let translucent: Vec<bool> = scene
        .meshes
        .iter()
        .map(|m| scene.materials[m.material].is_translucent())
        .collect();
    let translucent = &translucent;
    bin_by::<2, _>(prep, tiles_x, n_tiles, &ids, || {
        let mut mesh = 0usize;
        move |s| {
            let prim = prep.subs[s as usize].prim;
            let first = &prep.first_prim;
            let inside =
                |m: usize| first[m] <= prim && first.get(m + 1).is_none_or(|&next| prim < next);
            if !inside(mesh) {
                mesh = first.partition_point(|&f| f <= prim) - 1;
            }
            Some(usize::from(translucent[mesh]))
        }
    })
}

/// The sequential binning `bin_by` replaced, kept as the oracle of its
/// test.
#[cfg(test)]
fn bin_sequential(
    prep: &Prepared,
    tiles_x: u32,
    n_tiles: usize,
    order: impl Iterator<Item = u32>,
) -> Vec<Vec<u32>> {
    let mut lists = vec![Vec::new(); n_tiles];
    for s in order {
        let (tx0, ty0, tx1, ty1) = tile_rect(&prep.subs[s as usize].tri);
        for ty in ty0..=ty1 {
            for tx in tx0..=tx1 {
                lists[(ty * tiles_x + tx) as usize].push(s);
            }
        }
    }
    lists
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::scene::presets;

    fn as_lists(b: &Bins) -> Vec<Vec<u32>> {
        (0..b.tiles()).map(|t| b[t].to_vec()).collect()
    }

    /// The parallel binning gives each tile the list the sequential loop
    /// gave, in the same order: opaque and translucent apart (a scene of
    /// both, many meshes, several binning chunks, triangles over several
    /// tiles), and a painter's order that is not the id order, on 1 and 3
    /// workers.
    #[test]
    fn parallel_binning_is_the_sequential_one() {
        let mut several_chunks = false;
        for (scene, w, h) in [
            ("shading", 200, 150),
            ("foliage", 161, 120),
            ("hair:strands=1000", 128, 96),
        ] {
            let scene = presets::build(scene).unwrap();
            let prep = Prepared::new(&scene, w, h, None);
            prep.check_placeable().unwrap();
            let (tx, tiles) = grid(w, h);
            let n = tiles.len();
            let translucent = |s: &u32| prep.is_translucent(&prep.subs[*s as usize]);
            let opaque = bin_sequential(&prep, tx, n, prep.subs.ids().filter(|s| !translucent(s)));
            let trans = bin_sequential(&prep, tx, n, prep.subs.ids().filter(translucent));
            // A painter-like order: ids reversed in blocks, not id order.
            let mut order: Vec<u32> = prep.subs.ids().collect();
            for c in order.chunks_mut(1000) {
                c.reverse();
            }
            let painted = bin_sequential(&prep, tx, n, order.iter().copied());
            for threads in [1, 3] {
                let pool = rayon::ThreadPoolBuilder::new()
                    .num_threads(threads)
                    .build()
                    .unwrap();
                pool.install(|| {
                    let [o, t] = bin_opaque_translucent(&prep, tx, n);
                    assert_eq!(as_lists(&o), opaque);
                    assert_eq!(as_lists(&t), trans);
                    assert_eq!(as_lists(&bin(&prep, tx, n, &order)), painted);
                });
            }
            // What the cases are for: both kinds of surface, triangles
            // over more than one tile, more ids than one chunk takes.
            let entries = |l: &[Vec<u32>]| l.iter().map(Vec::len).sum::<usize>();
            assert!(entries(&opaque) > 0 && entries(&trans) > 0);
            assert!(entries(&opaque) + entries(&trans) > prep.subs.count());
            several_chunks |= order.len() > 2 * BIN_CHUNK;
        }
        assert!(several_chunks);
    }
}
