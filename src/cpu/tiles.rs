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

/// Bins screen triangles (indices into `prep.subs`, in the order given) to
/// the tiles their bounds overlap. Each tile's list keeps the given order.
pub fn bin(
    prep: &Prepared,
    tiles_x: u32,
    n_tiles: usize,
    order: impl Iterator<Item = u32>,
) -> Vec<Vec<u32>> {
    let mut lists = vec![Vec::new(); n_tiles];
    for s in order {
        let t = &prep.subs[s as usize].tri;
        for ty in t.y0 / TILE..=t.y1 / TILE {
            for tx in t.x0 / TILE..=t.x1 / TILE {
                lists[(ty * tiles_x + tx) as usize].push(s);
            }
        }
    }
    lists
}
