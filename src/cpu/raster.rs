//! The CPU rasterizer: fixed-point edge functions with Vulkan/D3D rules.
//!
//! 1. Vertices are snapped to 1/256 pixel ([`SUBPIXEL_BITS`] = 8, as
//!    llvmpipe and most GPUs), edge functions are exact `i64` arithmetic.
//! 2. Pixel centres are at +0.5. A pixel is covered when its centre is
//!    inside all three edges, or on an edge that is a top or left edge (the
//!    top-left rule), so two triangles sharing an edge cover each pixel of
//!    it exactly once.
//! 3. Triangles are rasterized per screen tile; a tile's result depends only
//!    on the triangles binned to it, in list order, so the image is
//!    bit-identical whatever the thread count.

use glam::Vec3;

/// Sub-pixel precision of snapped vertex coordinates.
pub const SUBPIXEL_BITS: u32 = 8;
/// One pixel in fixed point.
pub const ONE: i64 = 1 << SUBPIXEL_BITS;
/// Tile edge in pixels. 64 rather than 32: a quarter of the tiles, so
/// fewer (screen triangle, tile) pairs each paying the per-triangle set-up
/// of `ScreenTri::raster`; warm 1024x1024 frames of `spheres64.gltf`
/// took 0-7% less wall time for every strategy timed (the CPU's `wboit`,
/// `abuffer`, `peel:4`, `dualpeel`, lit `spheres`; `mlab:4` and `mboit`
/// unchanged), with the same peak resident size.
pub const TILE: u32 = 64;

/// Snaps a screen coordinate (pixels) to fixed point, to nearest with
/// halves to even, rounded as llvmpipe rounds it (Vulkan leaves the
/// rounding to the implementation): the offset to the pixel centre is taken
/// off in f32 first, so a position the subtraction rounds snaps as there.
#[inline]
pub fn snap(v: f32) -> i64 {
    let s = (v - 0.5) * ONE as f32;
    // Below 2^22 in magnitude, adding and taking off 1.5 * 2^23 rounds to
    // an integer, halves to even (the sum lies in [2^23, 2^24), where f32's
    // step is 1, and the default rounding is to nearest, ties to even):
    // `round_ties_even` without a call (the x86-64 baseline has no
    // rounding instruction, so it calls `rintf`, six times a triangle).
    const MAGIC: f32 = 12_582_912.0;
    let r = if s.abs() < 4_194_304.0 {
        (s + MAGIC) - MAGIC
    } else {
        s.round_ties_even()
    };
    r as i64 + ONE / 2
}

/// A screen triangle ready to rasterize: fixed-point vertices in an order
/// where the inside of every edge is positive. Coordinates are stored in
/// `i32` (a frame keeps a screen triangle per triangle in view, and their
/// size is much of the vertex stage's time): the set-up's vertices lie
/// within twice the view volume (`vertex::clip::NDC_BOUND`) of frames at
/// most `options::MAX_DIMENSION` wide, under 2^23 in fixed point; edge
/// functions are evaluated in `i64`.
#[derive(Clone, Debug)]
pub struct ScreenTri {
    /// Fixed-point x of the vertices.
    pub x: [i32; 3],
    /// Fixed-point y of the vertices (y down).
    pub y: [i32; 3],
    /// `1 / A`, A being twice the area in fixed point squared, for the weights.
    pub inv_area: f64,
    /// Edge bias: 0 for top-left edges, -1 otherwise (`E + bias >= 0` is inside).
    pub bias: [i8; 3],
    /// Inclusive pixel bounds, clamped to the viewport.
    pub x0: u32,
    /// See `x0`.
    pub y0: u32,
    /// See `x0`.
    pub x1: u32,
    /// See `x0`.
    pub y1: u32,
}

/// `E_ab(p)`: positive on the inside of edge `a -> b` for the orientation
/// [`ScreenTri`] keeps.
#[inline]
fn edge(ax: i64, ay: i64, bx: i64, by: i64, px: i64, py: i64) -> i64 {
    (px - ax) * (by - ay) - (py - ay) * (bx - ax)
}

/// Top-left rule for edge `a -> b` in the positive-inside orientation with y
/// down: a top edge is horizontal with the triangle below it (dx < 0 here),
/// a left edge goes down the screen (dy > 0 here).
#[inline]
fn is_top_left(dx: i64, dy: i64) -> bool {
    (dy == 0 && dx < 0) || dy > 0
}

