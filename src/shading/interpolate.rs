//! Attribute interpolation: barycentric weights, perspective correction, and
//! the normal used by each shading mode.
//!
//! Mirrored in `gpu/shaders/interpolate.wgsl`.
//!
//! * Flat: the face normal, one illumination per primitive (at its centroid).
//! * Gouraud: vertex normals (area-weighted averages of face normals, see
//!   `scene::vertex_normals`), illumination per vertex, the results
//!   interpolated with *screen-space* (affine) weights: the scanline
//!   formula's result, `@interpolate(linear)` in WGSL.
//! * Phong: vertex normals interpolated with perspective-correct weights and
//!   renormalised; illumination per fragment.
//!
//! [`uv_derivatives`] gives the screen derivatives of the texture coordinate
//! that pick a texture's mip level, analytically per pixel.

use glam::{DVec2, Vec2, Vec3, Vec4};

/// Barycentric weights of `p` in the 2D triangle `(a, b, c)`, computed in
/// f64. `None` for a degenerate triangle.
pub fn barycentric(p: Vec2, a: Vec2, b: Vec2, c: Vec2) -> Option<Vec3> {
    let (p, a, b, c) = (p.as_dvec2(), a.as_dvec2(), b.as_dvec2(), c.as_dvec2());
    let cross = |u: DVec2, v: DVec2| u.x * v.y - u.y * v.x;
    let area = cross(b - a, c - a);
    if area == 0.0 || !area.is_finite() {
        return None;
    }
    let w1 = cross(p - a, c - a) / area;
    let w2 = cross(b - a, p - a) / area;
    Some(Vec3::new((1.0 - w1 - w2) as f32, w1 as f32, w2 as f32))
}

/// Perspective-correct weights from screen-space weights `s` and the
/// vertices' `1/w`: `(s_i / w_i) / sum_j (s_j / w_j)`.
#[inline]
pub fn perspective_correct(s: Vec3, inv_w: Vec3) -> Vec3 {
    let q = s * inv_w;
    let sum = q.x + q.y + q.z;
    if sum > 0.0 && sum.is_finite() {
        q / sum
    } else {
        s
    }
}

/// Screen derivatives of the texture coordinate at a pixel, per pixel step
/// along x (right) and y (down).
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct UvDerivatives {
    /// `d(uv)/dx`.
    pub dx: Vec2,
    /// `d(uv)/dy`.
    pub dy: Vec2,
}

/// The derivatives of the perspective-correct texture coordinate of the
/// triangle with clip-space vertices `clip` and coordinates `uv` at the
/// framebuffer position `pixel` (pixels, y down, centres at +0.5) of a
/// viewport of `size` pixels.
///
/// 2D homogeneous rasterization (Olano and Greer 1997): with `v_i` the
/// vertices' `(x, y, w)`, the perspective-correct barycentrics at NDC point
/// `(X, Y)` are proportional to `q_i = (v_j x v_k) . (X, Y, 1)`, so
/// `uv = N / S` with `N = sum uv_i q_i`, `S = sum q_i`, both linear in
/// `(X, Y)`, and `d(uv)/dX = (dN/dX - uv dS/dX) / S`. It depends on the
/// original triangle alone (clipping does not change the plane) and on
/// nothing from neighbouring pixels, so the GPU computes the same from the
/// same inputs (not WGSL's `dpdx`, a 2x2 quad's difference).
pub fn uv_derivatives(clip: [Vec4; 3], uv: [Vec2; 3], pixel: Vec2, size: Vec2) -> UvDerivatives {
    let [v0, v1, v2] = clip.map(|c| Vec3::new(c.x, c.y, c.w));
    let (r0, r1, r2) = (v1.cross(v2), v2.cross(v0), v0.cross(v1));
    let ndc = Vec3::new(
        2.0 * pixel.x / size.x - 1.0,
        1.0 - 2.0 * pixel.y / size.y,
        1.0,
    );
    let q = Vec3::new(r0.dot(ndc), r1.dot(ndc), r2.dot(ndc));
    let s = q.x + q.y + q.z;
    let t = (uv[0] * q.x + uv[1] * q.y + uv[2] * q.z) / s;
    let (sx, sy) = (r0.x + r1.x + r2.x, r0.y + r1.y + r2.y);
    let nx = uv[0] * r0.x + uv[1] * r1.x + uv[2] * r2.x;
    let ny = uv[0] * r0.y + uv[1] * r1.y + uv[2] * r2.y;
    UvDerivatives {
        dx: (nx - t * sx) / s * (2.0 / size.x),
        dy: (ny - t * sy) / s * (-2.0 / size.y),
    }
}

