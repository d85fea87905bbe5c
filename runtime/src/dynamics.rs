//! Rigid-body dynamics of the chain (thesis 2.2.1) and the reduced
//! flexible-joint model (2.42): RNEA, CRBA, the Christoffel Coriolis matrix,
//! gravity, ABA and a Cholesky forward dynamics.
//!
//! Design: all algorithms run on the canonical chain of [`crate::urdf`], where
//! joint `i` is `X_i Rz(q_i)`, so the motion subspace of every joint is
//! `S = (e_z, 0)` in its own frame and `Sᵀ f` is just the z component of a
//! moment. Spatial vectors are pairs of `Vector3` (angular first); nothing
//! allocates and nothing is dispatched dynamically.
//!
//! - **RNEA** (Featherstone, local frames): `M q̈ + C q̇ + g = τ` (2.36);
//!   gravity enters as a base acceleration `−g`.
//! - **g(q)** (2.35): only composite masses and first moments are needed:
//!   `g_i = e_z · (h_i^c × (−g_i))`, `h_i^c` the first moment of the subtree.
//! - **CRBA** `M(q)` (2.32): composite inertias, `M_ij = S_jᵀ X* I_i^c S_i`.
//! - **Coriolis matrix** (2.37): the Christoffel-consistent factorisation of
//!   Echeandia & Wensing (2021) in base-frame spatial coordinates,
//!   `C = Σ_k J_kᵀ (I_k J̇_k + B_k J_k)` with
//!   `B_k = ½[(v_k×*) I_k − I_k (v_k×) + (I_k v_k)×̄]`. Its bilinear form is
//!   symmetric in (q̇, ·) — exactly the Christoffel-symbol property — and
//!   `C q̇ = RNEA(q, q̇, 0) − g`, so `Ṁ − 2C` is skew-symmetric. For a chain
//!   the sums over k collapse into composite (subtree) sums, an O(n²)
//!   recursion with only 3×3 blocks.
//! - **ABA**: articulated-body inertias kept as 3×3 blocks, with a joint
//!   armature added to `D_i = Sᵀ I^A S`, which is exactly the reduced model
//!   `M + (I + K_τ)⁻¹ B` (2.42) for diagonal B.

use crate::model::{JointMatrix, Joints, RobotModel, joint_trig};
use crate::spatial::{JointFrame, SpatialInertia, Transform, skew};
use crate::urdf::N_JOINTS;
use nalgebra::{Matrix3, Vector3};
use schemars::JsonSchema;
use serde::{Deserialize, Serialize};

/// Reduced flexible-joint model (2.42): the closed torque loop (2.41) leaves
/// a mass matrix `M(q) + (I + K_τ)⁻¹ B`.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize, JsonSchema)]
pub struct FlexibleJoints {
    /// Diagonal of B: motor rotor inertias reflected to the link side (kg m²).
    pub motor_inertia: [f64; N_JOINTS],
    /// Diagonal of the torque-controller gain K_τ of (2.41) (–).
    pub torque_gain: [f64; N_JOINTS],
}

impl FlexibleJoints {
    /// No motor inertia: the rigid model (2.36).
    ///
    /// robot.md has no published iiwa rotor inertias, so the default is the
    /// rigid model; set [`FlexibleJoints::motor_inertia`] to use (2.42).
    pub const RIGID: FlexibleJoints = FlexibleJoints {
        motor_inertia: [0.0; N_JOINTS],
        torque_gain: [0.0; N_JOINTS],
    };

    /// The diagonal `(I + K_τ)⁻¹ B` added to M in (2.42).
    pub fn armature(&self) -> Joints {
        Joints::from_fn(|i, _| self.motor_inertia[i] / (1.0 + self.torque_gain[i]))
    }
}

impl Default for FlexibleJoints {
    fn default() -> Self {
        Self::RIGID
    }
}

impl RobotModel {
    /// Inverse dynamics τ = M(q) q̈ + C(q, q̇) q̇ + g(q) (2.36) by the recursive
    /// Newton–Euler algorithm.
    pub fn rnea(&self, q: &Joints, qd: &Joints, qdd: &Joints) -> Joints {
        self.rnea_pressing(q, qd, qdd, 0.0)
    }

