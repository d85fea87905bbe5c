//! Rigid transforms and spatial inertias: the small fixed-size algebra every
//! algorithm of the runtime is written in.
//!
//! Design: a [`Transform`] is the homogeneous transformation `T_a_b` of the
//! thesis (2.1), stored as a rotation matrix and a translation vector (no
//! quaternions in hot loops: composing matrices is cheaper than converting).
//! Every joint of the canonical chain rotates about the local z axis, so the
//! only joint-dependent operation is [`Transform::mul_rot_z`], which touches
//! two columns.
//!
//! A [`SpatialInertia`] is the Featherstone 6×6 rigid-body inertia kept as its
//! ten parameters: mass `m`, first moment `h = m c` and the rotational inertia
//! `I_o` about the frame origin. Spatial vectors are pairs of `Vector3`
//! (angular part first, as in Featherstone's *Rigid Body Dynamics
//! Algorithms*); the thesis's Jacobians (2.25) put the linear part first, and
//! the conversion happens only where a Jacobian is assembled.

use nalgebra::{Matrix3, Quaternion, UnitQuaternion, Vector3};

/// A rigid transform `T_a_b` = (R, p): maps coordinates in frame b to frame a,
/// `x_a = R x_b + p` (thesis eq. 2.1).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Transform {
    /// Rotation `R_a_b` (columns: the axes of b in a).
    pub rotation: Matrix3<f64>,
    /// Origin of b in a.
    pub translation: Vector3<f64>,
}

impl Default for Transform {
    fn default() -> Self {
        Self::IDENTITY
    }
}

impl Transform {
    /// The identity transform.
    pub const IDENTITY: Transform = Transform {
        rotation: Matrix3::new(1.0, 0.0, 0.0, 0.0, 1.0, 0.0, 0.0, 0.0, 1.0),
        translation: Vector3::new(0.0, 0.0, 0.0),
    };

    /// Builds a transform from its rotation and translation.
    pub fn new(rotation: Matrix3<f64>, translation: Vector3<f64>) -> Self {
        Self {
            rotation,
            translation,
        }
    }

    /// A pure translation.
    pub fn from_translation(translation: Vector3<f64>) -> Self {
        Self {
            rotation: Matrix3::identity(),
            translation,
        }
    }

    /// A pure rotation.
    pub fn from_rotation(rotation: Matrix3<f64>) -> Self {
        Self {
            rotation,
            translation: Vector3::zeros(),
        }
    }

    /// URDF `<origin xyz rpy>`: `R = Rz(yaw) Ry(pitch) Rx(roll)`.
    pub fn from_xyz_rpy(xyz: [f64; 3], rpy: [f64; 3]) -> Self {
        let r = rot_z(rpy[2]) * rot_y(rpy[1]) * rot_x(rpy[0]);
        Self::new(r, Vector3::from(xyz))
    }

    /// A translation and a unit quaternion (w, x, y, z); the quaternion is
    /// normalised here, so any non-zero quaternion is accepted.
    pub fn from_translation_quaternion(translation: Vector3<f64>, wxyz: [f64; 4]) -> Self {
        let q =
            UnitQuaternion::from_quaternion(Quaternion::new(wxyz[0], wxyz[1], wxyz[2], wxyz[3]));
        Self::new(q.to_rotation_matrix().into_inner(), translation)
    }

    /// The rotation as a unit quaternion (w, x, y, z) with w ≥ 0.
    pub fn quaternion_wxyz(&self) -> [f64; 4] {
        let q = UnitQuaternion::from_matrix(&self.rotation);
        let s = if q.w < 0.0 { -1.0 } else { 1.0 };
        [s * q.w, s * q.i, s * q.j, s * q.k]
    }

    /// Composition `self · other` (`T_a_b · T_b_c = T_a_c`).
    #[inline(always)]
    pub fn compose(&self, other: &Transform) -> Transform {
        Transform {
            rotation: self.rotation * other.rotation,
            translation: self.rotation * other.translation + self.translation,
        }
    }

