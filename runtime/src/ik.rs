//! Analytic inverse kinematics of the S-R-S arm with the arm angle ψ
//! (thesis 2.1.2, eqs. 2.4–2.24) and the feasible ψ intervals under joint limits.
//!
//! Design:
//! - **Pose → wrist.** (2.4): the wrist centre W is the origin of DH frame 7,
//!   `W = p_e − d_e z_e`. With `S = (0, 0, d1)` (2.5a), `x_sw = W − S`.
//! - **Elbow** (2.13): `q4 = GC4 · 2 atan2(√((d3+d5)² − l²), √(l² − (d3−d5)²))`,
//!   the half-angle form of the law of cosines, exact near the stretched arm.
//! - **Reference plane** (2.14): the virtual arm with q3 = 0 reaching W gives
//!   `q1° = atan2(y_sw, x_sw)`, `q2° = atan2(z_sw, ρ_sw) − atan2(d3 + d5 c4, d5 s4)`
//!   and `R_0^{3,o}`. Then (2.15)–(2.16) `R_0^3(ψ) = A_s sin ψ + B_s cos ψ + C_s`
//!   and (2.19)–(2.20) `R_4^7(ψ) = A_w sin ψ + B_w cos ψ + C_w`; the joints
//!   follow from (2.17)/(2.18) and (2.21)/(2.22), hinges q2, q6 by `atan2`
//!   (more accurate than `acos` near 0 and π), pivots with the GC sign.
//! - **ψ is geometric.** The thesis ψ is measured from the reference plane of
//!   the virtual arm with the *same* elbow sign, which moves the reference by
//!   π when GC4 flips (KIT's `mapArmAngleForGC4`). Here ψ is always measured
//!   from the GC4 = +1 reference, so ψ names the elbow position on its circle
//!   about `x_sw` whatever the global configuration; all eight configurations
//!   at one ψ are the thesis flips (2.23) of one another.
//! - **Global configuration** GC = (sign q2, sign q4, sign q6), as in KIT's
//!   `rll_kinematics`; eight of them.
//! - **Joint limits.** [`ArmPose::solve_with_flips`] is the thesis's rule
//!   (2.23)–(2.24) literally; [`ArmPose::feasible_arm_angles`] computes, for
//!   one GC, the set of ψ where every joint is within its limits and the
//!   hinges are away from 0 (singular). For each joint the candidate
//!   boundaries are the roots of `a sin ψ + b cos ψ + c = 0` — for a pivot
//!   `N cos θ_lim − D sin θ_lim = 0`, for a hinge `cos θ(ψ) = cos θ_lim` —
//!   plus the extremes of the related hinge (where a pivot can jump by π).
//!   Each arc between boundaries is classified by evaluating the joint at its
//!   midpoint, which needs no derivative-sign bookkeeping (the pitfall KIT
//!   notes in the paper), and the per-joint sets are intersected.

use crate::model::{Joints, RobotModel};
use crate::spatial::{Transform, rot_x, skew};
use crate::urdf::N_JOINTS;
use nalgebra::{Matrix3, Vector3};
use schemars::JsonSchema;
use serde::{Deserialize, Serialize};
use std::f64::consts::{FRAC_PI_2, PI, TAU};

/// Global configuration: the signs (±1) of q2, q4 and q6.
#[derive(
    Clone, Copy, Debug, PartialEq, Eq, PartialOrd, Ord, Hash, Serialize, Deserialize, JsonSchema,
)]
pub struct GlobalConfig {
    /// Sign of q2 (shoulder).
    pub shoulder: i8,
    /// Sign of q4 (elbow).
    pub elbow: i8,
    /// Sign of q6 (wrist).
    pub wrist: i8,
}

impl GlobalConfig {
    /// All eight configurations, (+,+,+) first.
    pub const ALL: [GlobalConfig; 8] = {
        let mut all = [GlobalConfig {
            shoulder: 1,
            elbow: 1,
            wrist: 1,
        }; 8];
        let mut i = 0;
        while i < 8 {
            all[i] = GlobalConfig {
                shoulder: if i & 4 == 0 { 1 } else { -1 },
                elbow: if i & 2 == 0 { 1 } else { -1 },
                wrist: if i & 1 == 0 { 1 } else { -1 },
            };
            i += 1;
        }
        all
    };

    /// The configuration of `q`, `None` if q2, q4 or q6 is exactly 0.
    pub fn of(q: &Joints) -> Option<GlobalConfig> {
        let sign = |v: f64| {
            if v > 0.0 {
                Some(1)
            } else if v < 0.0 {
                Some(-1)
            } else {
                None
            }
        };
        Some(GlobalConfig {
            shoulder: sign(q[1])?,
            elbow: sign(q[3])?,
            wrist: sign(q[5])?,
        })
    }

    /// Index 0..8 in [`GlobalConfig::ALL`].
    pub fn index(&self) -> usize {
        (usize::from(self.shoulder < 0) << 2)
            | (usize::from(self.elbow < 0) << 1)
            | usize::from(self.wrist < 0)
    }
}

impl std::fmt::Display for GlobalConfig {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        let s = |v: i8| if v > 0 { '+' } else { '-' };
        write!(
            f,
            "({}{}{})",
            s(self.shoulder),
            s(self.elbow),
            s(self.wrist)
        )
    }
}