    /// [`RobotModel::rnea`] with a contact force `force` (N) on the pen
    /// tip along the pen axis, as the surface exerts it (negative while
    /// pressing): `τ = M q̈ + C q̇ + g − Jᵀ h_c` (2.36, 4.21), the force
    /// taken off link 7's in the backward pass instead of a Jacobian. With
    /// `force = 0` it is [`RobotModel::rnea`], bit for bit.
    pub fn rnea_pressing(&self, q: &Joints, qd: &Joints, qdd: &Joints, force: f64) -> Joints {
        let trig = joint_trig(q);
        let mut cs = [(1.0, 0.0); N_JOINTS];
        let mut fn_ = [Vector3::zeros(); N_JOINTS];
        let mut ff = [Vector3::zeros(); N_JOINTS];
        let (mut w, mut v) = (Vector3::zeros(), Vector3::zeros());
        let (mut wd, mut a) = (Vector3::zeros(), -self.gravity);
        for i in 0..N_JOINTS {
            let (s, c) = trig[i];
            cs[i] = (c, s);
            let jf = &self.fast[i];
            let (wp, vp) = jf.motion_to_child(c, s, &w, &v);
            let (wdp, ap) = jf.motion_to_child(c, s, &wd, &a);
            let qdi = qd[i];
            let wz = Vector3::new(0.0, 0.0, qdi);
            w = wp + wz;
            v = vp;
            // a = X a_p + v × S q̇ + S q̈
            wd = wdp + wp.cross(&wz) + Vector3::new(0.0, 0.0, qdd[i]);
            a = ap + v.cross(&wz);
            let link = &self.links[i];
            let (n, f) = link.mul_motion(&wd, &a);
            let (hn, hf) = link.mul_motion(&w, &v);
            // f = I a + v ×* I v
            fn_[i] = n + w.cross(&hn) + v.cross(&hf);
            ff[i] = f + w.cross(&hf);
        }
        if force != 0.0 {
            // the force on the tool in link 7's frame, at the pen tip
            let tool = &self.tool_in_link7;
            let h = tool.rotation.column(2) * force;
            ff[N_JOINTS - 1] -= h;
            fn_[N_JOINTS - 1] -= tool.translation.cross(&h);
        }
        let mut tau = Joints::zeros();
        for i in (0..N_JOINTS).rev() {
            tau[i] = fn_[i].z;
            if i > 0 {
                let (c, s) = cs[i];
                let (n, f) = self.fast[i].force_to_parent(c, s, &fn_[i], &ff[i]);
                fn_[i - 1] += n;
                ff[i - 1] += f;
            }
        }
        tau
    }

    /// Gravity torques g(q) = ∂V/∂q (2.34), (2.35).
    pub fn gravity_torques(&self, q: &Joints) -> Joints {
        let trig = joint_trig(q);
        let mut cs = [(1.0, 0.0); N_JOINTS];
        let mut acc = [Vector3::zeros(); N_JOINTS];
        let mut a = -self.gravity;
        for i in 0..N_JOINTS {
            let (s, c) = trig[i];
            cs[i] = (c, s);
            a = self.fast[i].rotate_back(c, s, &a);
            acc[i] = a;
        }
        let mut tau = Joints::zeros();
        let mut m = 0.0;
        let mut h = Vector3::zeros();
        for i in (0..N_JOINTS).rev() {
            m += self.links[i].mass;
            h += self.links[i].h;
            tau[i] = h.x * acc[i].y - h.y * acc[i].x;
            // subtree first moment about the parent origin, parent axes
            let (c, s) = cs[i];
            h = self.fast[i].rotate(c, s, &h) + self.fast[i].translation * m;
        }
        tau
    }