    /// `self · Rz(θ)` given `cos θ`, `sin θ`: the joint rotation of the
    /// canonical chain. Only the first two columns change.
    #[inline(always)]
    pub fn mul_rot_z(&self, c: f64, s: f64) -> Transform {
        let c0 = self.rotation.column(0).into_owned();
        let c1 = self.rotation.column(1).into_owned();
        let c2 = self.rotation.column(2).into_owned();
        Transform {
            rotation: Matrix3::from_columns(&[c0 * c + c1 * s, c1 * c - c0 * s, c2]),
            translation: self.translation,
        }
    }

    /// The inverse transform `T_b_a`.
    pub fn inverse(&self) -> Transform {
        let rt = self.rotation.transpose();
        Transform {
            rotation: rt,
            translation: -(rt * self.translation),
        }
    }

    /// Maps a point of frame b into frame a.
    #[inline(always)]
    pub fn transform_point(&self, p: &Vector3<f64>) -> Vector3<f64> {
        self.rotation * p + self.translation
    }

    /// Largest position and rotation difference to `other`: (metres, radians).
    pub fn distance(&self, other: &Transform) -> (f64, f64) {
        let dp = (self.translation - other.translation).norm();
        (
            dp,
            rotation_angle(&(self.rotation.transpose() * other.rotation)),
        )
    }
}

/// Angle of a rotation matrix, accurate near 0 and π (from the skew part and
/// the trace together).
pub fn rotation_angle(r: &Matrix3<f64>) -> f64 {
    let s = Vector3::new(
        r[(2, 1)] - r[(1, 2)],
        r[(0, 2)] - r[(2, 0)],
        r[(1, 0)] - r[(0, 1)],
    )
    .norm();
    let c = r.trace() - 1.0;
    s.atan2(c)
}

/// Rotation about x.
pub fn rot_x(a: f64) -> Matrix3<f64> {
    let (s, c) = a.sin_cos();
    Matrix3::new(1.0, 0.0, 0.0, 0.0, c, -s, 0.0, s, c)
}

/// Rotation about y.
pub fn rot_y(a: f64) -> Matrix3<f64> {
    let (s, c) = a.sin_cos();
    Matrix3::new(c, 0.0, s, 0.0, 1.0, 0.0, -s, 0.0, c)
}

/// Rotation about z.
pub fn rot_z(a: f64) -> Matrix3<f64> {
    let (s, c) = a.sin_cos();
    Matrix3::new(c, -s, 0.0, s, c, 0.0, 0.0, 0.0, 1.0)
}

/// The skew-symmetric matrix `S(ω)` of eq. (2.26): `S(a) b = a × b`.
pub fn skew(a: &Vector3<f64>) -> Matrix3<f64> {
    Matrix3::new(0.0, -a.z, a.y, a.z, 0.0, -a.x, -a.y, a.x, 0.0)
}

/// A rotation taking `e_z` onto the unit vector `axis` (used once, at load
/// time, to bring a URDF joint axis onto the local z of its canonical frame).
pub fn rotation_z_to(axis: &Vector3<f64>) -> Matrix3<f64> {
    let z = Vector3::z();
    let a = axis.normalize();
    let c = z.dot(&a);
    if c > 1.0 - 1e-15 {
        return Matrix3::identity();
    }
    if c < -1.0 + 1e-15 {
        return rot_x(std::f64::consts::PI);
    }
    let k = z.cross(&a);
    let s = k.norm();
    let kx = skew(&(k / s));
    Matrix3::identity() + kx * s + kx * kx * (1.0 - c)
}

/// Spatial rigid-body inertia by its ten parameters, about the origin of the
/// frame it is expressed in.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct SpatialInertia {
    /// Mass m (kg).
    pub mass: f64,
    /// First moment of mass `h = m c` (kg m), c the centre of mass.
    pub h: Vector3<f64>,
    /// Rotational inertia about the frame origin (kg m²).
    pub inertia: Matrix3<f64>,
}