/// Tolerances of the IK.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize, JsonSchema)]
pub struct IkConfig {
    /// |q2|, |q4| or |q6| below this is a singularity (rad). At q2 = 0 (q6 = 0)
    /// only q1 + q3 (q5 + q7) is defined, so a configuration there is refused
    /// rather than returned with arbitrary pivots.
    pub singularity_tolerance: f64,
    /// Angle between `x_sw` and joint 1's axis below which the reference plane
    /// (and so ψ) is undefined: the shoulder singularity (rad).
    pub shoulder_tolerance: f64,
}

impl Default for IkConfig {
    /// 1 mrad for both (≈ 0.06°).
    fn default() -> Self {
        Self {
            singularity_tolerance: 1e-3,
            shoulder_tolerance: 1e-3,
        }
    }
}

/// Why a pose has no solution at all (independent of ψ and GC).
#[derive(Debug, Clone, thiserror::Error, PartialEq)]
pub enum IkError {
    /// The pose has a non-finite number.
    #[error("pose has a non-finite coordinate")]
    NotFinite,
    /// Shoulder–wrist distance beyond the stretched arm.
    #[error(
        "out of reach: too far — the wrist centre is {distance:.4} m from the shoulder, the arm reaches {reach:.4} m"
    )]
    TooFar {
        /// |x_sw| (m).
        distance: f64,
        /// d3 + d5 (m).
        reach: f64,
    },
    /// Shoulder–wrist distance below what the elbow can fold to.
    #[error(
        "out of reach: too close — the wrist centre is {distance:.4} m from the shoulder, at least {min:.4} m is needed (elbow limit {elbow_limit_deg:.1}°)"
    )]
    TooClose {
        /// |x_sw| (m).
        distance: f64,
        /// Smallest reachable |x_sw| (m).
        min: f64,
        /// The elbow limit that sets it (deg).
        elbow_limit_deg: f64,
    },
    /// The arm would be stretched (q4 ≈ 0).
    #[error(
        "elbow singularity: the arm is stretched (|q4| = {q4:.2e} rad, wrist centre {distance:.4} m from the shoulder)"
    )]
    ElbowSingular {
        /// |q4| (rad).
        q4: f64,
        /// |x_sw| (m).
        distance: f64,
    },
    /// The wrist centre lies on joint 1's axis: ψ is undefined.
    #[error(
        "shoulder singularity: the wrist centre is on joint 1's axis (angle {angle:.2e} rad), the arm angle is undefined"
    )]
    ShoulderSingular {
        /// Angle between x_sw and the axis (rad).
        angle: f64,
    },
    /// No global configuration is valid at the requested ψ.
    #[error("no configuration is valid at arm angle ψ = {psi:.4} rad: {reasons}")]
    NoValidConfiguration {
        /// The arm angle tried (rad).
        psi: f64,
        /// Why each configuration failed.
        reasons: String,
    },
}

/// Why one (ψ, GC) solution is not usable.
#[derive(Debug, Clone, Copy, thiserror::Error, PartialEq, Serialize)]
pub enum ConfigError {
    /// A hinge at 0: the wrist (q6) or shoulder (q2) singularity.
    #[error("joint {joint} is singular ({angle:.2e} rad)")]
    Singular {
        /// 1-based joint (2, 4 or 6).
        joint: usize,
        /// Its angle (rad).
        angle: f64,
    },
    /// A joint outside its position limits.
    #[error("joint {joint} at {angle:.4} rad is outside [{lower:.4}, {upper:.4}]")]
    Limit {
        /// 1-based joint.
        joint: usize,
        /// Its angle (rad).
        angle: f64,
        /// Lower limit (rad).
        lower: f64,
        /// Upper limit (rad).
        upper: f64,
    },
}

/// ψ-dependent rotation `A sin ψ + B cos ψ + C`, only the five entries
/// the joints and the feasible arcs read: column `k` (1 for the shoulder's
/// `R_0^3`, 2 for the wrist's `R_4^7`) and the rest of row 2. Each entry is
/// `[a, b, c]`, the same bits as the whole matrices'.
#[derive(Clone, Copy, Debug)]
struct Harmonic {
    /// Slots: `(0, k)`, `(1, k)`, `(2, 1)`, `(2, 0)`, `(2, 2)`.
    e: [[f64; 3]; 5],
}

impl Harmonic {
    /// The entries of `A sin ψ + B cos ψ + C` that column `k` needs.
    fn new(a: &Matrix3<f64>, b: &Matrix3<f64>, c: &Matrix3<f64>, k: usize) -> Self {
        let at = |r: usize, j: usize| [a[(r, j)], b[(r, j)], c[(r, j)]];
        Self {
            e: [at(0, k), at(1, k), at(2, 1), at(2, 0), at(2, 2)],
        }
    }

    /// The slot of entry `(r, k)` (rows 0 and 1: only column `k` is kept).
    #[inline(always)]
    fn slot(r: usize, k: usize) -> usize {
        match (r, k) {
            (0, _) => 0,
            (1, _) => 1,
            (_, 1) => 2,
            (_, 0) => 3,
            _ => 4,
        }
    }

    /// Entry `(r, k)` of `A sin ψ + B cos ψ + C` (the same bits as the
    /// whole matrix's).
    #[inline(always)]
    fn at_entry(&self, r: usize, k: usize, s: f64, c: f64) -> f64 {
        let [a, b, c0] = self.e[Self::slot(r, k)];
        a * s + b * c + c0
    }
    /// Coefficients of one entry.
    fn entry(&self, r: usize, c: usize, sign: f64) -> [f64; 3] {
        self.e[Self::slot(r, c)].map(|v| sign * v)
    }
}