    /// Joint-space mass matrix M(q) (2.32) by the composite-rigid-body
    /// algorithm in link frames: `I_i^c` summed tip to base, `F = I_i^c S_i`
    /// carried down the chain, `M_ij = S_jᵀ F` = the z moment in frame j.
    pub fn mass_matrix(&self, q: &Joints) -> JointMatrix {
        let trig = joint_trig(q);
        let cs: [(f64, f64); N_JOINTS] = std::array::from_fn(|i| {
            let (s, c) = trig[i];
            (c, s)
        });
        let mut m = JointMatrix::zeros();
        let mut ic = self.links[N_JOINTS - 1];
        for i in (0..N_JOINTS).rev() {
            if i < N_JOINTS - 1 {
                ic = self.links[i].add(&ic);
            }
            // F = I^c S with S = (e_z, 0)
            let mut n = ic.inertia.column(2).into_owned();
            let mut f = Vector3::new(-ic.h.y, ic.h.x, 0.0);
            m[(i, i)] = n.z;
            for j in (0..i).rev() {
                let (c, s) = cs[j + 1];
                (n, f) = self.fast[j + 1].force_to_parent(c, s, &n, &f);
                m[(i, j)] = n.z;
                m[(j, i)] = n.z;
            }
            if i > 0 {
                let (c, s) = cs[i];
                ic = self.fast[i].inertia_to_parent(c, s, &ic);
            }
        }
        m
    }

    /// Mass matrix of the reduced flexible-joint model, `M + (I + K_τ)⁻¹ B` (2.42).
    pub fn reduced_mass_matrix(&self, q: &Joints, flex: &FlexibleJoints) -> JointMatrix {
        let mut m = self.mass_matrix(q);
        let arm = flex.armature();
        for i in 0..N_JOINTS {
            m[(i, i)] += arm[i];
        }
        m
    }

    /// Coriolis and centrifugal vector `C(q, q̇) q̇` (= RNEA(q, q̇, 0) − g).
    pub fn coriolis_torques(&self, q: &Joints, qd: &Joints) -> Joints {
        self.rnea(q, qd, &Joints::zeros()) - self.gravity_torques(q)
    }

    /// Coriolis matrix C(q, q̇) of eq. (2.37), Christoffel-consistent (see the
    /// module doc): `C q̇` is the Coriolis vector and `Ṁ − 2C` is skew-symmetric.
    pub fn coriolis_matrix(&self, q: &Joints, qd: &Joints) -> JointMatrix {
        let trig = joint_trig(q);
        // base-frame spatial quantities per link
        let mut s_ang = [Vector3::zeros(); N_JOINTS];
        let mut s_lin = [Vector3::zeros(); N_JOINTS];
        let mut sd_ang = [Vector3::zeros(); N_JOINTS];
        let mut sd_lin = [Vector3::zeros(); N_JOINTS];
        let mut world = [SpatialInertia::ZERO; N_JOINTS];
        let mut b11 = [Matrix3::zeros(); N_JOINTS];
        let mut b12 = [Vector3::zeros(); N_JOINTS];
        let mut b21 = [Vector3::zeros(); N_JOINTS];
        let mut t = Transform::IDENTITY;
        let (mut w, mut u) = (Vector3::zeros(), Vector3::zeros());
        for k in 0..N_JOINTS {
            t = self.child_frame(&t, k, trig[k]);
            let z = t.rotation.column(2).into_owned();
            let s = t.translation.cross(&z);
            w += z * qd[k];
            u += s * qd[k];
            s_ang[k] = z;
            s_lin[k] = s;
            // Ṡ = v × S
            sd_ang[k] = w.cross(&z);
            sd_lin[k] = u.cross(&z) + w.cross(&s);
            let ik = self.links[k].transformed(&t);
            let (n, f) = ik.mul_motion(&w, &u);
            // B = ½[(v×*)I − I(v×) + (Iv)×̄], blocks B11, [b12]×, [b21]×, 0
            let wi = skew(&w) * ik.inertia;
            let hu = ik.h * u.transpose();
            let mut bb = wi + wi.transpose() - hu - hu.transpose() - skew(&n);
            let d = 2.0 * u.dot(&ik.h);
            bb[(0, 0)] += d;
            bb[(1, 1)] += d;
            bb[(2, 2)] += d;
            let wh = w.cross(&ik.h);
            b11[k] = bb * 0.5;
            b12[k] = (wh + u * ik.mass - f) * 0.5;
            b21[k] = (-wh - u * ik.mass - f) * 0.5;
            world[k] = ik;
        }
        // composite (subtree) sums, in place
        for k in (0..N_JOINTS - 1).rev() {
            world[k] = world[k].add(&world[k + 1]);
            b11[k] += b11[k + 1];
            b12[k] += b12[k + 1];
            b21[k] += b21[k + 1];
        }
        let mut c = JointMatrix::zeros();
        for i in 0..N_JOINTS {
            let ic = &world[i];
            let (z, s) = (&s_ang[i], &s_lin[i]);
            // F1 = I^c S_i, F2 = (B^c)ᵀ S_i
            let (f1a, f1l) = ic.mul_motion(z, s);
            let f2a = b11[i].tr_mul(z) - b21[i].cross(s);
            let f2l = -b12[i].cross(z);
            for j in 0..=i {
                c[(i, j)] = f1a.dot(&sd_ang[j])
                    + f1l.dot(&sd_lin[j])
                    + f2a.dot(&s_ang[j])
                    + f2l.dot(&s_lin[j]);
            }
            // F3 = I^c Ṡ_i + B^c S_i, for the entries above the diagonal
            let (ia, il) = ic.mul_motion(&sd_ang[i], &sd_lin[i]);
            let f3a = ia + b11[i] * z + b12[i].cross(s);
            let f3l = il + b21[i].cross(z);
            for j in 0..i {
                c[(j, i)] = s_ang[j].dot(&f3a) + s_lin[j].dot(&f3l);
            }
        }
        c
    }

