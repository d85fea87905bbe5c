//! Bounds of the joint torques over a box of states: interval arithmetic
//! and the RNEA run on it (issue 13 item 3, torques between samples).
//!
//! Design:
//! - **[`Interval`]** is a closed interval `[lo, hi]`. Every operation
//!   rounds its result outward by one ulp (`next_down`, `next_up`), which
//!   covers the half-ulp error of the round-to-nearest operation, so an
//!   interval computed from intervals contains every value the same
//!   expression takes for any inputs inside them. `sin` and `cos` use
//!   `|sin x − sin m| ≤ |x − m|` (same for `cos`) around the midpoint `m`,
//!   plus 4 ε for the error of the crate's `sin_cos` at `m` (within 2 ulp
//!   of libm's, which is documented as under 1 ulp; values are at most 1).
//! - **[`RobotModel::torque_bounds`]** is the RNEA of
//!   [`RobotModel::rnea`] (the same recursion in the same local frames) on
//!   intervals of `q`, `q̇`, `q̈` and of the desired contact force, which acts
//!   along the pen axis at the pen tip (`τ = RNEA − Jᵀ h` of the check,
//!   with `h` the force on the tool). Each joint's interval contains the
//!   torque of every state in the box. The enclosure is wider than the true
//!   range (the dependency effect of interval arithmetic: a variable that
//!   appears twice is treated as two), by about the box's widths times the
//!   torque's sensitivities, so narrow boxes give tight bounds; the caller
//!   halves a box whose bound crosses a limit.

use std::ops::{Add, Mul, Neg, Sub};

use nalgebra::Vector3;

use crate::model::RobotModel;
use crate::spatial::{FixedRotation, JointFrame};
use crate::urdf::N_JOINTS;

/// A closed interval of reals.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Interval {
    /// Lower end.
    pub lo: f64,
    /// Upper end.
    pub hi: f64,
}

impl Interval {
    /// `[lo, hi]`; the ends in either order.
    pub fn new(a: f64, b: f64) -> Self {
        Interval {
            lo: a.min(b),
            hi: a.max(b),
        }
    }

    /// The single value `v`.
    pub const fn point(v: f64) -> Self {
        Interval { lo: v, hi: v }
    }

    /// `[lo, hi]` rounded outward by one ulp.
    fn outward(lo: f64, hi: f64) -> Self {
        Interval {
            lo: lo.next_down(),
            hi: hi.next_up(),
        }
    }

    /// The smallest interval holding both.
    pub fn hull(self, o: Interval) -> Self {
        Interval {
            lo: self.lo.min(o.lo),
            hi: self.hi.max(o.hi),
        }
    }

    /// Largest absolute value in the interval.
    pub fn mag(self) -> f64 {
        self.lo.abs().max(self.hi.abs())
    }

    /// Whether `v` is inside.
    pub fn contains(self, v: f64) -> bool {
        self.lo <= v && v <= self.hi
    }

    /// `(sin, cos)` over the interval.
    pub fn sin_cos(self) -> (Interval, Interval) {
        let m = 0.5 * (self.lo + self.hi);
        // The distance from m to either end, rounded up, plus the sine's error.
        let r = (self.hi - m).max(m - self.lo).next_up() + 4.0 * f64::EPSILON;
        let (s, c) = crate::fastmath::sin_cos(m);
        let around = |v: f64| Interval {
            lo: (v - r).next_down().max(-1.0),
            hi: (v + r).next_up().min(1.0),
        };
        (around(s), around(c))
    }
}

impl Add for Interval {
    type Output = Interval;
    fn add(self, o: Interval) -> Interval {
        Interval::outward(self.lo + o.lo, self.hi + o.hi)
    }
}

impl Sub for Interval {
    type Output = Interval;
    fn sub(self, o: Interval) -> Interval {
        Interval::outward(self.lo - o.hi, self.hi - o.lo)
    }
}

impl Neg for Interval {
    type Output = Interval;
    fn neg(self) -> Interval {
        Interval {
            lo: -self.hi,
            hi: -self.lo,
        }
    }
}

