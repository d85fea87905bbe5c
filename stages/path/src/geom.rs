//! Small vector and quaternion helpers on plain arrays.
//!
//! The artifacts are plain `[f64; N]` data and the sampler must not allocate,
//! so the hot paths work on arrays directly; nalgebra is used only at the
//! edges (poses, eigenvectors). Quaternions are `(w, x, y, z)` (house rule 6).

pub use robodraw_mesh::mesh::{cross, dot, norm, normalize, sub};

/// `a + b`.
#[inline]
pub fn add(a: [f64; 3], b: [f64; 3]) -> [f64; 3] {
    [a[0] + b[0], a[1] + b[1], a[2] + b[2]]
}

/// `a * k`.
#[inline]
pub fn scale(a: [f64; 3], k: f64) -> [f64; 3] {
    [a[0] * k, a[1] * k, a[2] * k]
}

/// `a + b * k`.
#[inline]
pub fn add_scaled(a: [f64; 3], b: [f64; 3], k: f64) -> [f64; 3] {
    [a[0] + b[0] * k, a[1] + b[1] * k, a[2] + b[2] * k]
}

/// `a + (b - a) * t`.
#[inline]
pub fn lerp(a: [f64; 3], b: [f64; 3], t: f64) -> [f64; 3] {
    add_scaled(a, sub(b, a), t)
}

/// Distance between two points.
#[inline]
pub fn dist(a: [f64; 3], b: [f64; 3]) -> f64 {
    norm(sub(a, b))
}

/// Whether all components are finite.
#[inline]
pub fn finite3(a: [f64; 3]) -> bool {
    a.iter().all(|v| v.is_finite())
}

/// Dot product of two 4-vectors.
#[inline]
pub fn dot4(a: [f64; 4], b: [f64; 4]) -> f64 {
    a[0] * b[0] + a[1] * b[1] + a[2] * b[2] + a[3] * b[3]
}

/// Hamilton product `a ⊗ b` of quaternions `(w, x, y, z)`.
#[inline]
pub fn qmul(a: [f64; 4], b: [f64; 4]) -> [f64; 4] {
    [
        a[0] * b[0] - a[1] * b[1] - a[2] * b[2] - a[3] * b[3],
        a[0] * b[1] + a[1] * b[0] + a[2] * b[3] - a[3] * b[2],
        a[0] * b[2] - a[1] * b[3] + a[2] * b[0] + a[3] * b[1],
        a[0] * b[3] + a[1] * b[2] - a[2] * b[1] + a[3] * b[0],
    ]
}

/// Conjugate `q*`.
#[inline]
pub fn qconj(q: [f64; 4]) -> [f64; 4] {
    [q[0], -q[1], -q[2], -q[3]]
}

/// Rotate vector `v` by unit quaternion `q`.
#[inline]
pub fn qrotate(q: [f64; 4], v: [f64; 3]) -> [f64; 3] {
    let r = qmul(qmul(q, [0.0, v[0], v[1], v[2]]), qconj(q));
    [r[1], r[2], r[3]]
}

/// Angle between two unit quaternions as rotations, radians (0..π).
pub fn qangle(a: [f64; 4], b: [f64; 4]) -> f64 {
    2.0 * dot4(a, b).abs().min(1.0).acos()
}

/// Unit quaternion of the rotation matrix with columns `x, y, z` (a
/// right-handed orthonormal frame).
///
/// This is the map of eq. (3.34), computed in Shepperd's form: (3.34) takes
/// square roots of `1 + R11 - R22 - R33` etc. and fixes signs with (3.35);
/// that loses precision when the root is small, so here the largest of the
/// four candidates is taken as the pivot and the others follow from the
/// off-diagonal sums. The result is the same rotation; the overall sign is
/// fixed later by sign continuity.
pub fn quat_from_frame(x: [f64; 3], y: [f64; 3], z: [f64; 3]) -> [f64; 4] {
    let (m00, m11, m22) = (x[0], y[1], z[2]);
    let (m01, m02, m10, m12, m20, m21) = (y[0], z[0], x[1], z[1], x[2], y[2]);
    let tr = m00 + m11 + m22;
    let q = if tr >= m00.max(m11).max(m22) {
        let s = (1.0 + tr).sqrt() * 2.0;
        [s / 4.0, (m21 - m12) / s, (m02 - m20) / s, (m10 - m01) / s]
    } else if m00 >= m11 && m00 >= m22 {
        let s = (1.0 + m00 - m11 - m22).sqrt() * 2.0;
        [(m21 - m12) / s, s / 4.0, (m01 + m10) / s, (m02 + m20) / s]
    } else if m11 >= m22 {
        let s = (1.0 + m11 - m00 - m22).sqrt() * 2.0;
        [(m02 - m20) / s, (m01 + m10) / s, s / 4.0, (m12 + m21) / s]
    } else {
        let s = (1.0 + m22 - m00 - m11).sqrt() * 2.0;
        [(m10 - m01) / s, (m02 + m20) / s, (m12 + m21) / s, s / 4.0]
    };
    let n = dot4(q, q).sqrt();
    [q[0] / n, q[1] / n, q[2] / n, q[3] / n]
}