    /// `Cᵀ(q, q̇) q̇`, the term the momentum observer integrates
    /// (`β = g − Cᵀ q̇`, notes/robot.md §4); with the Christoffel C it equals
    /// `Ṁ q̇ − C q̇`.
    pub fn coriolis_transpose_qd(&self, q: &Joints, qd: &Joints) -> Joints {
        self.coriolis_matrix(q, qd).tr_mul(qd)
    }

    /// Forward dynamics q̈ by the articulated-body algorithm, for
    /// `(M + diag(armature)) q̈ + C q̇ + g = τ`; `armature` is
    /// [`FlexibleJoints::armature`] (zeros for the rigid model).
    pub fn aba(&self, q: &Joints, qd: &Joints, tau: &Joints, armature: &Joints) -> Joints {
        let trig = joint_trig(q);
        let mut cs = [(1.0, 0.0); N_JOINTS];
        let mut ia = [ArticulatedInertia::default(); N_JOINTS];
        let mut pa_a = [Vector3::zeros(); N_JOINTS];
        let mut pa_l = [Vector3::zeros(); N_JOINTS];
        let mut c_a = [Vector3::zeros(); N_JOINTS];
        let mut c_l = [Vector3::zeros(); N_JOINTS];
        let (mut w, mut v) = (Vector3::zeros(), Vector3::zeros());
        for i in 0..N_JOINTS {
            let (s, c) = trig[i];
            cs[i] = (c, s);
            let (wp, vp) = self.fast[i].motion_to_child(c, s, &w, &v);
            let wz = Vector3::new(0.0, 0.0, qd[i]);
            w = wp + wz;
            v = vp;
            c_a[i] = wp.cross(&wz);
            c_l[i] = v.cross(&wz);
            let link = &self.links[i];
            let (hn, hf) = link.mul_motion(&w, &v);
            pa_a[i] += w.cross(&hn) + v.cross(&hf);
            pa_l[i] += w.cross(&hf);
            ia[i].add_rigid(link);
        }
        let mut ua = [Vector3::zeros(); N_JOINTS];
        let mut ul = [Vector3::zeros(); N_JOINTS];
        let mut dinv = [0.0; N_JOINTS];
        let mut uu = [0.0; N_JOINTS];
        for i in (0..N_JOINTS).rev() {
            let ai = &ia[i];
            ua[i] = ai.a.column(2).into_owned();
            ul[i] = ai.b.row(2).transpose();
            let d = ua[i].z + armature[i];
            dinv[i] = 1.0 / d;
            uu[i] = tau[i] - pa_a[i].z;
            if i > 0 {
                let mut art = ia[i];
                art.subtract_outer(&ua[i], &ul[i], dinv[i]);
                let (ica, icl) = art.mul_motion(&c_a[i], &c_l[i]);
                let k = uu[i] * dinv[i];
                let pa = pa_a[i] + ica + ua[i] * k;
                let pl = pa_l[i] + icl + ul[i] * k;
                let (c, s) = cs[i];
                let (n, f) = self.fast[i].force_to_parent(c, s, &pa, &pl);
                pa_a[i - 1] += n;
                pa_l[i - 1] += f;
                let moved = art.transformed(&self.fast[i], c, s);
                ia[i - 1].add(&moved);
            }
        }
        let mut qdd = Joints::zeros();
        let (mut aa, mut al) = (Vector3::zeros(), -self.gravity);
        for i in 0..N_JOINTS {
            let (c, s) = cs[i];
            let (a0, l0) = self.fast[i].motion_to_child(c, s, &aa, &al);
            aa = a0 + c_a[i];
            al = l0 + c_l[i];
            let qddi = (uu[i] - ua[i].dot(&aa) - ul[i].dot(&al)) * dinv[i];
            qdd[i] = qddi;
            aa.z += qddi;
        }
        qdd
    }