impl ScreenTri {
    /// Sets up a triangle from fixed-point vertices. Returns the triangle and
    /// the permutation applied (`order[k]` is the input vertex now at `k`), or
    /// `None` when it has zero area or covers no pixel centre of the
    /// `width x height` viewport, or when a coordinate does not fit `i32`
    /// (beyond 8 million pixels out: the set-up never makes one). `front` tells whether the input order
    /// was counter-clockwise in normalised device coordinates (y up).
    pub fn new(
        x: [i64; 3],
        y: [i64; 3],
        width: u32,
        height: u32,
    ) -> Option<(ScreenTri, [usize; 3], bool)> {
        let a = edge(x[0], y[0], x[1], y[1], x[2], y[2]);
        if a == 0 {
            return None;
        }
        // With y down, a positive E_01(v2) is counter-clockwise in NDC: front-facing.
        let front = a > 0;
        let order = if front { [0, 1, 2] } else { [0, 2, 1] };
        let x = order.map(|i| x[i]);
        let y = order.map(|i| y[i]);
        let bias: [i8; 3] = std::array::from_fn(|a| {
            let b = (a + 1) % 3;
            if is_top_left(x[b] - x[a], y[b] - y[a]) {
                0
            } else {
                -1
            }
        });
        // Pixel centres (px + 0.5) inside the bounding box.
        let lo = |v: i64| ((v - ONE / 2 + ONE - 1).div_euclid(ONE)).max(0);
        let hi = |v: i64, n: u32| ((v - ONE / 2).div_euclid(ONE)).min(n as i64 - 1);
        let (xmin, xmax) = (*x.iter().min().unwrap(), *x.iter().max().unwrap());
        let (ymin, ymax) = (*y.iter().min().unwrap(), *y.iter().max().unwrap());
        let (x0, x1, y0, y1) = (lo(xmin), hi(xmax, width), lo(ymin), hi(ymax, height));
        if x0 > x1 || y0 > y1 {
            return None;
        }
        let narrow = |v: [i64; 3]| -> Option<[i32; 3]> {
            Some([
                i32::try_from(v[0]).ok()?,
                i32::try_from(v[1]).ok()?,
                i32::try_from(v[2]).ok()?,
            ])
        };
        let t = ScreenTri {
            x: narrow(x)?,
            y: narrow(y)?,
            inv_area: 1.0 / a.abs() as f64,
            bias,
            x0: x0 as u32,
            y0: y0 as u32,
            x1: x1 as u32,
            y1: y1 as u32,
        };
        Some((t, order, front))
    }

    /// Whether the triangle spans less than [`LANE_EXTENT`] in x and in y,
    /// where its edge values at the pixels it covers (and a few beyond)
    /// fit in `i32` lanes.
    #[inline]
    pub fn within_lane_extent(&self) -> bool {
        let extent = |v: [i32; 3]| {
            let v = v.map(i64::from);
            v[0].max(v[1]).max(v[2]) - v[0].min(v[1]).min(v[2])
        };
        extent(self.x) < LANE_EXTENT && extent(self.y) < LANE_EXTENT
    }

    /// A screen triangle that covers nothing (its bounds are empty).
    pub fn empty() -> ScreenTri {
        ScreenTri {
            x: [0; 3],
            y: [0; 3],
            inv_area: 0.0,
            bias: [-1; 3],
            x0: 1,
            y0: 1,
            x1: 0,
            y1: 0,
        }
    }

    /// The three edge functions at the centre of pixel (px, py); edge `k` is
    /// opposite vertex `(k + 2) % 3`, so `e[1]` weighs vertex 0, `e[2]`
    /// vertex 1 and `e[0]` vertex 2.
    #[inline]
    pub fn edges_at(&self, px: u32, py: u32) -> [i64; 3] {
        let (cx, cy) = (px as i64 * ONE + ONE / 2, py as i64 * ONE + ONE / 2);
        let (x, y) = (self.x.map(i64::from), self.y.map(i64::from));
        [
            edge(x[0], y[0], x[1], y[1], cx, cy),
            edge(x[1], y[1], x[2], y[2], cx, cy),
            edge(x[2], y[2], x[0], y[0], cx, cy),
        ]
    }