#[derive(Clone, Copy, Debug)]
struct ElbowBranch {
    q4: f64,
    shoulder: Harmonic,
    wrist: Harmonic,
}

/// One pose prepared for the arm-angle IK: everything that does not depend
/// on ψ or on GC2/GC6 (the helper matrices of both elbow signs).
#[derive(Clone, Copy, Debug)]
pub struct ArmPose {
    branches: [ElbowBranch; 2],
    /// Position limits (rad).
    lower: [f64; N_JOINTS],
    upper: [f64; N_JOINTS],
    singularity_tolerance: f64,
    shoulder_wrist_distance: f64,
    /// Which of `branches` are prepared: bit 0 elbow +, bit 1 elbow −.
    prepared: u8,
}

/// `R_0^3(q1, q2, q3)` of the thesis DH table (2.17), all entries (the
/// solver uses [`r03_sin_cos`] with its cached sines; the tests, this).
#[cfg(test)]
fn r03(q1: f64, q2: f64, q3: f64) -> Matrix3<f64> {
    r03_sin_cos(q1.sin_cos(), q2.sin_cos(), q3.sin_cos())
}

/// `R_0^3` of the thesis DH table (2.17) from `(sin, cos)` of each angle.
fn r03_sin_cos((s1, c1): (f64, f64), (s2, c2): (f64, f64), (s3, c3): (f64, f64)) -> Matrix3<f64> {
    Matrix3::new(
        c1 * c2 * c3 - s1 * s3,
        c1 * s2,
        -c1 * c2 * s3 - s1 * c3,
        s1 * c2 * c3 + c1 * s3,
        s1 * s2,
        -s1 * c2 * s3 + c1 * c3,
        s2 * c3,
        -c2,
        -s2 * s3,
    )
}

/// `R_0^{3,o}`: the virtual arm with q3 = 0 and elbow `q4` reaching `x_sw` (2.14).
fn reference_shoulder(xsw: &Vector3<f64>, q4: f64, d3: f64, d5: f64) -> Matrix3<f64> {
    reference_shoulder_sin_cos(xsw, q4.sin_cos(), d3, d5)
}

/// [`reference_shoulder`] from `(sin q4, cos q4)`. The angles of (2.14)
/// are needed only through their sines and cosines, which are those of the
/// vectors they are the `atan2` of: `q1° = atan2(y, x)` has `(y, x) / ρ`,
/// and `q2° = α − β` the difference formulas of `α = atan2(z, ρ)` and
/// `β = atan2(d3 + d5 c4, d5 s4)` (no `atan2`, no `sin_cos`: this runs for
/// every pose the check solves).
fn reference_shoulder_sin_cos(
    xsw: &Vector3<f64>,
    (s4, c4): (f64, f64),
    d3: f64,
    d5: f64,
) -> Matrix3<f64> {
    // the unit vector along (x, y) (atan2's zero angle for the null vector)
    let unit = |x: f64, y: f64| {
        let r = (x * x + y * y).sqrt();
        if r > 0.0 { (y / r, x / r) } else { (0.0, 1.0) }
    };
    let rho = xsw.x.hypot(xsw.y);
    let s1c1 = unit(xsw.x, xsw.y);
    let (sa, ca) = unit(rho, xsw.z);
    let (sb, cb) = unit(d5 * s4, d3 + d5 * c4);
    let s2c2 = (sa * cb - ca * sb, ca * cb + sa * sb);
    // sin 0 and cos 0 are 0 and 1 exactly
    r03_sin_cos(s1c1, s2c2, (0.0, 1.0))
}

/// |q4| for a shoulder–wrist distance `l` (half-angle law of cosines, 2.13).
fn elbow_angle(l: f64, d3: f64, d5: f64) -> f64 {
    let far = ((d3 + d5) * (d3 + d5) - l * l).max(0.0);
    let near = (l * l - (d3 - d5) * (d3 - d5)).max(0.0);
    2.0 * crate::fastmath::atan2(far.sqrt(), near.sqrt())
}

impl ArmPose {
    /// Prepares `T_0_e` (pen-tip pose in base frame 0) for `model`.
    pub fn new(model: &RobotModel, pose: &Transform, cfg: &IkConfig) -> Result<Self, IkError> {
        Self::prepare(model, pose, cfg, None)
    }

    /// [`ArmPose::new`] for the configurations of one elbow sign (`elbow`,
    /// ±1) only: half the work, the same bits for those configurations.
    /// The other elbow's configurations must not be asked of it.
    pub fn new_for_elbow(
        model: &RobotModel,
        pose: &Transform,
        cfg: &IkConfig,
        elbow: i8,
    ) -> Result<Self, IkError> {
        Self::prepare(model, pose, cfg, Some(elbow))
    }