/// Interpolates three values with weights `w`.
#[inline]
pub fn lerp3<T>(w: Vec3, a: T, b: T, c: T) -> T
where
    T: std::ops::Mul<f32, Output = T> + std::ops::Add<Output = T>,
{
    a * w.x + b * w.y + c * w.z
}

/// Shortest interpolated normal that is still renormalised; below it the
/// vertex normals cancel and the face normal is used.
pub const MIN_NORMAL_LENGTH: f32 = 1e-4;

/// Phong's normal: the interpolated vertex normal, renormalised. When the
/// vertex normals cancel (length below [`MIN_NORMAL_LENGTH`]) or the result
/// points away from the face (`n . face < 0`: the vertex normals do not
/// represent this side of the surface), the face normal is returned instead.
#[inline]
#[allow(clippy::neg_cmp_op_on_partial_ord)] // a NaN length must take the face normal
pub fn phong_normal(w: Vec3, n0: Vec3, n1: Vec3, n2: Vec3, face: Vec3) -> Vec3 {
    let n = lerp3(w, n0, n1, n2);
    let len = n.length();
    if !(len >= MIN_NORMAL_LENGTH) || n.dot(face) < 0.0 {
        face
    } else {
        n / len
    }
}

/// A unit vector orthogonal to the unit `n` (Duff et al. 2017 branchless
/// basis), for generated tangent frames.
#[inline]
pub fn orthonormal_tangent(n: Vec3) -> Vec3 {
    let sign = 1f32.copysign(n.z);
    let a = -1.0 / (sign + n.z);
    let b = n.x * n.y * a;
    Vec3::new(1.0 + sign * n.x * n.x * a, sign * b, -sign * n.x)
}

/// Tangent frame at a fragment: the interpolated tangent made orthogonal to
/// `n` (Gram-Schmidt), or a generated one when it degenerates; the bitangent
/// is `sign * n x t`.
#[inline]
pub fn tangent_frame(n: Vec3, t: Vec3, sign: f32) -> (Vec3, Vec3) {
    let t = (t - n * n.dot(t))
        .try_normalize()
        .unwrap_or_else(|| orthonormal_tangent(n));
    let s = if sign < 0.0 { -1.0 } else { 1.0 };
    (t, n.cross(t) * s)
}

#[cfg(test)]
mod tests {
    use super::*;
    use proptest::prelude::*;

    fn pt() -> impl Strategy<Value = Vec2> {
        (-100.0f32..100.0, -100.0f32..100.0).prop_map(|(x, y)| Vec2::new(x, y))
    }

    proptest! {
        #[test]
        fn lagrange_partition_reproduction(a in pt(), b in pt(), c in pt(), u in 0.0f32..1.0, v in 0.0f32..1.0) {
            let area = (b - a).perp_dot(c - a);
            prop_assume!(area.abs() > 1.0);
            // Lagrange: weight 1 at its own vertex, 0 at the others.
            for (i, q) in [a, b, c].into_iter().enumerate() {
                let w = barycentric(q, a, b, c).unwrap();
                for j in 0..3 {
                    let expect = if i == j { 1.0 } else { 0.0 };
                    // f64 arithmetic rounded to f32: within a few ulps of 1.
                    prop_assert!((w[j] - expect).abs() < 1e-5, "{w}");
                }
            }
            let p = a + (b - a) * u + (c - a) * v;
            let w = barycentric(p, a, b, c).unwrap();
            // Partition of unity.
            prop_assert!((w.x + w.y + w.z - 1.0).abs() < 1e-5);
            // Reproduction of the point: |p| <= ~300, f32 weights: 1e-5 relative.
            let q = a * w.x + b * w.y + c * w.z;
            prop_assert!((q - p).length() < 1e-2, "{p} {q}");
        }

        #[test]
        fn perspective_weights_sum_to_one(s0 in 0.0f32..1.0, s1 in 0.0f32..1.0, w in proptest::array::uniform3(0.01f32..100.0)) {
            prop_assume!(s0 + s1 <= 1.0);
            let s = Vec3::new(s0, s1, 1.0 - s0 - s1);
            let p = perspective_correct(s, Vec3::from(w).recip());
            prop_assert!((p.x + p.y + p.z - 1.0).abs() < 1e-5);
            prop_assert!(p.min_element() >= 0.0);
        }
    }