    /// Whether edge values are inside under the top-left rule.
    #[inline]
    pub fn inside(&self, e: [i64; 3]) -> bool {
        let b = self.bias.map(i64::from);
        e[0] + b[0] >= 0 && e[1] + b[1] >= 0 && e[2] + b[2] >= 0
    }

    /// Screen-space barycentric weights of the (reordered) vertices.
    #[inline]
    pub fn weights(&self, e: [i64; 3]) -> Vec3 {
        let inv = self.inv_area;
        let w0 = e[1] as f64 * inv;
        let w1 = e[2] as f64 * inv;
        let w2 = e[0] as f64 * inv;
        Vec3::new(w0 as f32, w1 as f32, w2 as f32)
    }

    /// Calls `f(px, py, edges)` for every covered pixel inside the inclusive
    /// rectangle `[rx0, rx1] x [ry0, ry1]`, row by row.
    #[inline]
    pub fn raster(
        &self,
        rx0: u32,
        ry0: u32,
        rx1: u32,
        ry1: u32,
        mut f: impl FnMut(u32, u32, [i64; 3]),
    ) {
        let (x0, x1) = (self.x0.max(rx0), self.x1.min(rx1));
        let (y0, y1) = (self.y0.max(ry0), self.y1.min(ry1));
        if x0 > x1 || y0 > y1 {
            return;
        }
        // Per-pixel steps of each edge function.
        let y = self.y.map(i64::from);
        let step = [
            (y[1] - y[0]) * ONE,
            (y[2] - y[1]) * ONE,
            (y[0] - y[2]) * ONE,
        ];
        // And per row: `edge` is linear in the pixel's y, so each row's
        // values at x0 are the row before's plus these, exactly in integers.
        let x = self.x.map(i64::from);
        let row_step = [
            (x[0] - x[1]) * ONE,
            (x[1] - x[2]) * ONE,
            (x[2] - x[0]) * ONE,
        ];
        let b = self.bias.map(i64::from);
        let lanes = RowLanes::new(self, step, b);
        let mut row = self.edges_at(x0, y0);
        for py in y0..=y1 {
            let mut e = row;
            for k in 0..3 {
                row[k] += row_step[k];
            }
            // A row in runs of up to 64 pixels: first the mask of covered
            // pixels, without a branch per pixel (`RowLanes::mask`), then
            // a call per covered pixel. (A test and branch per pixel
            // mispredicted at every edge of every row of small triangles.)
            let mut px = x0;
            loop {
                let n = (x1 - px).min(63) + 1;
                let mut mask = lanes.mask(e, n);
                while mask != 0 {
                    let i = mask.trailing_zeros();
                    mask &= mask - 1;
                    let d = i64::from(i);
                    f(
                        px + i,
                        py,
                        [e[0] + d * step[0], e[1] + d * step[1], e[2] + d * step[2]],
                    );
                }
                if x1 - px < 64 {
                    break;
                }
                let d = i64::from(n);
                for k in 0..3 {
                    e[k] += d * step[k];
                }
                px += n;
            }
        }
    }

    /// Calls `f(px, py, mask, e)` for each run of up to [`SPAN`] pixels
    /// of each row inside the rectangle, row by row: bit `i` of `mask` is
    /// set where pixel `px + i` is covered, `e` are the edge values at `px`.
    /// These are `raster`'s masks; `raster` keeps its own copy of the loop
    /// with the per-pixel calls written in: through this function's
    /// closure it cost 1.2% more instructions on the lit `spheres` preset
    /// (callgrind), where small triangles make the per-run call count.
    #[inline(always)]
    fn masks(
        &self,
        rx0: u32,
        ry0: u32,
        rx1: u32,
        ry1: u32,
        mut f: impl FnMut(u32, u32, u64, [i64; 3]),
    ) {
        let (x0, x1) = (self.x0.max(rx0), self.x1.min(rx1));
        let (y0, y1) = (self.y0.max(ry0), self.y1.min(ry1));
        if x0 > x1 || y0 > y1 {
            return;
        }
        let step = self.steps();
        // And per row: `edge` is linear in the pixel's y, so each row's
        // values at x0 are the row before's plus these, exactly in integers.
        let x = self.x.map(i64::from);
        let row_step = [
            (x[0] - x[1]) * ONE,
            (x[1] - x[2]) * ONE,
            (x[2] - x[0]) * ONE,
        ];
        let b = self.bias.map(i64::from);
        let lanes = RowLanes::new(self, step, b);
        let mut row = self.edges_at(x0, y0);
        for py in y0..=y1 {
            let mut e = row;
            for k in 0..3 {
                row[k] += row_step[k];
            }
            // The row in runs of up to 64 pixels, the mask of covered
            // pixels without a branch per pixel (`RowLanes::mask`).
            let mut px = x0;
            loop {
                let n = (x1 - px).min(SPAN as u32 - 1) + 1;
                let mask = lanes.mask(e, n);
                f(px, py, mask, e);
                if x1 - px < SPAN as u32 {
                    break;
                }
                let d = i64::from(n);
                for k in 0..3 {
                    e[k] += d * step[k];
                }
                px += n;
            }
        }
    }