    /// Both elbow branches, or only `only`'s (copied into both slots).
    fn prepare(
        model: &RobotModel,
        pose: &Transform,
        cfg: &IkConfig,
        only: Option<i8>,
    ) -> Result<Self, IkError> {
        if pose
            .rotation
            .iter()
            .chain(pose.translation.iter())
            .any(|v| !v.is_finite())
        {
            return Err(IkError::NotFinite);
        }
        let dh = model.dh();
        let (d3, d5) = (dh.d3, dh.d5);
        let r07 = pose.rotation;
        // (2.4): frame 7 = pen tip moved back by d_e along z_e
        let w = pose.translation - r07.column(2) * model.tool().length;
        let xsw = w - Vector3::new(0.0, 0.0, dh.d1);
        let l = xsw.norm();
        let reach = d3 + d5;
        if l > reach {
            return Err(IkError::TooFar { distance: l, reach });
        }
        let lim = model.limits();
        let elbow_limit = lim.upper[3].max(-lim.lower[3]).min(PI);
        let q4abs = elbow_angle(l, d3, d5);
        if q4abs > elbow_limit {
            let min = (d3 * d3 + d5 * d5 + 2.0 * d3 * d5 * elbow_limit.cos()).sqrt();
            return Err(IkError::TooClose {
                distance: l,
                min,
                elbow_limit_deg: elbow_limit.to_degrees(),
            });
        }
        if q4abs < cfg.singularity_tolerance {
            return Err(IkError::ElbowSingular {
                q4: q4abs,
                distance: l,
            });
        }
        let off_axis = crate::fastmath::atan2(xsw.x.hypot(xsw.y), xsw.z.abs());
        if off_axis < cfg.shoulder_tolerance {
            return Err(IkError::ShoulderSingular { angle: off_axis });
        }
        let u = xsw / l;
        let usk = skew(&u);
        let branch = |gc4: f64| {
            let q4 = gc4 * q4abs;
            let (s4, c4) = crate::fastmath::sin_cos(q4);
            let r3o = reference_shoulder_sin_cos(&xsw, (s4, c4), d3, d5);
            let ur = u * (u.transpose() * r3o);
            // ψ measured from the GC4 = +1 reference: ψ_thesis = ψ − π for GC4 = −1
            let (a_s, b_s) = (usk * r3o * gc4, (r3o - ur) * gc4);
            let c_s = ur;
            // rot_z(q4), from the sine and cosine already at hand
            let rz = Matrix3::new(c4, -s4, 0.0, s4, c4, 0.0, 0.0, 0.0, 1.0);
            let r34t = (rz * rot_x(FRAC_PI_2)).transpose();
            let wrist = Harmonic::new(
                &(r34t * a_s.transpose() * r07),
                &(r34t * b_s.transpose() * r07),
                &(r34t * c_s.transpose() * r07),
                2,
            );
            ElbowBranch {
                q4,
                shoulder: Harmonic::new(&a_s, &b_s, &c_s, 1),
                wrist,
            }
        };
        let (branches, prepared) = match only {
            None => ([branch(1.0), branch(-1.0)], 0b11),
            Some(e) if e < 0 => {
                let b = branch(-1.0);
                ([b, b], 0b10)
            }
            Some(_) => {
                let b = branch(1.0);
                ([b, b], 0b01)
            }
        };
        Ok(Self {
            branches,
            prepared,
            lower: lim.lower,
            upper: lim.upper,
            singularity_tolerance: cfg.singularity_tolerance,
            shoulder_wrist_distance: l,
        })
    }

    /// |x_sw|, the shoulder–wrist distance (m).
    pub fn shoulder_wrist_distance(&self) -> f64 {
        self.shoulder_wrist_distance
    }

    fn branch(&self, gc: GlobalConfig) -> &ElbowBranch {
        let k = usize::from(gc.elbow < 0);
        debug_assert!(
            self.prepared & (1 << k) != 0,
            "elbow branch {gc} not prepared"
        );
        &self.branches[k]
    }

    /// The joint angles for arm angle `psi` and configuration `gc`, eqs.
    /// (2.15)–(2.22), without any limit check; pivots in (−π, π].
    #[inline]
    pub fn solve(&self, psi: f64, gc: GlobalConfig) -> Joints {
        let (s, c) = crate::fastmath::sin_cos(psi);
        self.solve_sin_cos(s, c, gc)
    }

    /// [`ArmPose::solve`] given `(sin ψ, cos ψ)` (for callers that solve
    /// many poses at the same arm angles); the same bits.
    ///
    /// The angles come from the crate's own `atan2` and `hypot` (module
    /// `fastmath`, Cephes' `atan`):
    /// within 3 ulp of libm's, at a third of glibc's time (its `atan2` was
    /// a tenth of the check's instructions), and the same bits on every
    /// machine (only `+ − × ÷ √`), where libm's may differ between library
    /// versions and CPUs (glibc picks an FMA variant at run time).
    #[inline]
    pub fn solve_sin_cos(&self, s: f64, c: f64, gc: GlobalConfig) -> Joints {
        self.solve_grid(s, c, gc).0
    }