    /// Forward dynamics by a Cholesky solve of `(M + diag(armature)) q̈ = τ − C q̇ − g`.
    pub fn forward_dynamics_cholesky(
        &self,
        q: &Joints,
        qd: &Joints,
        tau: &Joints,
        armature: &Joints,
    ) -> Joints {
        let mut m = self.mass_matrix(q);
        for i in 0..N_JOINTS {
            m[(i, i)] += armature[i];
        }
        let rhs = tau - self.rnea(q, qd, &Joints::zeros());
        match m.cholesky() {
            Some(ch) => ch.solve(&rhs),
            // a positive-definite M cannot fail; keep the value defined anyway
            None => Joints::from_element(f64::NAN),
        }
    }

    /// Kinetic energy `½ q̇ᵀ (M + diag(armature)) q̇` (2.33).
    pub fn kinetic_energy(&self, q: &Joints, qd: &Joints, armature: &Joints) -> f64 {
        let m = self.mass_matrix(q);
        0.5 * (qd.dot(&(m * qd)) + qd.component_mul(qd).dot(armature))
    }

    /// Potential energy `V = −Σ m_i gᵀ p_i` (2.34), zero at the base origin.
    pub fn potential_energy(&self, q: &Joints) -> f64 {
        let coms = self.link_coms(q);
        -(0..N_JOINTS)
            .map(|i| self.links[i].mass * self.gravity.dot(&coms[i]))
            .sum::<f64>()
    }
}

/// Articulated-body inertia `[[A, B], [Bᵀ, C]]` (A, C symmetric) in a link frame.
#[derive(Clone, Copy, Debug)]
struct ArticulatedInertia {
    a: Matrix3<f64>,
    b: Matrix3<f64>,
    c: Matrix3<f64>,
}

impl Default for ArticulatedInertia {
    fn default() -> Self {
        Self {
            a: Matrix3::zeros(),
            b: Matrix3::zeros(),
            c: Matrix3::zeros(),
        }
    }
}

impl ArticulatedInertia {
    #[inline(always)]
    fn add_rigid(&mut self, i: &SpatialInertia) {
        self.a += i.inertia;
        self.b += skew(&i.h);
        self.c[(0, 0)] += i.mass;
        self.c[(1, 1)] += i.mass;
        self.c[(2, 2)] += i.mass;
    }

    #[inline(always)]
    fn add(&mut self, o: &ArticulatedInertia) {
        self.a += o.a;
        self.b += o.b;
        self.c += o.c;
    }

    /// `I − U Uᵀ / D` with `U = (ua, ul)`.
    #[inline(always)]
    fn subtract_outer(&mut self, ua: &Vector3<f64>, ul: &Vector3<f64>, dinv: f64) {
        let uad = ua * dinv;
        self.a -= uad * ua.transpose();
        self.b -= uad * ul.transpose();
        self.c -= ul * dinv * ul.transpose();
    }