    /// The perspective-correct uv at a framebuffer position, by projecting
    /// the vertices and interpolating with `barycentric` and
    /// `perspective_correct` (the CPU rasterizer's way), in f64 where it can.
    fn uv_at(clip: [Vec4; 3], uv: [Vec2; 3], p: glam::DVec2, size: Vec2) -> glam::DVec2 {
        let screen = clip.map(|c| {
            let (x, y) = (c.x as f64 / c.w as f64, c.y as f64 / c.w as f64);
            glam::DVec2::new(
                (x + 1.0) * 0.5 * size.x as f64,
                (1.0 - y) * 0.5 * size.y as f64,
            )
        });
        let cross = |u: glam::DVec2, v: glam::DVec2| u.x * v.y - u.y * v.x;
        let [a, b, c] = screen;
        let area = cross(b - a, c - a);
        let s = [
            cross(c - b, p - b),
            cross(a - c, p - c),
            cross(b - a, p - a),
        ]
        .map(|e| e / area);
        let q: Vec<f64> = (0..3).map(|i| s[i] / clip[i].w as f64).collect();
        let sum: f64 = q.iter().sum();
        (0..3).fold(glam::DVec2::ZERO, |acc, i| {
            acc + uv[i].as_dvec2() * (q[i] / sum)
        })
    }

    /// A degenerate triangle has no barycentric weights: collinear
    /// vertices (zero area) and a vertex at infinity (an area that is not
    /// finite) both give `None`; a proper one gives weights summing to 1
    /// that rebuild `p`.
    /// Where the perspective weights' normaliser `sum(s_i / w_i)` is not a
    /// positive finite number (every `1/w` zero, a negative sum, an
    /// overflow to infinity) the screen weights are returned as they are;
    /// otherwise the weights are `(s_i / w_i) / sum`.
    #[test]
    fn perspective_correct_falls_back_to_screen_weights() {
        let half = Vec3::new(0.5, 0.5, 0.0);
        for (s, inv_w) in [
            (half, Vec3::ZERO),
            (half, Vec3::new(-1.0, 0.5, 1.0)),
            (Vec3::new(1.0, 1.0, 0.0), Vec3::new(f32::MAX, f32::MAX, 1.0)),
        ] {
            assert_eq!(perspective_correct(s, inv_w), s, "1/w = {inv_w}");
        }
        let p = perspective_correct(Vec3::new(0.25, 0.25, 0.5), Vec3::new(1.0, 0.5, 0.25));
        assert!((p - Vec3::new(0.5, 0.25, 0.25)).length() < 1e-6, "{p}");
    }

    #[test]
    fn barycentric_refuses_degenerate_triangles() {
        let (a, b) = (Vec2::ZERO, Vec2::new(2.0, 1.0));
        assert_eq!(barycentric(Vec2::ONE, a, b, Vec2::new(4.0, 2.0)), None);
        let far = Vec2::new(f32::INFINITY, 1.0);
        assert_eq!(barycentric(Vec2::ONE, a, b, far), None);
        let c = Vec2::new(0.5, 3.0);
        let w = barycentric(Vec2::ONE, a, b, c).unwrap();
        assert!((w.x + w.y + w.z - 1.0).abs() < 1e-6);
        assert!((a * w.x + b * w.y + c * w.z - Vec2::ONE).length() < 1e-6);
    }