    /// [`ArmPose::solve_sin_cos`] with `|sin q2|` and `|sin q6|` from the
    /// same entries: for the arm-angle plan's grid, which scores the
    /// distance of the hinges from their singularities.
    #[inline]
    pub(crate) fn solve_grid(&self, s: f64, c: f64, gc: GlobalConfig) -> (Joints, [f64; 2]) {
        use crate::fastmath::{atan2, hypot};
        let br = self.branch(gc);
        // only the ten entries the joints need
        let r = |i, j| br.shoulder.at_entry(i, j, s, c);
        let g2 = f64::from(gc.shoulder);
        let g6 = f64::from(gc.wrist);
        let (r01, r11, r21) = (r(0, 1), r(1, 1), r(2, 1));
        let h2 = hypot(r01, r11);
        let q1 = atan2(g2 * r11, g2 * r01);
        let q2 = g2 * atan2(h2, -r21);
        let q3 = atan2(-g2 * r(2, 2), g2 * r(2, 0));
        let w = |i, j| br.wrist.at_entry(i, j, s, c);
        let (w02, w12, w22) = (w(0, 2), w(1, 2), w(2, 2));
        let h6 = hypot(w02, w12);
        let q5 = atan2(-g6 * w12, -g6 * w02);
        let q6 = g6 * atan2(h6, w22);
        let q7 = atan2(-g6 * w(2, 1), g6 * w(2, 0));
        let sines = [h2 / hypot(h2, r21), h6 / hypot(h6, w22)];
        (Joints::from([q1, q2, q3, br.q4, q5, q6, q7]), sines)
    }

    /// Checks a solution against the limits and the hinge singularities.
    pub fn check(&self, q: &Joints) -> Result<(), ConfigError> {
        for joint in [2usize, 4, 6] {
            let angle = q[joint - 1];
            if angle.abs() < self.singularity_tolerance {
                return Err(ConfigError::Singular { joint, angle });
            }
        }
        for i in 0..N_JOINTS {
            let (lower, upper) = (self.lower[i], self.upper[i]);
            if q[i] < lower || q[i] > upper {
                return Err(ConfigError::Limit {
                    joint: i + 1,
                    angle: q[i],
                    lower,
                    upper,
                });
            }
        }
        Ok(())
    }

    /// [`ArmPose::solve`] followed by [`ArmPose::check`].
    pub fn solve_checked(&self, psi: f64, gc: GlobalConfig) -> Result<Joints, ConfigError> {
        let q = self.solve(psi, gc);
        self.check(&q).map(|()| q)
    }

    /// Every global configuration at `psi`, valid or with the reason it is not.
    pub fn solve_all(&self, psi: f64) -> IkSolutions {
        IkSolutions {
            psi,
            results: GlobalConfig::ALL.map(|gc| self.solve_checked(psi, gc)),
        }
    }

    /// The thesis's procedure (2.23)–(2.24): solve for `gc`, then flip the
    /// shoulder, elbow or wrist (`q_i ± π, −q_{i+1}, q_{i+2} ± π` for
    /// i = 1, 3, 5) wherever the pivot `q_i` is outside its limits, and check.
    /// Returns the joints and the configuration they ended in.
    pub fn solve_with_flips(
        &self,
        psi: f64,
        gc: GlobalConfig,
    ) -> Result<(Joints, GlobalConfig), ConfigError> {
        let mut q = self.solve(psi, gc);
        for i in [0usize, 2, 4] {
            let p = if q[i] < self.lower[i] {
                PI
            } else if q[i] > self.upper[i] {
                -PI
            } else {
                continue;
            };
            q[i] = wrap(q[i] + p);
            q[i + 1] = -q[i + 1];
            q[i + 2] = wrap(q[i + 2] + p);
        }
        self.check(&q)?;
        let gc = GlobalConfig::of(&q).expect("checked configurations are not singular");
        Ok((q, gc))
    }

    /// The set of arm angles where configuration `gc` is valid (within all
    /// limits, hinges away from 0), and the joints that block the rest.
    pub fn feasible_arm_angles(&self, gc: GlobalConfig) -> FeasibleArmAngles {
        let br = self.branch(gc);
        let mut blocking = Vec::new();
        let q4 = br.q4;
        if q4 < self.lower[3] || q4 > self.upper[3] {
            return FeasibleArmAngles {
                intervals: Vec::new(),
                blocking_joints: vec![4],
            };
        }
        let mut set = vec![(-PI, PI)];
        for joint in [1usize, 2, 3, 5, 6, 7] {
            let arcs = self.joint_feasible_arcs(gc, joint);
            if !(arcs.len() == 1 && arcs[0].1 - arcs[0].0 >= TAU - 1e-12) {
                blocking.push(joint);
            }
            set = intersect(&set, &arcs);
        }
        FeasibleArmAngles {
            intervals: set,
            blocking_joints: blocking,
        }
    }