    #[inline(always)]
    fn mul_motion(&self, w: &Vector3<f64>, v: &Vector3<f64>) -> (Vector3<f64>, Vector3<f64>) {
        (self.a * w + self.b * v, self.b.tr_mul(w) + self.c * v)
    }

    /// Expressed in the parent frame across joint `x` at angle (cos, sin):
    /// `X* I X⁻¹`, the rotation `R` first (`A' = R A Rᵀ`, …), then the shift
    /// by `P = S(p)`: `[[A' + P B'ᵀ − (B' + P C') P, B' + P C'], [·, C']]`.
    #[inline(always)]
    fn transformed(&self, x: &JointFrame, cq: f64, sq: f64) -> ArticulatedInertia {
        let a = x.conjugate(cq, sq, &self.a);
        let b = x.conjugate(cq, sq, &self.b);
        let c = x.conjugate(cq, sq, &self.c);
        let p = skew(&x.translation);
        let bp = b + p * c;
        // top-left: A + P Bᵀ − (B + P C) P
        let pbt = p * b.transpose();
        ArticulatedInertia {
            a: a + pbt - bp * p,
            b: bp,
            c,
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn sample() -> (Joints, Joints, Joints) {
        (
            Joints::from([0.3, -0.7, 1.1, -1.4, 0.5, 1.2, -0.9]),
            Joints::from([0.5, -0.2, 0.9, 0.4, -1.1, 0.7, 1.3]),
            Joints::from([0.1, 0.6, -0.3, 0.8, -0.5, 0.2, -0.4]),
        )
    }

    #[test]
    fn gravity_matches_robot_md_anchor_for_horizontal_arm() {
        // robot.md §1.4 (Pinocchio 4.1, Drake set, URDF joint signs = DH signs)
        let m = RobotModel::iiwa14();
        let mut q = Joints::zeros();
        q[1] = std::f64::consts::FRAC_PI_2;
        let g = m.gravity_torques(&q);
        let expect = [0.0, -80.58, -0.85, 24.22, -0.71, -1.20, 0.0];
        for i in 0..7 {
            assert!(
                (g[i] - expect[i]).abs() < 0.006,
                "joint {}: {} vs {}",
                i + 1,
                g[i],
                expect[i]
            );
        }
        let diag = [5.220, 5.149, 0.0429, 0.8626, 0.0117, 0.0168, 0.0010];
        let mm = m.mass_matrix(&q);
        for i in 0..7 {
            assert!(
                (mm[(i, i)] - diag[i]).abs() < 6e-4,
                "M{i}{i} = {}",
                mm[(i, i)]
            );
        }
    }

    #[test]
    fn rnea_at_rest_is_gravity() {
        let m = RobotModel::iiwa14();
        let (q, _, _) = sample();
        let z = Joints::zeros();
        assert!((m.rnea(&q, &z, &z) - m.gravity_torques(&q)).norm() < 1e-12);
    }

    #[test]
    fn aba_inverts_rnea_with_and_without_armature() {
        let m = RobotModel::iiwa14()
            .with_mount(crate::Mount::Ceiling)
            .unwrap();
        let (q, qd, qdd) = sample();
        let tau = m.rnea(&q, &qd, &qdd);
        let z = Joints::zeros();
        assert!((m.aba(&q, &qd, &tau, &z) - qdd).norm() < 1e-9);
        assert!((m.forward_dynamics_cholesky(&q, &qd, &tau, &z) - qdd).norm() < 1e-9);
        let flex = FlexibleJoints {
            motor_inertia: [0.5, 0.5, 0.3, 0.3, 0.1, 0.05, 0.05],
            torque_gain: [1.0, 1.0, 2.0, 2.0, 1.0, 1.0, 1.0],
        };
        let arm = flex.armature();
        let tau_flex = m.reduced_mass_matrix(&q, &flex) * qdd
            + m.coriolis_torques(&q, &qd)
            + m.gravity_torques(&q);
        assert!((m.aba(&q, &qd, &tau_flex, &arm) - qdd).norm() < 1e-9);
        assert!((m.forward_dynamics_cholesky(&q, &qd, &tau_flex, &arm) - qdd).norm() < 1e-9);
    }
}