    /// The per-pixel steps of the edge functions along a row (what
    /// [`ScreenTri::spans`] adds per pixel to the edge values it gives).
    #[inline]
    pub fn steps(&self) -> [i64; 3] {
        let y = self.y.map(i64::from);
        [
            (y[1] - y[0]) * ONE,
            (y[2] - y[1]) * ONE,
            (y[0] - y[2]) * ONE,
        ]
    }

    /// The covered pixels of [`ScreenTri::raster`] in the same order, a
    /// span at a time: `f(px, py, len, e)` says that pixels `px .. px +
    /// len` of row `py` are covered and that `e` are the edge values at
    /// `px` (pixel `px + d`'s are `e + d * steps()`). A row's covered
    /// pixels are consecutive (each edge's inside is a half-line along the
    /// row, and so is their intersection), so a span is the row's, or its
    /// part in one run of [`SPAN`] pixels of a wider rectangle.
    #[inline]
    pub fn spans(
        &self,
        rx0: u32,
        ry0: u32,
        rx1: u32,
        ry1: u32,
        mut f: impl FnMut(u32, u32, u32, [i64; 3]),
    ) {
        let step = self.steps();
        self.masks(rx0, ry0, rx1, ry1, |px, py, mask, e| {
            if mask != 0 {
                let first = mask.trailing_zeros();
                let len = mask.count_ones();
                debug_assert_eq!(mask >> first, u64::MAX >> (64 - len), "one span a run");
                let d = i64::from(first);
                f(
                    px + first,
                    py,
                    len,
                    [e[0] + d * step[0], e[1] + d * step[1], e[2] + d * step[2]],
                );
            }
        });
    }
}

/// The longest span [`ScreenTri::spans`] gives: one run of its masks.
pub const SPAN: usize = 64;

/// The largest extent, in fixed point, in x and in y of a triangle whose
/// rows [`RowLanes`] tests in `i32` lanes: 2^14, 64 pixels.
///
/// Why `i32` is then exact: a lane tests a pixel centre `p` at most three
/// pixels right of the rectangle's last column (the lanes go four at a
/// time), so `|p.x - a.x| < 2^14 + 2^10` and `|p.y - a.y| < 2^14` for
/// every vertex `a`, while `|b.x - a.x|` and `|b.y - a.y|` stay below
/// 2^14. Each edge function `(p.x - a.x)(b.y - a.y) - (p.y - a.y)(b.x -
/// a.x)` is then below `2^29 + 2^24` in magnitude, and with the bias of -1
/// and the lanes' offsets (below `4 * 2^22`) still far from `2^31`: the
/// `i32` values are the `i64` values, and so are their signs.
pub const LANE_EXTENT: i64 = 1 << 14;

/// How [`ScreenTri::raster`] and [`ScreenTri::spans`] find the covered
/// pixels of a run of up to 64 pixels of a row: a pixel is inside when
/// each `e + bias` is non-negative, that is when their bitwise or is (the
/// sign bit of the or is set when any sign bit is).
///
/// For a triangle within [`LANE_EXTENT`] in x and y, on x86-64, four
/// pixels at a time in SSE2 `i32` lanes (exact there, see
/// [`LANE_EXTENT`]); otherwise, and on other targets, a pixel at a time in
/// `i64`. On `spheres64.gltf`, whose triangles span a few pixels, the
/// pixel-at-a-time loop was a third of the rasterizer's instructions.
struct RowLanes {
    /// Per-pixel steps of the edge functions.
    step: [i64; 3],
    /// The edges' biases (`0` or `-1`).
    bias: [i64; 3],
    /// The four-lane form, for a narrow triangle.
    #[cfg(target_arch = "x86_64")]
    narrow: Option<Narrow>,
}