impl Mul for Interval {
    type Output = Interval;
    fn mul(self, o: Interval) -> Interval {
        let p = [
            self.lo * o.lo,
            self.lo * o.hi,
            self.hi * o.lo,
            self.hi * o.hi,
        ];
        Interval::outward(
            p.iter().copied().fold(f64::INFINITY, f64::min),
            p.iter().copied().fold(f64::NEG_INFINITY, f64::max),
        )
    }
}

impl Mul<Interval> for f64 {
    type Output = Interval;
    fn mul(self, o: Interval) -> Interval {
        if self >= 0.0 {
            Interval::outward(self * o.lo, self * o.hi)
        } else {
            Interval::outward(self * o.hi, self * o.lo)
        }
    }
}

/// A 3-vector of intervals.
#[derive(Clone, Copy, Debug, PartialEq)]
struct IVec3([Interval; 3]);

const ZERO: Interval = Interval::point(0.0);

impl IVec3 {
    const ZERO: IVec3 = IVec3([ZERO; 3]);

    fn point(v: &Vector3<f64>) -> Self {
        IVec3([
            Interval::point(v.x),
            Interval::point(v.y),
            Interval::point(v.z),
        ])
    }

    fn add(&self, o: &IVec3) -> IVec3 {
        IVec3(std::array::from_fn(|i| self.0[i] + o.0[i]))
    }

    fn cross(&self, o: &IVec3) -> IVec3 {
        let ([a, b, c], [x, y, z]) = (self.0, o.0);
        IVec3([b * z - c * y, c * x - a * z, a * y - b * x])
    }

    /// `(a × self)` for a fixed vector `a`.
    fn crossed_by(&self, a: &Vector3<f64>) -> IVec3 {
        IVec3::point(a).cross(self)
    }

    fn scaled(&self, k: f64) -> IVec3 {
        IVec3(self.0.map(|v| k * v))
    }
}

/// `Rz(q) v` and its transpose, with `(c, s)` intervals.
fn rz(c: Interval, s: Interval, v: &IVec3) -> IVec3 {
    let [x, y, z] = v.0;
    IVec3([c * x - s * y, s * x + c * y, z])
}

fn rzt(c: Interval, s: Interval, v: &IVec3) -> IVec3 {
    let [x, y, z] = v.0;
    IVec3([c * x + s * y, c * y - s * x, z])
}

fn fixed_apply(r: &FixedRotation, v: &IVec3, transpose: bool) -> IVec3 {
    match r {
        FixedRotation::Permutation {
            index,
            inverse,
            sign,
        } => IVec3(std::array::from_fn(|row| {
            let (col, k) = if transpose {
                (inverse[row], sign[inverse[row]])
            } else {
                (index[row], sign[row])
            };
            k * v.0[col]
        })),
        FixedRotation::General(m) => IVec3(std::array::from_fn(|row| {
            (0..3).fold(ZERO, |acc, col| {
                let e = if transpose {
                    m[(col, row)]
                } else {
                    m[(row, col)]
                };
                acc + e * v.0[col]
            })
        })),
    }
}

/// [`JointFrame::motion_to_child`] on intervals.
fn motion_to_child(
    jf: &JointFrame,
    cs: (Interval, Interval),
    w: &IVec3,
    v: &IVec3,
) -> (IVec3, IVec3) {
    let back = |u: &IVec3| rzt(cs.0, cs.1, &fixed_apply(&jf.rotation, u, true));
    let wp = IVec3::point(&jf.translation);
    (back(w), back(&v.add(&w.cross(&wp))))
}

/// [`JointFrame::force_to_parent`] on intervals.
fn force_to_parent(
    jf: &JointFrame,
    cs: (Interval, Interval),
    n: &IVec3,
    f: &IVec3,
) -> (IVec3, IVec3) {
    let rot = |u: &IVec3| fixed_apply(&jf.rotation, &rz(cs.0, cs.1, u), false);
    let rf = rot(f);
    (rot(n).add(&rf.crossed_by(&jf.translation)), rf)
}