impl SpatialInertia {
    /// No mass.
    pub const ZERO: SpatialInertia = SpatialInertia {
        mass: 0.0,
        h: Vector3::new(0.0, 0.0, 0.0),
        inertia: Matrix3::new(0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0),
    };

    /// From mass, centre of mass and the inertia about the centre of mass
    /// (parallel-axis theorem: `I_o = I_c − m S(c)²`).
    pub fn from_com(mass: f64, com: Vector3<f64>, inertia_com: Matrix3<f64>) -> Self {
        let sc = skew(&com);
        Self {
            mass,
            h: com * mass,
            inertia: inertia_com - sc * sc * mass,
        }
    }

    /// A point mass at `p`.
    pub fn point_mass(mass: f64, p: Vector3<f64>) -> Self {
        Self::from_com(mass, p, Matrix3::zeros())
    }

    /// Centre of mass (the origin when massless).
    pub fn com(&self) -> Vector3<f64> {
        if self.mass > 0.0 {
            self.h / self.mass
        } else {
            Vector3::zeros()
        }
    }

    /// Inertia about the centre of mass.
    pub fn inertia_about_com(&self) -> Matrix3<f64> {
        let sc = skew(&self.com());
        self.inertia + sc * sc * self.mass
    }

    /// Sum of two inertias in the same frame.
    #[inline(always)]
    pub fn add(&self, o: &SpatialInertia) -> SpatialInertia {
        SpatialInertia {
            mass: self.mass + o.mass,
            h: self.h + o.h,
            inertia: self.inertia + o.inertia,
        }
    }

    /// This inertia (given in frame b) expressed in frame a, for `x = T_a_b`:
    /// `h_a = R h + m p`,
    /// `I_a = R I Rᵀ − (p h'ᵀ + h' pᵀ) + 2 (h'·p) 1 + m (|p|² 1 − p pᵀ)` with `h' = R h`.
    #[inline(always)]
    pub fn transformed(&self, x: &Transform) -> SpatialInertia {
        let hr = x.rotation * self.h;
        let rir = x.rotation * self.inertia * x.rotation.transpose();
        shift_inertia(self.mass, &hr, &rir, &x.translation)
    }

    /// Momentum `I v` of the spatial velocity `(ω, v)`:
    /// `(I_o ω + h × v, m v − h × ω)`.
    #[inline(always)]
    pub fn mul_motion(&self, w: &Vector3<f64>, v: &Vector3<f64>) -> (Vector3<f64>, Vector3<f64>) {
        (
            self.inertia * w + self.h.cross(v),
            v * self.mass - self.h.cross(w),
        )
    }
}

/// Spatial force `(n, f)` given in frame b, expressed in frame a (`x = T_a_b`):
/// `(R n + p × R f, R f)`.
#[inline(always)]
pub fn force_to_parent(
    x: &Transform,
    n: &Vector3<f64>,
    f: &Vector3<f64>,
) -> (Vector3<f64>, Vector3<f64>) {
    let rf = x.rotation * f;
    (x.rotation * n + x.translation.cross(&rf), rf)
}

/// Spatial motion `(ω, v)` given in frame a, expressed in frame b (`x = T_a_b`):
/// `(Rᵀ ω, Rᵀ (v + ω × p))`.
#[inline(always)]
pub fn motion_to_child(
    x: &Transform,
    w: &Vector3<f64>,
    v: &Vector3<f64>,
) -> (Vector3<f64>, Vector3<f64>) {
    let rt = x.rotation.transpose();
    (rt * w, rt * (v + w.cross(&x.translation)))
}