/// [`RowLanes`]' SSE2 constants: per edge, the lanes' offsets `[0, s, 2s,
/// 3s]` from the first pixel of four, and the step `4s` to the next four.
#[cfg(target_arch = "x86_64")]
struct Narrow {
    offsets: [std::arch::x86_64::__m128i; 3],
    step4: [std::arch::x86_64::__m128i; 3],
}

impl RowLanes {
    /// For `tri`, whose edge functions step by `step` per pixel and have
    /// biases `bias`.
    #[inline(always)]
    fn new(tri: &ScreenTri, step: [i64; 3], bias: [i64; 3]) -> RowLanes {
        #[cfg(target_arch = "x86_64")]
        let narrow = {
            tri.within_lane_extent().then(|| {
                use std::arch::x86_64::*;
                // Exact in i32: each step is below 2^22 (a difference of
                // two coordinates within 2^14, times 2^8), four of them
                // below 2^24.
                let s = step.map(|s| s as i32);
                // SAFETY: SSE2 is part of the x86-64 baseline.
                unsafe {
                    Narrow {
                        offsets: s.map(|s| _mm_set_epi32(3 * s, 2 * s, s, 0)),
                        step4: s.map(|s| _mm_set1_epi32(4 * s)),
                    }
                }
            })
        };
        RowLanes {
            step,
            bias,
            #[cfg(target_arch = "x86_64")]
            narrow,
        }
    }

    /// The mask of the covered pixels among `n` (1 to 64) from the one
    /// whose edge values are `e`: bit `i` for pixel `i`.
    #[inline(always)]
    fn mask(&self, e: [i64; 3], n: u32) -> u64 {
        let (b, step) = (self.bias, self.step);
        #[cfg(target_arch = "x86_64")]
        if let Some(l) = &self.narrow {
            use std::arch::x86_64::*;
            // The `i32` values are exact (`LANE_EXTENT`).
            let t = [e[0] + b[0], e[1] + b[1], e[2] + b[2]].map(|t| t as i32);
            let mut mask = 0u64;
            // SAFETY: SSE2 is part of the x86-64 baseline.
            unsafe {
                let mut v: [__m128i; 3] =
                    std::array::from_fn(|k| _mm_add_epi32(_mm_set1_epi32(t[k]), l.offsets[k]));
                for g in 0..n.div_ceil(4) {
                    let or = _mm_or_si128(_mm_or_si128(v[0], v[1]), v[2]);
                    // Bit `i` set: lane `i`'s sign bit, outside.
                    let outside = _mm_movemask_ps(_mm_castsi128_ps(or)) as u64;
                    mask |= (!outside & 0xf) << (4 * g);
                    for (v, &s) in v.iter_mut().zip(&l.step4) {
                        *v = _mm_add_epi32(*v, s);
                    }
                }
            }
            return mask & (u64::MAX >> (64 - n));
        }
        let mut t = [e[0] + b[0], e[1] + b[1], e[2] + b[2]];
        let mut mask = 0u64;
        for i in 0..n {
            mask |= u64::from((t[0] | t[1] | t[2]) >= 0) << i;
            for k in 0..3 {
                t[k] += step[k];
            }
        }
        mask
    }
}