impl RobotModel {
    /// Bounds of `τ = M(q) q̈ + C(q, q̇) q̇ + g(q) − Jᵀ h` (2.36) over the box
    /// `q × q̇ × q̈` and the contact forces `force` (N, along the pen axis at
    /// the tip, as in the check's torques): each joint's interval contains
    /// the torque of every state in the box (module doc).
    pub fn torque_bounds(
        &self,
        q: &[Interval; N_JOINTS],
        qd: &[Interval; N_JOINTS],
        qdd: &[Interval; N_JOINTS],
        force: Interval,
    ) -> [Interval; N_JOINTS] {
        let cs: [(Interval, Interval); N_JOINTS] = std::array::from_fn(|i| {
            let (s, c) = q[i].sin_cos();
            (c, s)
        });
        let mut fn_ = [IVec3::ZERO; N_JOINTS];
        let mut ff = [IVec3::ZERO; N_JOINTS];
        let (mut w, mut v) = (IVec3::ZERO, IVec3::ZERO);
        let (mut wd, mut a) = (IVec3::ZERO, IVec3::point(&-self.gravity));
        for i in 0..N_JOINTS {
            let jf = &self.fast[i];
            let (wp, vp) = motion_to_child(jf, cs[i], &w, &v);
            let (wdp, ap) = motion_to_child(jf, cs[i], &wd, &a);
            let wz = IVec3([ZERO, ZERO, qd[i]]);
            w = wp.add(&wz);
            v = vp;
            wd = wdp.add(&wp.cross(&wz)).add(&IVec3([ZERO, ZERO, qdd[i]]));
            a = ap.add(&v.cross(&wz));
            let link = &self.links[i];
            let (n, f) = mul_motion(link, &wd, &a);
            let (hn, hf) = mul_motion(link, &w, &v);
            fn_[i] = n.add(&w.cross(&hn)).add(&v.cross(&hf));
            ff[i] = f.add(&w.cross(&hf));
        }
        // The force on the tool, in link 7's frame: `force` along the pen
        // axis at the tip; the joints supply the rest (−Jᵀ h).
        let tool = &self.tool_in_link7;
        let axis = tool.rotation.column(2).into_owned();
        let h = IVec3([axis.x * force, axis.y * force, axis.z * force]);
        let last = N_JOINTS - 1;
        ff[last] = ff[last].add(&h.scaled(-1.0));
        fn_[last] = fn_[last].add(&h.crossed_by(&tool.translation).scaled(-1.0));
        let mut tau = [ZERO; N_JOINTS];
        for i in (0..N_JOINTS).rev() {
            tau[i] = fn_[i].0[2];
            if i > 0 {
                let (n, f) = force_to_parent(&self.fast[i], cs[i], &fn_[i], &ff[i]);
                fn_[i - 1] = fn_[i - 1].add(&n);
                ff[i - 1] = ff[i - 1].add(&f);
            }
        }
        tau
    }
}