    /// Candidate ψ where `joint` may change status, then arcs classified by
    /// their midpoints; returned as disjoint sorted intervals in [−π, π].
    fn joint_feasible_arcs(&self, gc: GlobalConfig, joint: usize) -> Vec<(f64, f64)> {
        let br = self.branch(gc);
        let (lo, hi) = (self.lower[joint - 1], self.upper[joint - 1]);
        let mut cuts: Vec<f64> = Vec::with_capacity(12);
        // (numerator, denominator) entries of the pivots, the cos entry of the hinges
        let (sh, wr) = (&br.shoulder, &br.wrist);
        let hinge_q2 = sh.entry(2, 1, -1.0);
        let hinge_q6 = wr.entry(2, 2, 1.0);
        let pivot = match joint {
            1 => Some((sh.entry(1, 1, 1.0), sh.entry(0, 1, 1.0), hinge_q2)),
            3 => Some((sh.entry(2, 2, -1.0), sh.entry(2, 0, 1.0), hinge_q2)),
            5 => Some((wr.entry(1, 2, -1.0), wr.entry(0, 2, -1.0), hinge_q6)),
            7 => Some((wr.entry(2, 1, -1.0), wr.entry(2, 0, 1.0), hinge_q6)),
            _ => None,
        };
        match pivot {
            Some((n, d, hinge)) => {
                for lim in [lo, hi].into_iter().filter(|v| v.is_finite()) {
                    let (sl, cl) = lim.sin_cos();
                    let k = [
                        n[0] * cl - d[0] * sl,
                        n[1] * cl - d[1] * sl,
                        n[2] * cl - d[2] * sl,
                    ];
                    push_roots(&mut cuts, k);
                }
                push_extremes(&mut cuts, hinge);
            }
            None => {
                let x = if joint == 2 { hinge_q2 } else { hinge_q6 };
                let tol = self.singularity_tolerance;
                for lim in [lo.abs(), hi.abs(), tol] {
                    if lim.is_finite() {
                        push_roots(&mut cuts, [x[0], x[1], x[2] - lim.cos()]);
                    }
                }
                push_extremes(&mut cuts, x);
            }
        }
        let ok = |psi: f64| {
            let q = self.solve(psi, gc)[joint - 1];
            let hinge = joint == 2 || joint == 6;
            q >= lo && q <= hi && !(hinge && q.abs() < self.singularity_tolerance)
        };
        classify_arcs(&mut cuts, ok)
    }
}

/// Wraps an angle into (−π, π].
pub fn wrap(a: f64) -> f64 {
    let w = a.rem_euclid(TAU);
    if w > PI { w - TAU } else { w }
}

/// Angles made continuous along a sequence: each differs from the one
/// before by at most π (no 2π wraps), starting at the first as given.
pub fn unwrap_angles(angles: &[f64]) -> Vec<f64> {
    let mut out: Vec<f64> = Vec::with_capacity(angles.len());
    for &a in angles {
        let v = match out.last() {
            Some(&prev) => prev + wrap(a - prev),
            None => a,
        };
        out.push(v);
    }
    out
}

/// Roots in (−π, π] of `k0 sin ψ + k1 cos ψ + k2 = 0`.
fn push_roots(cuts: &mut Vec<f64>, k: [f64; 3]) {
    let r = k[0].hypot(k[1]);
    if r < 1e-14 {
        return;
    }
    let x = -k[2] / r;
    if x.abs() > 1.0 {
        return;
    }
    let phi = k[1].atan2(k[0]);
    let a = x.asin();
    cuts.push(wrap(a - phi));
    cuts.push(wrap(PI - a - phi));
}

/// Extremes of `k0 sin ψ + k1 cos ψ + k2` (where a hinge is closest to 0 or π).
fn push_extremes(cuts: &mut Vec<f64>, k: [f64; 3]) {
    if k[0].hypot(k[1]) < 1e-14 {
        return;
    }
    let phi = k[1].atan2(k[0]);
    cuts.push(wrap(FRAC_PI_2 - phi));
    cuts.push(wrap(-FRAC_PI_2 - phi));
}

/// Sorts the cut points and keeps the arcs whose midpoint passes `ok`.
fn classify_arcs(cuts: &mut Vec<f64>, ok: impl Fn(f64) -> bool) -> Vec<(f64, f64)> {
    cuts.sort_by(f64::total_cmp);
    cuts.dedup_by(|a, b| (*a - *b).abs() < 1e-15);
    if cuts.is_empty() {
        return if ok(0.0) { vec![(-PI, PI)] } else { Vec::new() };
    }
    let mut out = Vec::with_capacity(cuts.len() + 1);
    let n = cuts.len();
    for i in 0..n {
        let a = cuts[i];
        let b = if i + 1 < n {
            cuts[i + 1]
        } else {
            cuts[0] + TAU
        };
        if ok(wrap(0.5 * (a + b))) {
            if b <= PI {
                out.push((a, b));
            } else {
                out.push((a, PI));
                out.push((-PI, b - TAU));
            }
        }
    }
    out.sort_by(|x, y| x.0.total_cmp(&y.0));
    merge(out)
}

fn merge(arcs: Vec<(f64, f64)>) -> Vec<(f64, f64)> {
    let mut out: Vec<(f64, f64)> = Vec::with_capacity(arcs.len());
    for (a, b) in arcs {
        match out.last_mut() {
            Some(last) if a <= last.1 + 1e-15 => last.1 = last.1.max(b),
            _ => out.push((a, b)),
        }
    }
    out
}

fn intersect(x: &[(f64, f64)], y: &[(f64, f64)]) -> Vec<(f64, f64)> {
    let mut out = Vec::with_capacity(x.len() + y.len());
    let (mut i, mut j) = (0, 0);
    while i < x.len() && j < y.len() {
        let a = x[i].0.max(y[j].0);
        let b = x[i].1.min(y[j].1);
        if a < b {
            out.push((a, b));
        }
        if x[i].1 < y[j].1 {
            i += 1;
        } else {
            j += 1;
        }
    }
    out
}

/// The arm angles where one global configuration is valid.
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct FeasibleArmAngles {
    /// Disjoint intervals [ψ_lo, ψ_hi] ⊂ [−π, π], sorted; an interval ending
    /// at π continues in one starting at −π.
    pub intervals: Vec<(f64, f64)>,
    /// 1-based joints whose limits (or, for 2 and 6, singularity) block some ψ.
    pub blocking_joints: Vec<usize>,
}