/// Test support: xorshift64 numbers uniform in `[0, range)`, from `seed`.
#[cfg(test)]
pub(crate) fn uniform(seed: u64) -> impl FnMut(f32) -> f32 {
    let mut state = seed;
    move |range| {
        state ^= state << 13;
        state ^= state >> 7;
        state ^= state << 17;
        (state >> 40) as f32 / (1u64 << 24) as f32 * range
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn cover(t: &ScreenTri, w: u32, h: u32, grid: &mut [u32]) {
        t.raster(0, 0, w - 1, h - 1, |x, y, _| {
            grid[(y * w + x) as usize] += 1
        });
    }

    #[test]
    fn shared_edge_through_pixel_centres_is_covered_once() {
        // A square split along its diagonal; edges pass exactly through centres.
        let (w, h) = (8u32, 8u32);
        let p = |x: f32, y: f32| (snap(x), snap(y));
        let quad = [p(0.5, 0.5), p(6.5, 0.5), p(6.5, 6.5), p(0.5, 6.5)];
        let mut grid = vec![0u32; (w * h) as usize];
        for tri in [[0, 1, 2], [0, 2, 3]] {
            let x = tri.map(|i| quad[i].0);
            let y = tri.map(|i| quad[i].1);
            let (t, _, _) = ScreenTri::new(x, y, w, h).unwrap();
            cover(&t, w, h, &mut grid);
        }
        assert!(grid.iter().all(|&c| c <= 1), "{grid:?}");
        // Top-left: the top row and left column of centres are in, bottom and right out.
        let covered: u32 = grid.iter().sum();
        assert_eq!(covered, 36);
        assert_eq!(grid[0], 1);
        assert_eq!(grid[(6 * w + 6) as usize], 0);
    }

    /// `raster`'s masks over runs of 64 pixels, and `spans` expanded pixel
    /// by pixel, give what a test of every pixel of the rectangle gives:
    /// the same pixels in the same order with the same edge values,
    /// triangles small and large, thin, clockwise
    /// and not, over rectangles narrower and wider than a run (64, 65 and
    /// 200 columns, offset so that runs start mid-triangle). The scales
    /// put triangles either side of `LANE_EXTENT` (64 pixels: the `i32`
    /// lanes below, `i64` above), and counts both. Every other round the
    /// vertices are at pixel centres, so that edges run through centres
    /// and each edge index of each path has pixels where only its bias
    /// keeps them out (counted: 185 to 511 each; with random vertices
    /// there were none, and a bias added with the wrong sign to one edge
    /// of the `i32` lanes went unseen).
    #[test]
    fn masked_runs_are_the_per_pixel_test() {
        let (w, h) = (230u32, 120u32);
        let mut next = uniform(0x9e37_79b9_7f4a_7c15);
        let mut cases = 0;
        // Triangles per path: the `i32` lanes (narrow), `i64` (wide).
        let mut paths = [0; 2];
        // Pixels on an edge that is not top-left, per edge index and per
        // path: there `e == 0` and the bias alone keeps them out.
        let mut on_edge = [[0; 3]; 2];
        for _ in 0..600 {
            let scale = [3.0, 40.0, 63.0, 66.0, 120.0, 260.0][cases % 6];
            // Every other round of scales, the vertices at pixel centres,
            // so that edges run through centres.
            let centre = (cases / 6) % 2 == 1;
            let at = |v: f32| if centre { v.floor() + 0.5 } else { v };
            let (cx, cy) = (next(w as f32), next(h as f32));
            let v: Vec<(i64, i64)> = (0..3)
                .map(|_| {
                    (
                        snap(at(cx + next(scale) - scale / 2.0)),
                        snap(at(cy + next(scale) - scale / 2.0)),
                    )
                })
                .collect();
            let Some((t, _, _)) =
                ScreenTri::new([v[0].0, v[1].0, v[2].0], [v[0].1, v[1].1, v[2].1], w, h)
            else {
                continue;
            };
            cases += 1;
            let extent = |v: [i32; 3]| v.iter().max().unwrap() - v.iter().min().unwrap();
            let path = usize::from(i64::from(extent(t.x).max(extent(t.y))) >= LANE_EXTENT);
            paths[path] += 1;
            for (rx0, ry0, rx1, ry1) in [
                (0, 0, w - 1, h - 1),
                (37, 5, 100, 90),
                (3, 0, 67, 119),
                (64, 2, 127, 50),
            ] {
                let mut got = Vec::new();
                t.raster(rx0, ry0, rx1, ry1, |x, y, e| got.push((x, y, e)));
                let mut want = Vec::new();
                for y in t.y0.max(ry0)..=t.y1.min(ry1) {
                    for x in t.x0.max(rx0)..=t.x1.min(rx1) {
                        let e = t.edges_at(x, y);
                        if t.inside(e) {
                            want.push((x, y, e));
                        }
                        for k in 0..3 {
                            on_edge[path][k] += usize::from(e[k] == 0 && t.bias[k] < 0);
                        }
                    }
                }
                assert_eq!(got, want, "{t:?} over ({rx0}, {ry0})-({rx1}, {ry1})");
                // And `spans`, expanded pixel by pixel.
                let mut spans = Vec::new();
                let step = t.steps();
                t.spans(rx0, ry0, rx1, ry1, |x, y, len, e| {
                    assert!(len >= 1 && len as usize <= SPAN);
                    for d in 0..len {
                        let d64 = i64::from(d);
                        spans.push((x + d, y, std::array::from_fn(|k| e[k] + d64 * step[k])));
                    }
                });
                assert_eq!(
                    spans, want,
                    "spans of {t:?} over ({rx0}, {ry0})-({rx1}, {ry1})"
                );
            }
        }
        // Slivers: within `LANE_EXTENT` in one direction, thousands of
        // pixels long in the other (a vertex far off screen), so that
        // edge values at pixels on screen overflow `i32`: the `i32` lanes
        // must not take them.
        let mut overflowing = 0;
        for round in 0..80 {
            let (cx, cy) = (next(w as f32), next(h as f32));
            let far = 3000.0 + next(3000.0);
            let (dx, dy) = (next(40.0) - 20.0, next(40.0) - 20.0);
            let v = if round % 2 == 0 {
                [(cx, cy), (cx + dx, cy + 30.0), (cx + far, cy + dy)]
            } else {
                [(cx, cy), (cx + 30.0, cy + dy), (cx + dx, cy - far)]
            };
            let v = v.map(|(x, y)| (snap(x), snap(y)));
            let Some((t, _, _)) =
                ScreenTri::new([v[0].0, v[1].0, v[2].0], [v[0].1, v[1].1, v[2].1], w, h)
            else {
                continue;
            };
            let mut got = Vec::new();
            t.raster(0, 0, w - 1, h - 1, |x, y, e| got.push((x, y, e)));
            let mut want = Vec::new();
            for y in t.y0..=t.y1 {
                for x in t.x0..=t.x1 {
                    let e = t.edges_at(x, y);
                    if t.inside(e) {
                        want.push((x, y, e));
                        overflowing += usize::from(e.iter().any(|&e| i32::try_from(e).is_err()));
                    }
                }
            }
            assert_eq!(got, want, "sliver {t:?}");
        }
        assert!(
            overflowing > 1000,
            "{overflowing} covered pixels overflow i32"
        );
        assert!(cases > 400, "{cases} triangles");
        assert!(paths.iter().all(|&c| c > 150), "narrow, wide: {paths:?}");
        assert!(
            on_edge.iter().flatten().all(|&c| c > 20),
            "pixels on edges that are not top-left, narrow and wide: {on_edge:?}"
        );
    }

    /// `snap`'s rounding without a call is `round_ties_even`'s: every
    /// half-pixel step (the ties) and its neighbours one f32 step either
    /// side, near and at the switch to `round_ties_even` (2^22 in fixed
    /// point, 16,384 pixels), plus infinities and NaN's saturating casts.
    #[test]
    fn snap_rounds_halves_to_even_as_round_ties_even() {
        let reference = |v: f32| ((v - 0.5) * ONE as f32).round_ties_even() as i64 + ONE / 2;
        let mut checked = 0;
        let mut check = |v: f32| {
            assert_eq!(snap(v), reference(v), "{v:e}");
            checked += 1;
        };
        for i in -40_000i32..40_000 {
            // Ties in fixed point: (v - 0.5) * 256 = k + 1/2.
            let tie = (i as f32 + 0.5) / ONE as f32 + 0.5;
            for v in [tie, tie.next_up(), tie.next_down(), i as f32 * 0.37] {
                check(v);
            }
        }
        for k in [4_194_304.0f32, 8_388_608.0, 12_582_912.0, 16_777_216.0] {
            for sign in [1.0f32, -1.0] {
                let v = sign * k / ONE as f32 + 0.5;
                let mut x = v;
                for _ in 0..64 {
                    check(x);
                    check(2.0 * v - x);
                    x = x.next_up();
                }
            }
        }
        for v in [
            f32::INFINITY,
            f32::NEG_INFINITY,
            f32::NAN,
            f32::MAX,
            -f32::MAX,
            0.0,
            -0.0,
            0.5,
            -0.5,
        ] {
            check(v);
        }
        assert!(checked > 300_000);
    }

    #[test]
    fn zero_area_is_rejected() {
        assert!(ScreenTri::new([0, 256, 512], [0, 256, 512], 4, 4).is_none());
    }
}