/// The fixed rotation `R_f` of a joint placement, stored as a signed
/// permutation when it is one (every iiwa joint: URDF rpy in multiples of
/// π/2), so that applying it costs no multiplications.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum FixedRotation {
    /// `R[r][index[r]] = sign[r]`, all other entries 0.
    Permutation {
        /// Column of the non-zero entry of each row.
        index: [usize; 3],
        /// Row of the non-zero entry of each column (the inverse permutation).
        inverse: [usize; 3],
        /// The non-zero entry of each row (±1).
        sign: [f64; 3],
    },
    /// Any other rotation.
    General(Matrix3<f64>),
}

impl FixedRotation {
    /// Classifies a rotation matrix.
    pub fn new(r: &Matrix3<f64>) -> Self {
        let mut index = [0usize; 3];
        let mut inverse = [0usize; 3];
        let mut sign = [0.0; 3];
        for row in 0..3 {
            let mut found = None;
            for col in 0..3 {
                let v = r[(row, col)];
                if (v.abs() - 1.0).abs() < 1e-12 {
                    found = Some((col, v.signum()));
                } else if v.abs() > 1e-12 {
                    return FixedRotation::General(*r);
                }
            }
            match found {
                Some((col, s)) => {
                    index[row] = col;
                    inverse[col] = row;
                    sign[row] = s;
                }
                None => return FixedRotation::General(*r),
            }
        }
        FixedRotation::Permutation {
            index,
            inverse,
            sign,
        }
    }

    /// `R v`.
    #[inline(always)]
    pub fn apply(&self, v: &Vector3<f64>) -> Vector3<f64> {
        match self {
            FixedRotation::Permutation { index, sign, .. } => Vector3::new(
                sign[0] * v[index[0]],
                sign[1] * v[index[1]],
                sign[2] * v[index[2]],
            ),
            FixedRotation::General(r) => r * v,
        }
    }

    /// `Rᵀ v`.
    #[inline(always)]
    pub fn apply_transpose(&self, v: &Vector3<f64>) -> Vector3<f64> {
        match self {
            FixedRotation::Permutation { inverse, sign, .. } => Vector3::new(
                sign[inverse[0]] * v[inverse[0]],
                sign[inverse[1]] * v[inverse[1]],
                sign[inverse[2]] * v[inverse[2]],
            ),
            FixedRotation::General(r) => r.tr_mul(v),
        }
    }

    /// `R A Rᵀ` for any 3×3 `A`.
    #[inline(always)]
    pub fn conjugate(&self, a: &Matrix3<f64>) -> Matrix3<f64> {
        match self {
            FixedRotation::Permutation { index, sign, .. } => {
                let e = |r: usize, c: usize| {
                    let v = a[(index[r], index[c])];
                    if sign[r] == sign[c] { v } else { -v }
                };
                Matrix3::new(
                    e(0, 0),
                    e(0, 1),
                    e(0, 2),
                    e(1, 0),
                    e(1, 1),
                    e(1, 2),
                    e(2, 0),
                    e(2, 1),
                    e(2, 2),
                )
            }
            FixedRotation::General(r) => r * a * r.transpose(),
        }
    }

    /// `W R` for a rotation `W`.
    #[inline(always)]
    pub fn right_mul(&self, w: &Matrix3<f64>) -> Matrix3<f64> {
        match self {
            FixedRotation::Permutation { inverse, sign, .. } => {
                let col = |c: usize| w.column(inverse[c]) * sign[inverse[c]];
                Matrix3::from_columns(&[col(0), col(1), col(2)])
            }
            FixedRotation::General(r) => w * r,
        }
    }
}

/// A joint of the canonical chain: `X_i Rz(q_i)` with `X_i = (R_f, p_f)`.
/// Every operation applies `Rz(q)` (four multiplications per vector) and
/// `R_f` separately, which is what makes the recursions cheap.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct JointFrame {
    /// `R_f`.
    pub rotation: FixedRotation,
    /// `p_f`: the joint origin in the parent frame.
    pub translation: Vector3<f64>,
}