impl FeasibleArmAngles {
    /// Whether ψ is feasible.
    pub fn contains(&self, psi: f64) -> bool {
        let p = wrap(psi);
        self.intervals.iter().any(|&(a, b)| p >= a && p <= b)
    }

    /// The feasible ψ nearest to `psi` (circular distance), moved `inset`
    /// into its interval (at most to the interval's middle); `None` if empty.
    pub fn nearest(&self, psi: f64, inset: f64) -> Option<f64> {
        let p = wrap(psi);
        let mut best: Option<(f64, f64)> = None;
        for &(a, b) in &self.intervals {
            let half = 0.5 * (b - a);
            let d = inset.min(half);
            let cand = if p >= a + d && p <= b - d {
                p
            } else if circ_dist(p, a) <= circ_dist(p, b) {
                a + d
            } else {
                b - d
            };
            let dist = circ_dist(p, cand);
            if best.is_none_or(|(bd, _)| dist < bd) {
                best = Some((dist, cand));
            }
        }
        best.map(|(_, c)| c)
    }

    /// Total measure of the feasible set (rad).
    pub fn measure(&self) -> f64 {
        self.intervals.iter().map(|(a, b)| b - a).sum()
    }
}

/// Circular distance between two angles.
pub fn circ_dist(a: f64, b: f64) -> f64 {
    wrap(a - b).abs()
}

/// The solutions of every global configuration at one arm angle.
#[derive(Clone, Debug)]
pub struct IkSolutions {
    /// The arm angle (rad).
    pub psi: f64,
    /// Per [`GlobalConfig::ALL`] entry: the joints, or why not.
    pub results: [Result<Joints, ConfigError>; 8],
}

impl IkSolutions {
    /// The valid ones.
    pub fn valid(&self) -> impl Iterator<Item = (GlobalConfig, Joints)> + '_ {
        GlobalConfig::ALL
            .iter()
            .zip(self.results.iter())
            .filter_map(|(gc, r)| r.as_ref().ok().map(|q| (*gc, *q)))
    }
}

/// Every valid global configuration for pen-tip pose `T_0_e` at arm angle ψ
/// (2.1.2); an error names why none exists.
pub fn ik(
    model: &RobotModel,
    pose: &Transform,
    psi: f64,
    cfg: &IkConfig,
) -> Result<IkSolutions, IkError> {
    let arm = ArmPose::new(model, pose, cfg)?;
    let sols = arm.solve_all(psi);
    if sols.valid().next().is_none() {
        let reasons: Vec<String> = GlobalConfig::ALL
            .iter()
            .zip(sols.results.iter())
            .filter_map(|(gc, r)| r.as_ref().err().map(|e| format!("{gc} {e}")))
            .collect();
        return Err(IkError::NoValidConfiguration {
            psi,
            reasons: reasons.join("; "),
        });
    }
    Ok(sols)
}