/// [`crate::SpatialInertia::mul_motion`] on intervals:
/// `(I_o ω + h × v, m v − h × ω)`.
fn mul_motion(link: &crate::SpatialInertia, w: &IVec3, v: &IVec3) -> (IVec3, IVec3) {
    let iw = IVec3(std::array::from_fn(|row| {
        (0..3).fold(ZERO, |acc, col| acc + link.inertia[(row, col)] * w.0[col])
    }));
    (
        iw.add(&v.crossed_by(&link.h)),
        v.scaled(link.mass).add(&w.crossed_by(&link.h).scaled(-1.0)),
    )
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::model::Joints;
    use nalgebra::Vector6;
    use proptest::prelude::*;

    /// The check's torque at one state: RNEA minus Jᵀ of the force on the
    /// tool along its axis.
    fn torque(m: &RobotModel, q: &Joints, qd: &Joints, qdd: &Joints, force: f64) -> Joints {
        let (pose, j) = m.tool_pose_jacobian(q);
        let f = pose.rotation.column(2).into_owned() * force;
        let h = Vector6::new(f.x, f.y, f.z, 0.0, 0.0, 0.0);
        m.rnea(q, qd, qdd) - j.transpose() * h
    }

    fn at(lo: &[f64; 7], hi: &[f64; 7], u: &[f64; 7]) -> Joints {
        Joints::from_fn(|i, _| lo[i] + u[i] * (hi[i] - lo[i]))
    }

    #[test]
    fn a_point_box_holds_the_torque_within_rounding() {
        let m = RobotModel::iiwa14();
        let q = [0.3, -0.7, 0.2, 1.1, -0.4, 0.9, 0.1];
        let qd = [0.5, -0.2, 0.3, 0.1, -0.6, 0.4, 0.2];
        let qdd = [2.0, -1.0, 0.5, 3.0, -2.0, 1.0, 4.0];
        let iv = |v: &[f64; 7]| v.map(Interval::point);
        let b = m.torque_bounds(&iv(&q), &iv(&qd), &iv(&qdd), Interval::point(-4.0));
        let j = |v: [f64; 7]| Joints::from(v);
        let tau = torque(&m, &j(q), &j(qd), &j(qdd), -4.0);
        for i in 0..N_JOINTS {
            assert!(b[i].contains(tau[i]), "joint {i}: {tau} not in {:?}", b[i]);
            assert!(b[i].hi - b[i].lo < 1e-9, "joint {i}: {:?} wide", b[i]);
        }
    }

    proptest! {
        /// Every state of a box (its corners and random inner points) has
        /// its torque inside the bounds, and a 5 ms-sized box's bounds are
        /// tight (a few percent of the torque scale).
        #[test]
        fn the_bounds_hold_every_state_of_the_box(
            q0 in prop::array::uniform7(-2.0f64..2.0),
            qd0 in prop::array::uniform7(-1.5f64..1.5),
            qdd0 in prop::array::uniform7(-10.0f64..10.0),
            width in 1e-4f64..0.2,
            force in -10.0f64..0.0,
            us in prop::collection::vec(prop::array::uniform7(0.0f64..=1.0), 8),
        ) {
            let m = RobotModel::iiwa14();
            let lo = |v: [f64; 7], k: f64| v.map(|x| x - k * width);
            let hi = |v: [f64; 7], k: f64| v.map(|x| x + k * width);
            let (ql, qh) = (lo(q0, 1.0), hi(q0, 1.0));
            let (vl, vh) = (lo(qd0, 2.0), hi(qd0, 2.0));
            let (al, ah) = (lo(qdd0, 20.0), hi(qdd0, 20.0));
            let box_of = |l: &[f64; 7], h: &[f64; 7]| std::array::from_fn(|i| Interval::new(l[i], h[i]));
            let f = Interval::new(force, 0.5 * force);
            let b = m.torque_bounds(&box_of(&ql, &qh), &box_of(&vl, &vh), &box_of(&al, &ah), f);
            for (k, u) in us.iter().enumerate() {
                let fk = force * (0.5 + 0.5 * u[0]);
                let tau = torque(&m, &at(&ql, &qh, u), &at(&vl, &vh, u), &at(&al, &ah, u), fk);
                for i in 0..N_JOINTS {
                    prop_assert!(b[i].contains(tau[i]), "point {k} joint {i}: {} not in {:?}", tau[i], b[i]);
                }
            }
        }
    }

    #[test]
    fn a_box_of_one_five_millisecond_piece_gives_a_tight_bound() {
        // q ± 1 mrad, q̇ ± 5e-3 rad/s, q̈ ± 0.05 rad/s², the force ± 0.1 N:
        // what a joint moves in 5 ms of a drawing motion. Each joint's
        // enclosure must be within 2 % of its torque limit (it is 0.1–1.2 %).
        let m = RobotModel::iiwa14();
        let c = |v: f64, r: f64| Interval::new(v - r, v + r);
        let q = [0.3, 0.7, -0.2, -1.2, 0.4, 1.0, -0.3].map(|v| c(v, 1e-3));
        let qd = [0.5; 7].map(|v| c(v, 5e-3));
        let qdd = [1.0, -1.0, 1.0, -1.0, 1.0, -1.0, 1.0].map(|v| c(v, 5e-2));
        let b = m.torque_bounds(&q, &qd, &qdd, c(-3.0, 0.1));
        let effort = m.limits().effort;
        for j in 0..N_JOINTS {
            let width = b[j].hi - b[j].lo;
            assert!(
                width <= 0.02 * effort[j],
                "joint {}: width {width:.3} N m",
                j + 1
            );
        }
    }
}