/// `Rz(q) v` from `(c, s)`.
#[inline(always)]
fn rz(c: f64, s: f64, v: &Vector3<f64>) -> Vector3<f64> {
    Vector3::new(c * v.x - s * v.y, s * v.x + c * v.y, v.z)
}

/// `Rz(q)ᵀ v` from `(c, s)`.
#[inline(always)]
fn rzt(c: f64, s: f64, v: &Vector3<f64>) -> Vector3<f64> {
    Vector3::new(c * v.x + s * v.y, -s * v.x + c * v.y, v.z)
}

/// `Rz(q) A Rz(q)ᵀ` for any 3×3 `A`.
#[inline(always)]
fn rz_conjugate(c: f64, s: f64, a: &Matrix3<f64>) -> Matrix3<f64> {
    // rows 0, 1 mix, then columns 0, 1 mix
    let mut b = *a;
    for col in 0..3 {
        let (x, y) = (a[(0, col)], a[(1, col)]);
        b[(0, col)] = c * x - s * y;
        b[(1, col)] = s * x + c * y;
    }
    let mut out = b;
    for row in 0..3 {
        let (x, y) = (b[(row, 0)], b[(row, 1)]);
        out[(row, 0)] = c * x - s * y;
        out[(row, 1)] = s * x + c * y;
    }
    out
}

impl JointFrame {
    /// From the fixed placement `X_i`.
    pub fn new(x: &Transform) -> Self {
        Self {
            rotation: FixedRotation::new(&x.rotation),
            translation: x.translation,
        }
    }

    /// Rotation part of `X_i Rz(q)` applied to `v`: `R_f Rz v`.
    #[inline(always)]
    pub fn rotate(&self, c: f64, s: f64, v: &Vector3<f64>) -> Vector3<f64> {
        self.rotation.apply(&rz(c, s, v))
    }

    /// Its transpose applied to `v`: `Rzᵀ R_fᵀ v`.
    #[inline(always)]
    pub fn rotate_back(&self, c: f64, s: f64, v: &Vector3<f64>) -> Vector3<f64> {
        rzt(c, s, &self.rotation.apply_transpose(v))
    }

    /// Spatial motion of the parent expressed in the child frame.
    #[inline(always)]
    pub fn motion_to_child(
        &self,
        c: f64,
        s: f64,
        w: &Vector3<f64>,
        v: &Vector3<f64>,
    ) -> (Vector3<f64>, Vector3<f64>) {
        (
            self.rotate_back(c, s, w),
            self.rotate_back(c, s, &(v + w.cross(&self.translation))),
        )
    }

    /// Spatial force of the child expressed in the parent frame.
    #[inline(always)]
    pub fn force_to_parent(
        &self,
        c: f64,
        s: f64,
        n: &Vector3<f64>,
        f: &Vector3<f64>,
    ) -> (Vector3<f64>, Vector3<f64>) {
        let rf = self.rotate(c, s, f);
        (self.rotate(c, s, n) + self.translation.cross(&rf), rf)
    }

    /// `R A Rᵀ` with `R = R_f Rz(q)`.
    #[inline(always)]
    pub fn conjugate(&self, c: f64, s: f64, a: &Matrix3<f64>) -> Matrix3<f64> {
        self.rotation.conjugate(&rz_conjugate(c, s, a))
    }