/// The arm angle ψ of configuration `q`: the angle about `x_sw` from the
/// reference plane (virtual arm q3 = 0, elbow sign +) to the arm plane S-E-W.
pub fn arm_angle(model: &RobotModel, q: &Joints) -> f64 {
    let dh = model.dh();
    let frames = model.dh_frames(q);
    let s = Vector3::new(0.0, 0.0, dh.d1);
    let e = frames[2].translation - s;
    let xsw = frames[6].translation - s;
    let u = xsw.normalize();
    let q4 = elbow_angle(xsw.norm(), dh.d3, dh.d5);
    let e0 = reference_shoulder(&xsw, q4, dh.d3, dh.d5).column(1) * (-dh.d3);
    let e0p = e0 - u * u.dot(&e0);
    let ep = e - u * u.dot(&e);
    u.dot(&e0p.cross(&ep)).atan2(e0p.dot(&ep))
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::spatial::rot_z;

    fn arm() -> RobotModel {
        RobotModel::iiwa14()
    }

    #[test]
    fn r03_matches_dh_frames() {
        let m = arm();
        let q = Joints::from([0.4, -1.1, 2.0, 0.3, 0.0, 0.0, 0.0]);
        let r = m.dh_frames(&q)[2].rotation;
        assert!((r - r03(q[0], q[1], q[2])).norm() < 1e-14);
    }

    #[test]
    fn round_trip_and_every_configuration_at_same_elbow() {
        let m = arm();
        let q = Joints::from([0.4, -1.1, 0.9, 1.3, -0.7, 0.8, 2.0]);
        let pose = m.tool_pose(&q);
        let psi = arm_angle(&m, &q);
        let gc = GlobalConfig::of(&q).unwrap();
        let a = ArmPose::new(&m, &pose, &IkConfig::default()).unwrap();
        let back = a.solve(psi, gc);
        assert!((back - q).norm() < 1e-12, "{back:?} vs {q:?}");
        let elbow = m.dh_frames(&q)[2].translation;
        for gc in GlobalConfig::ALL {
            let qq = a.solve(psi, gc);
            let (dp, dr) = m.tool_pose(&qq).distance(&pose);
            assert!(dp < 1e-12 && dr < 1e-12, "{gc}: {dp} {dr}");
            assert!(
                (m.dh_frames(&qq)[2].translation - elbow).norm() < 1e-12,
                "{gc}"
            );
            assert!((arm_angle(&m, &qq) - psi).abs() < 1e-12);
        }
    }

    #[test]
    fn out_of_reach_names_the_distance() {
        let m = arm();
        let far = Transform::from_translation(Vector3::new(1.2, 0.0, 0.6));
        assert!(matches!(
            ArmPose::new(&m, &far, &IkConfig::default()),
            Err(IkError::TooFar { .. })
        ));
        // pen pointing up right above the shoulder: wrist 0.1 m from it
        let near = Transform::from_translation(Vector3::new(0.1, 0.0, 0.36 + 0.276));
        let e = ArmPose::new(&m, &near, &IkConfig::default()).unwrap_err();
        match e {
            IkError::TooClose { distance, min, .. } => {
                assert!((distance - 0.1).abs() < 1e-12);
                assert!((min - 0.41037).abs() < 1e-4);
            }
            other => panic!("{other}"),
        }
    }

    #[test]
    fn wrist_on_joint_1_axis_is_a_shoulder_singularity() {
        let m = arm();
        let up = Transform::from_translation(Vector3::new(0.0, 0.0, 0.36 + 0.6 + 0.276));
        assert!(matches!(
            ArmPose::new(&m, &up, &IkConfig::default()),
            Err(IkError::ShoulderSingular { .. })
        ));
    }

    /// Eqs. (2.15)–(2.22) with libm's `atan2` and `hypot`: the reference
    /// for [`ArmPose::solve_sin_cos`].
    fn solve_by_libm(a: &ArmPose, s: f64, c: f64, gc: GlobalConfig) -> Joints {
        let br = a.branch(gc);
        let r = |i, j| br.shoulder.at_entry(i, j, s, c);
        let (g2, g6) = (f64::from(gc.shoulder), f64::from(gc.wrist));
        let (r01, r11, r21) = (r(0, 1), r(1, 1), r(2, 1));
        let w = |i, j| br.wrist.at_entry(i, j, s, c);
        let (w02, w12) = (w(0, 2), w(1, 2));
        Joints::from([
            (g2 * r11).atan2(g2 * r01),
            g2 * r01.hypot(r11).atan2(-r21),
            (-g2 * r(2, 2)).atan2(g2 * r(2, 0)),
            br.q4,
            (-g6 * w12).atan2(-g6 * w02),
            g6 * w02.hypot(w12).atan2(w(2, 2)),
            (-g6 * w(2, 1)).atan2(g6 * w(2, 0)),
        ])
    }

    #[test]
    fn the_solve_is_libms_within_a_few_ulp_and_the_grid_sines_are_the_hinges() {
        let m = arm();
        let q = Joints::from([0.4, -1.1, 0.9, 1.3, -0.7, 0.8, 2.0]);
        let a = ArmPose::new(&m, &m.tool_pose(&q), &IkConfig::default()).unwrap();
        for k in 0..720 {
            let (s, c) = (-PI + TAU * f64::from(k) / 720.0).sin_cos();
            for gc in GlobalConfig::ALL {
                let (fast, sines) = a.solve_grid(s, c, gc);
                assert_eq!(fast, a.solve_sin_cos(s, c, gc));
                let exact = solve_by_libm(&a, s, c, gc);
                for i in 0..N_JOINTS {
                    assert!((fast[i] - exact[i]).abs() <= 2e-15, "{gc} joint {}", i + 1);
                }
                for (sine, j) in sines.into_iter().zip([1, 5]) {
                    assert!((sine - exact[j].sin().abs()).abs() <= 1e-15, "{gc} {j}");
                }
            }
        }
    }

    #[test]
    fn the_sine_cosine_forms_are_the_same_bits() {
        let q4 = 1.234_f64;
        let (s4, c4) = q4.sin_cos();
        assert_eq!(
            rot_z(q4),
            Matrix3::new(c4, -s4, 0.0, s4, c4, 0.0, 0.0, 0.0, 1.0)
        );
        assert_eq!(0.0f64.sin_cos(), (0.0, 1.0));
        assert_eq!(
            r03(0.3, -1.2, 0.0),
            r03_sin_cos(0.3f64.sin_cos(), (-1.2f64).sin_cos(), (0.0, 1.0))
        );
    }

    #[test]
    fn an_arm_pose_is_compact() {
        // the tracker and the check prepare one per pose, millions a plan
        assert!(std::mem::size_of::<ArmPose>() <= 640);
    }

    #[test]
    fn intervals_agree_with_pointwise_checks() {
        let m = arm();
        let q = Joints::from([2.6, 1.0, -2.3, -1.6, 2.5, -1.8, 0.2]);
        let pose = m.tool_pose(&q);
        let a = ArmPose::new(&m, &pose, &IkConfig::default()).unwrap();
        for gc in GlobalConfig::ALL {
            let f = a.feasible_arm_angles(gc);
            for k in 0..2000 {
                let psi = -PI + TAU * (k as f64 + 0.5) / 2000.0;
                let valid = a.solve_checked(psi, gc).is_ok();
                // skip samples within 1e-9 of a boundary
                let near_edge = f
                    .intervals
                    .iter()
                    .any(|&(lo, hi)| (psi - lo).abs() < 1e-9 || (psi - hi).abs() < 1e-9);
                if !near_edge {
                    assert_eq!(valid, f.contains(psi), "{gc} ψ = {psi}: {:?}", f.intervals);
                }
            }
        }
    }
}
