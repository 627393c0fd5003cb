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

use glam::{DVec2, Vec2, Vec3};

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

    #[test]
    fn cancelling_normals_fall_back_to_face() {
        let face = Vec3::Z;
        let n = phong_normal(Vec3::new(0.5, 0.5, 0.0), Vec3::X, -Vec3::X, Vec3::Z, face);
        assert_eq!(n, face);
        let n = phong_normal(Vec3::splat(1.0 / 3.0), -Vec3::Z, -Vec3::Z, -Vec3::Z, face);
        assert_eq!(n, face);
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