    /// A child-frame inertia expressed in the parent frame (see
    /// [`SpatialInertia::transformed`] for the formula); the rotation by
    /// `Rz(q)` and the shift use the symmetry of `I` (6 entries, not 9).
    #[inline(always)]
    pub fn inertia_to_parent(&self, c: f64, s: f64, i: &SpatialInertia) -> SpatialInertia {
        let a = &i.inertia;
        let (a00, a01, a02, a11, a12) = (a[(0, 0)], a[(0, 1)], a[(0, 2)], a[(1, 1)], a[(1, 2)]);
        let (cc, ss, cs) = (c * c, s * s, c * s);
        let cs2 = 2.0 * cs * a01;
        let b00 = cc * a00 - cs2 + ss * a11;
        let b11 = ss * a00 + cs2 + cc * a11;
        let b01 = cs * (a00 - a11) + (cc - ss) * a01;
        let b02 = c * a02 - s * a12;
        let b12 = s * a02 + c * a12;
        let rz_i = Matrix3::new(b00, b01, b02, b01, b11, b12, b02, b12, a[(2, 2)]);
        let rir = self.rotation.conjugate(&rz_i);
        let hr = self.rotate(c, s, &i.h);
        shift_inertia(i.mass, &hr, &rir, &self.translation)
    }

    /// `W · X_i Rz(q)` for a base-frame pose `W` of the parent.
    #[inline(always)]
    pub fn compose_after(&self, w: &Transform, c: f64, s: f64) -> Transform {
        Transform {
            rotation: self.rotation.right_mul(&w.rotation),
            translation: w.transform_point(&self.translation),
        }
        .mul_rot_z(c, s)
    }
}