    #[test]
    fn uv_derivatives_match_finite_differences_under_perspective() {
        // A triangle receding from the camera (w from 1 to 6).
        let clip = [
            Vec4::new(-0.9, -0.8, 0.5, 1.0),
            Vec4::new(3.0, -1.0, 5.0, 6.0),
            Vec4::new(0.5, 2.5, 2.0, 3.0),
        ];
        // No coordinate 0 (a zero uv_0 hid `uv_0 q_0` turned `uv_0 / q_0`,
        // found by cargo-mutants).
        let uv = [
            Vec2::new(0.5, -0.25),
            Vec2::new(4.0, 1.0),
            Vec2::new(-1.0, 3.0),
        ];
        let size = Vec2::new(200.0, 120.0);
        for p in [
            Vec2::new(40.5, 80.5),
            Vec2::new(100.5, 60.5),
            Vec2::new(150.5, 40.5),
        ] {
            let d = uv_derivatives(clip, uv, p, size);
            let (pd, h) = (p.as_dvec2(), 1e-3);
            let ddx = (uv_at(clip, uv, pd + glam::DVec2::X * h, size)
                - uv_at(clip, uv, pd - glam::DVec2::X * h, size))
                / (2.0 * h);
            let ddy = (uv_at(clip, uv, pd + glam::DVec2::Y * h, size)
                - uv_at(clip, uv, pd - glam::DVec2::Y * h, size))
                / (2.0 * h);
            // f32 cross products of O(1..10) coordinates: ~1e-6 relative;
            // the central difference's own error is O(h^2).
            let close =
                |a: Vec2, b: glam::DVec2| (a.as_dvec2() - b).length() <= 1e-4 * (1.0 + b.length());
            assert!(close(d.dx, ddx), "{p}: {} vs {ddx}", d.dx);
            assert!(close(d.dy, ddy), "{p}: {} vs {ddy}", d.dy);
        }
    }

    #[test]
    fn cancelling_normals_fall_back_to_face() {
        let face = Vec3::Z;
        let n = phong_normal(Vec3::new(0.5, 0.5, 0.0), Vec3::X, -Vec3::X, Vec3::Z, face);
        assert_eq!(n, face);
        let n = phong_normal(Vec3::splat(1.0 / 3.0), -Vec3::Z, -Vec3::Z, -Vec3::Z, face);
        assert_eq!(n, face);
    }

    #[test]
    fn phong_normal_is_the_weighted_sum_renormalised() {
        // Weights in vertex order, each on its own axis: the sum is
        // (0.2, 0.3, 0.5), returned at unit length.
        let w = Vec3::new(0.2, 0.3, 0.5);
        let n = phong_normal(w, Vec3::X, Vec3::Y, Vec3::Z, Vec3::Z);
        let want = w / w.length();
        assert!((n - want).abs().max_element() <= 1e-7, "{n} vs {want}");
        // Perpendicular to the face is not "away" from it: kept.
        let n = phong_normal(Vec3::new(0.5, 0.5, 0.0), Vec3::X, Vec3::Y, Vec3::Z, Vec3::Z);
        assert!(
            (n - Vec3::new(1.0, 1.0, 0.0).normalize()).length() <= 1e-7,
            "{n}"
        );
        // Just above the shortest length kept (1e-4), renormalised.
        let tiny = Vec3::new(0.0, 0.0, 2e-4);
        let n = phong_normal(Vec3::new(1.0, 0.0, 0.0), tiny, Vec3::X, Vec3::X, Vec3::Y);
        assert_eq!(n, Vec3::Z);
    }

    #[test]
    fn tangent_frame_is_gram_schmidt_with_the_bitangent_sign() {
        let n = Vec3::Z;
        // A tangent leaning out of the surface loses its normal part.
        let (t, b) = tangent_frame(n, Vec3::new(2.0, 0.0, 5.0), 1.0);
        assert!((t - Vec3::X).length() <= 1e-7, "{t}");
        assert!((b - Vec3::Y).length() <= 1e-7, "{b}");
        let (t2, b2) = tangent_frame(n, Vec3::new(2.0, 0.0, 5.0), -1.0);
        assert_eq!(t2, t);
        assert!((b2 + Vec3::Y).length() <= 1e-7, "{b2}");
        // The sign's magnitude does not scale the bitangent.
        let (_, b3) = tangent_frame(n, Vec3::X, -0.25);
        assert!((b3 + Vec3::Y).length() <= 1e-7, "{b3}");
        // A tangent along the normal (or none) degenerates: the generated one.
        for bad in [Vec3::Z * 3.0, Vec3::ZERO] {
            let (t, b) = tangent_frame(n, bad, 1.0);
            assert_eq!(t, orthonormal_tangent(n), "{bad}");
            assert!((b - n.cross(t)).length() <= 1e-7, "{bad}: {b}");
        }
    }

    #[test]
    fn generated_tangent_is_orthonormal() {
        for n in [
            Vec3::Z,
            -Vec3::Z,
            Vec3::X,
            Vec3::new(1.0, 2.0, -3.0).normalize(),
        ] {
            let t = orthonormal_tangent(n);
            assert!(t.dot(n).abs() < 1e-6 && (t.length() - 1.0).abs() < 1e-6);
        }
    }
}