/// The rotation matrix columns `(x, y, z)` of unit quaternion `q`.
pub fn frame_from_quat(q: [f64; 4]) -> [[f64; 3]; 3] {
    [
        qrotate(q, [1.0, 0.0, 0.0]),
        qrotate(q, [0.0, 1.0, 0.0]),
        qrotate(q, [0.0, 0.0, 1.0]),
    ]
}

/// Parallel transport of the unit vector `x` (perpendicular to unit `za`) to
/// the plane perpendicular to unit `zb`: rotate it by the smallest rotation
/// that takes `za` to `zb` (Rodrigues). This is what keeps the rotation about
/// the pen axis free of twist and flips. When `za` and `zb` are opposite the
/// smallest rotation is not unique; then the rotation about `x` itself is
/// used, which keeps `x`.
pub fn transport(x: [f64; 3], za: [f64; 3], zb: [f64; 3]) -> [f64; 3] {
    let k = cross(za, zb);
    let s = norm(k);
    let c = dot(za, zb);
    let rotated = if s < 1e-12 {
        x
    } else {
        let k = scale(k, 1.0 / s);
        let kx = cross(k, x);
        let kd = dot(k, x);
        add(add(scale(x, c), scale(kx, s)), scale(k, kd * (1.0 - c)))
    };
    // Remove the rounding drift out of the plane, keep unit length.
    normalize(add_scaled(rotated, zb, -dot(rotated, zb)))
}

/// A unit vector perpendicular to unit `z`, close to the first of the object
/// axes x, y that is not nearly parallel to `z`. The seed of the tool x axis.
pub fn reference_perpendicular(z: [f64; 3]) -> [f64; 3] {
    for axis in [[1.0, 0.0, 0.0], [0.0, 1.0, 0.0]] {
        let p = add_scaled(axis, z, -dot(axis, z));
        if norm(p) > 0.3 {
            return normalize(p);
        }
    }
    normalize(add_scaled([0.0, 0.0, 1.0], z, -z[2]))
}

/// Spherical linear interpolation between unit vectors `a` and `b`. When they
/// are (nearly) opposite, the great circle through `via` (a unit vector not
/// parallel to `a`) is used.
pub fn slerp_dir(a: [f64; 3], b: [f64; 3], t: f64, via: [f64; 3]) -> [f64; 3] {
    let c = dot(a, b).clamp(-1.0, 1.0);
    let theta = c.acos();
    if theta < 1e-9 {
        return normalize(lerp(a, b, t));
    }
    // Unit vector in the plane of the great circle, perpendicular to a.
    let perp = if theta > std::f64::consts::PI - 1e-6 {
        normalize(add_scaled(via, a, -dot(via, a)))
    } else {
        normalize(add_scaled(b, a, -c))
    };
    let angle = theta * t;
    normalize(add(scale(a, angle.cos()), scale(perp, angle.sin())))
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn frame_quaternion_round_trip() {
        let q0 = [0.3_f64, -0.5, 0.7, 0.1];
        let n = dot4(q0, q0).sqrt();
        let q = [q0[0] / n, q0[1] / n, q0[2] / n, q0[3] / n];
        let [x, y, z] = frame_from_quat(q);
        let back = quat_from_frame(x, y, z);
        assert!(dot4(q, back).abs() > 1.0 - 1e-12, "{q:?} vs {back:?}");
    }

    #[test]
    fn transport_is_the_minimal_rotation() {
        let za = [0.0, 0.0, 1.0];
        let zb = normalize([0.0, 1.0, 1.0]);
        // x is perpendicular to the rotation plane, so it is unchanged.
        let x = transport([1.0, 0.0, 0.0], za, zb);
        assert!(dist(x, [1.0, 0.0, 0.0]) < 1e-12);
        // y rotates with z.
        let y = transport([0.0, 1.0, 0.0], za, zb);
        assert!(dist(y, normalize([0.0, 1.0, -1.0])) < 1e-12);
    }

    #[test]
    fn slerp_of_opposite_directions_goes_through_via() {
        let mid = slerp_dir([0.0, 0.0, 1.0], [0.0, 0.0, -1.0], 0.5, [1.0, 0.0, 0.0]);
        assert!(dist(mid, [1.0, 0.0, 0.0]) < 1e-9);
    }
}