/// The inertia `(m, h', I')` (already rotated into the parent axes, about the
/// child origin) shifted to the parent origin, child origin at `p`.
#[inline(always)]
fn shift_inertia(
    mass: f64,
    hr: &Vector3<f64>,
    rir: &Matrix3<f64>,
    p: &Vector3<f64>,
) -> SpatialInertia {
    // I = R I Rᵀ − (p h'ᵀ + h' pᵀ) − m p pᵀ + (2 h'·p + m |p|²) 1, symmetric
    let diag = 2.0 * hr.dot(p) + mass * p.norm_squared();
    let e = |r: usize, c: usize| rir[(r, c)] - p[r] * hr[c] - hr[r] * p[c] - mass * p[r] * p[c];
    let (i00, i11, i22) = (e(0, 0) + diag, e(1, 1) + diag, e(2, 2) + diag);
    let (i01, i02, i12) = (e(0, 1), e(0, 2), e(1, 2));
    SpatialInertia {
        mass,
        h: hr + p * mass,
        inertia: Matrix3::new(i00, i01, i02, i01, i11, i12, i02, i12, i22),
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn rpy_matches_urdf_convention() {
        // roll about x first, then pitch about y, then yaw about z (fixed axes)
        let t = Transform::from_xyz_rpy([0.0; 3], [0.3, -0.2, 1.1]);
        let expect = rot_z(1.1) * rot_y(-0.2) * rot_x(0.3);
        assert!((t.rotation - expect).norm() < 1e-15);
    }

    #[test]
    fn mul_rot_z_equals_matrix_product() {
        let t = Transform::from_xyz_rpy([0.1, 0.2, 0.3], [0.4, 0.5, 0.6]);
        let q: f64 = 0.77;
        let a = t.mul_rot_z(q.cos(), q.sin());
        let b = t.compose(&Transform::from_rotation(rot_z(q)));
        assert!((a.rotation - b.rotation).norm() < 1e-15);
    }

    #[test]
    fn inverse_composes_to_identity() {
        let t = Transform::from_xyz_rpy([0.1, -0.2, 0.3], [0.4, 0.5, -0.6]);
        let i = t.compose(&t.inverse());
        assert!((i.rotation - Matrix3::identity()).norm() < 1e-15);
        assert!(i.translation.norm() < 1e-15);
    }

    #[test]
    fn inertia_transform_matches_parallel_axis() {
        let ic = Matrix3::new(0.03, 0.001, 0.0, 0.001, 0.02, 0.002, 0.0, 0.002, 0.01);
        let body = SpatialInertia::from_com(2.0, Vector3::new(0.1, -0.05, 0.2), ic);
        let x = Transform::from_xyz_rpy([0.3, 0.1, -0.2], [0.2, -0.4, 0.9]);
        let moved = body.transformed(&x);
        // the same body described directly in frame a
        let com_a = x.transform_point(&body.com());
        let ic_a = x.rotation * ic * x.rotation.transpose();
        let direct = SpatialInertia::from_com(2.0, com_a, ic_a);
        assert!((moved.h - direct.h).norm() < 1e-14);
        assert!((moved.inertia - direct.inertia).norm() < 1e-14);
    }

    #[test]
    fn rotation_z_to_maps_z_onto_axis() {
        for axis in [
            Vector3::new(0.0, 0.0, 1.0),
            Vector3::new(0.0, 0.0, -1.0),
            Vector3::new(0.0, 1.0, 0.0),
            Vector3::new(0.3, -0.4, 0.5).normalize(),
        ] {
            let r = rotation_z_to(&axis);
            assert!((r * Vector3::z() - axis).norm() < 1e-14);
            assert!((r.transpose() * r - Matrix3::identity()).norm() < 1e-14);
        }
    }

    #[test]
    fn quaternion_round_trip() {
        let t = Transform::from_xyz_rpy([0.0; 3], [2.9, -1.2, 0.4]);
        let q = t.quaternion_wxyz();
        let back = Transform::from_translation_quaternion(Vector3::zeros(), q);
        assert!((back.rotation - t.rotation).norm() < 1e-14);
        assert!(q[0] >= 0.0);
    }

    #[test]
    fn joint_frame_matches_full_transform() {
        use std::f64::consts::{FRAC_PI_2, PI};
        for rpy in [
            [FRAC_PI_2, 0.0, PI],
            [-FRAC_PI_2, PI, 0.0],
            [0.3, -0.2, 0.9],
        ] {
            let x = Transform::from_xyz_rpy([0.1, -0.2, 0.3], rpy);
            let jf = JointFrame::new(&x);
            let q: f64 = 0.7;
            let (s, c) = q.sin_cos();
            let full = x.mul_rot_z(c, s);
            let v = Vector3::new(0.3, -1.2, 0.5);
            let w = Vector3::new(-0.4, 0.2, 0.9);
            assert!((jf.rotate(c, s, &v) - full.rotation * v).norm() < 1e-14);
            assert!((jf.rotate_back(c, s, &v) - full.rotation.transpose() * v).norm() < 1e-14);
            let (a, b) = jf.motion_to_child(c, s, &w, &v);
            let (a2, b2) = motion_to_child(&full, &w, &v);
            assert!((a - a2).norm() < 1e-14 && (b - b2).norm() < 1e-14);
            let (a, b) = jf.force_to_parent(c, s, &w, &v);
            let (a2, b2) = force_to_parent(&full, &w, &v);
            assert!((a - a2).norm() < 1e-14 && (b - b2).norm() < 1e-14);
            let body = SpatialInertia::from_com(
                2.0,
                Vector3::new(0.1, 0.0, 0.2),
                Matrix3::new(0.03, 0.001, 0.0, 0.001, 0.02, 0.002, 0.0, 0.002, 0.01),
            );
            let i1 = jf.inertia_to_parent(c, s, &body);
            let i2 = body.transformed(&full);
            assert!((i1.inertia - i2.inertia).norm() < 1e-14 && (i1.h - i2.h).norm() < 1e-14);
            let world = Transform::from_xyz_rpy([0.5, 0.1, -0.3], [0.2, 0.4, -0.6]);
            let t1 = jf.compose_after(&world, c, s);
            let t2 = world.compose(&full);
            assert!((t1.rotation - t2.rotation).norm() < 1e-14);
            assert!((t1.translation - t2.translation).norm() < 1e-14);
        }
        assert!(matches!(
            FixedRotation::new(&rot_x(std::f64::consts::FRAC_PI_2)),
            FixedRotation::Permutation { .. }
        ));
        assert!(matches!(
            FixedRotation::new(&rot_x(0.3)),
            FixedRotation::General(_)
        ));
    }
}
