//! URDF loading: any serial chain of seven revolute joints, reduced at load
//! time to the canonical form the fast algorithms run on.
//!
//! Design: the URDF is parsed with `urdf-rs`, the root link is found (the one
//! link that is no joint's child) and the tree is walked from it. Fixed joints
//! are merged: their child links add their inertia to the moving body they
//! hang from and become [`NamedFrame`]s (e.g. the flange `iiwa_link_ee_kuka`).
//! Every movable joint `i` gets a *canonical frame*: the URDF joint frame
//! rotated so that the joint axis is its local `z`. The fixed transform from
//! the canonical frame of body `i−1` to that of body `i` at `q_i = 0` is
//! stored once, and the link inertia is re-expressed in the canonical frame,
//! so at run time a joint is always `X_i · Rz(q_i)` (see `spatial`).
//! Side branches without movable joints (sensor frames, tool links) are
//! allowed; two movable branches from one body are rejected.
//!
//! The built-in robot is [`IIWA14_URDF`]: Drake's iiwa 14 joint origins and
//! inertials verbatim (notes/robot.md §1.3 A) with KUKA's limits (§1.2).

use crate::spatial::{SpatialInertia, Transform, rotation_z_to};
use nalgebra::{Matrix3, Vector3};
use schemars::JsonSchema;
use serde::{Deserialize, Serialize};
use std::collections::BTreeMap;

/// The built-in KUKA LBR iiwa 14 R820 description.
pub const IIWA14_URDF: &str = include_str!("iiwa14.urdf");

/// Number of joints of the arms this runtime models.
pub const N_JOINTS: usize = 7;

/// Per-joint limits, in joint order (rad, rad/s, N m).
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize, JsonSchema)]
pub struct JointLimits {
    /// Lower position limit (rad).
    pub lower: [f64; N_JOINTS],
    /// Upper position limit (rad).
    pub upper: [f64; N_JOINTS],
    /// Velocity limit, symmetric (rad/s).
    pub velocity: [f64; N_JOINTS],
    /// Torque limit, symmetric (N m).
    pub effort: [f64; N_JOINTS],
}

/// A URDF link frame, fixed to one moving body of the chain.
#[derive(Clone, Debug, PartialEq)]
pub struct NamedFrame {
    /// The URDF link name.
    pub name: String,
    /// 0 for the base, `i` for the body moved by joint `i`.
    pub body: usize,
    /// `T_body_link`: the link frame in the body's canonical frame.
    pub offset: Transform,
}

/// A serial revolute chain in canonical form (every joint about its local z).
#[derive(Clone, Debug)]
pub struct Chain {
    /// The URDF robot name.
    pub name: String,
    /// URDF joint names, base to tip.
    pub joint_names: [String; N_JOINTS],
    /// `X_i`: canonical frame of body `i` at `q_i = 0` in the canonical frame
    /// of body `i−1` (body 0 = the URDF root link frame).
    pub joints: [Transform; N_JOINTS],
    /// Inertia of body `i` (merged fixed children included) in its canonical frame.
    pub links: [SpatialInertia; N_JOINTS],
    /// Joint limits from the URDF `<limit>` elements.
    pub limits: JointLimits,
    /// Every URDF link as a frame on its body, in URDF order.
    pub frames: Vec<NamedFrame>,
}

/// Why a URDF cannot be used as a robot model.
#[derive(Debug, thiserror::Error, PartialEq)]
pub enum UrdfError {
    /// The XML or the URDF schema is broken.
    #[error("URDF does not parse: {0}")]
    Parse(String),
    /// No link is free of a parent joint.
    #[error("URDF has no root link: every link is some joint's child (a loop?)")]
    NoRoot,
    /// More than one link has no parent.
    #[error("URDF has several root links ({0}); a serial chain has exactly one")]
    ManyRoots(String),
    /// A joint refers to a link that does not exist.
    #[error("joint `{joint}` names link `{link}`, which the URDF does not define")]
    UnknownLink {
        /// Joint name.
        joint: String,
        /// The missing link.
        link: String,
    },
    /// Prismatic, floating, planar or spherical joints.
    #[error(
        "joint `{joint}` is of type {kind}; only revolute, continuous and fixed joints are supported"
    )]
    UnsupportedJoint {
        /// Joint name.
        joint: String,
        /// Its URDF type.
        kind: String,
    },
    /// A body carries two movable subtrees.
    #[error(
        "joints `{first}` and `{second}` both continue the chain from one body; only serial chains are supported"
    )]
    Branching {
        /// The first movable joint found.
        first: String,
        /// The second one.
        second: String,
    },
    /// The chain does not have seven movable joints.
    #[error("URDF chain has {found} revolute joints ({names}); the robot model needs exactly 7")]
    JointCount {
        /// Movable joints found.
        found: usize,
        /// Their names.
        names: String,
    },
    /// A joint axis of zero length.
    #[error("joint `{joint}` has a zero-length axis; give <axis xyz=\"0 0 1\"/> or similar")]
    ZeroAxis {
        /// Joint name.
        joint: String,
    },
    /// Missing or inconsistent `<limit>`.
    #[error("joint `{joint}`: {what}; give <limit lower upper effort velocity> in rad, N m, rad/s")]
    BadLimit {
        /// Joint name.
        joint: String,
        /// What is wrong.
        what: String,
    },
    /// Negative or non-finite mass or inertia.
    #[error("link `{link}`: {what}")]
    BadInertial {
        /// Link name.
        link: String,
        /// What is wrong.
        what: String,
    },
}

/// Parses a URDF and reduces its serial revolute chain to canonical form.
pub fn load_chain(urdf: &str) -> Result<Chain, UrdfError> {
    let robot = urdf_rs::read_from_string(urdf).map_err(|e| UrdfError::Parse(e.to_string()))?;
    let links: BTreeMap<&str, &urdf_rs::Link> =
        robot.links.iter().map(|l| (l.name.as_str(), l)).collect();
    for j in &robot.joints {
        for link in [&j.parent.link, &j.child.link] {
            if !links.contains_key(link.as_str()) {
                return Err(UrdfError::UnknownLink {
                    joint: j.name.clone(),
                    link: link.clone(),
                });
            }
        }
    }
    let root = find_root(&robot)?;
    let mut walk = Walk {
        robot: &robot,
        links: &links,
        bodies: vec![Body::default()],
        frames: Vec::new(),
    };
    walk.visit(root, 0, Transform::IDENTITY)?;
    walk.finish(&robot.name)
}

fn find_root(robot: &urdf_rs::Robot) -> Result<&str, UrdfError> {
    let roots: Vec<&str> = robot
        .links
        .iter()
        .map(|l| l.name.as_str())
        .filter(|name| !robot.joints.iter().any(|j| j.child.link == *name))
        .collect();
    match roots.as_slice() {
        [] => Err(UrdfError::NoRoot),
        [one] => Ok(one),
        many => Err(UrdfError::ManyRoots(many.join(", "))),
    }
}

#[derive(Default)]
struct Body {
    joint: Option<(String, Transform, JointLimitsOne)>,
    inertia: Option<SpatialInertia>,
    child_joint: Option<String>,
}

#[derive(Clone, Copy)]
struct JointLimitsOne {
    lower: f64,
    upper: f64,
    velocity: f64,
    effort: f64,
}

struct Walk<'a> {
    robot: &'a urdf_rs::Robot,
    links: &'a BTreeMap<&'a str, &'a urdf_rs::Link>,
    bodies: Vec<Body>,
    frames: Vec<NamedFrame>,
}

impl Walk<'_> {
    /// Visits `link`, rigidly attached to `body` at `T_body_link = offset`.
    fn visit(&mut self, link: &str, body: usize, offset: Transform) -> Result<(), UrdfError> {
        let l = self.links[link];
        let inertia = link_inertia(l)?.transformed(&offset);
        let acc = self.bodies[body]
            .inertia
            .get_or_insert(SpatialInertia::ZERO);
        *acc = acc.add(&inertia);
        self.frames.push(NamedFrame {
            name: link.to_string(),
            body,
            offset,
        });
        let robot = self.robot;
        for j in robot.joints.iter().filter(|j| j.parent.link == link) {
            let origin = Transform::from_xyz_rpy(j.origin.xyz.0, j.origin.rpy.0);
            let at = offset.compose(&origin);
            match j.joint_type {
                urdf_rs::JointType::Fixed => self.visit(&j.child.link, body, at)?,
                urdf_rs::JointType::Revolute | urdf_rs::JointType::Continuous => {
                    if let Some(first) = &self.bodies[body].child_joint {
                        return Err(UrdfError::Branching {
                            first: first.clone(),
                            second: j.name.clone(),
                        });
                    }
                    self.bodies[body].child_joint = Some(j.name.clone());
                    let axis = Vector3::from(j.axis.xyz.0);
                    if axis.norm() < 1e-12 {
                        return Err(UrdfError::ZeroAxis {
                            joint: j.name.clone(),
                        });
                    }
                    let ra = rotation_z_to(&axis);
                    let fixed = at.compose(&Transform::from_rotation(ra));
                    let limits = joint_limits(j)?;
                    self.bodies.push(Body {
                        joint: Some((j.name.clone(), fixed, limits)),
                        ..Body::default()
                    });
                    let nb = self.bodies.len() - 1;
                    // the child link frame is the joint frame; in the canonical
                    // frame (joint frame · Ra) it sits at Raᵀ
                    self.visit(&j.child.link, nb, Transform::from_rotation(ra.transpose()))?;
                }
                ref other => {
                    return Err(UrdfError::UnsupportedJoint {
                        joint: j.name.clone(),
                        kind: format!("{other:?}").to_lowercase(),
                    });
                }
            }
        }
        Ok(())
    }

    fn finish(self, name: &str) -> Result<Chain, UrdfError> {
        let moving: Vec<&Body> = self.bodies.iter().skip(1).collect();
        if moving.len() != N_JOINTS {
            let names: Vec<&str> = moving
                .iter()
                .filter_map(|b| b.joint.as_ref().map(|j| j.0.as_str()))
                .collect();
            return Err(UrdfError::JointCount {
                found: moving.len(),
                names: names.join(", "),
            });
        }
        let mut chain = Chain {
            name: name.to_string(),
            joint_names: Default::default(),
            joints: [Transform::IDENTITY; N_JOINTS],
            links: [SpatialInertia::ZERO; N_JOINTS],
            limits: JointLimits {
                lower: [0.0; N_JOINTS],
                upper: [0.0; N_JOINTS],
                velocity: [0.0; N_JOINTS],
                effort: [0.0; N_JOINTS],
            },
            frames: self.frames,
        };
        for (i, b) in moving.iter().enumerate() {
            let (jn, x, lim) = b.joint.as_ref().expect("moving bodies have a joint");
            chain.joint_names[i] = jn.clone();
            chain.joints[i] = *x;
            chain.links[i] = b.inertia.unwrap_or(SpatialInertia::ZERO);
            chain.limits.lower[i] = lim.lower;
            chain.limits.upper[i] = lim.upper;
            chain.limits.velocity[i] = lim.velocity;
            chain.limits.effort[i] = lim.effort;
        }
        Ok(chain)
    }
}

fn joint_limits(j: &urdf_rs::Joint) -> Result<JointLimitsOne, UrdfError> {
    let l = &j.limit;
    let bad = |what: String| UrdfError::BadLimit {
        joint: j.name.clone(),
        what,
    };
    let (lower, upper) = if j.joint_type == urdf_rs::JointType::Continuous {
        (-f64::INFINITY, f64::INFINITY)
    } else {
        (l.lower, l.upper)
    };
    if lower.is_nan() || upper.is_nan() || lower >= upper {
        return Err(bad(format!(
            "position limits lower = {lower}, upper = {upper} do not span a range"
        )));
    }
    if l.velocity.is_nan() || l.velocity <= 0.0 {
        return Err(bad(format!(
            "velocity limit {} is not positive",
            l.velocity
        )));
    }
    if l.effort.is_nan() || l.effort <= 0.0 {
        return Err(bad(format!("effort limit {} is not positive", l.effort)));
    }
    Ok(JointLimitsOne {
        lower,
        upper,
        velocity: l.velocity,
        effort: l.effort,
    })
}

fn link_inertia(l: &urdf_rs::Link) -> Result<SpatialInertia, UrdfError> {
    let i = &l.inertial;
    let m = i.mass.value;
    let bad = |what: String| UrdfError::BadInertial {
        link: l.name.clone(),
        what,
    };
    if !(m.is_finite() && m >= 0.0) {
        return Err(bad(format!("mass {m} must be finite and ≥ 0 kg")));
    }
    let t = &i.inertia;
    let ic = Matrix3::new(
        t.ixx, t.ixy, t.ixz, t.ixy, t.iyy, t.iyz, t.ixz, t.iyz, t.izz,
    );
    if ic.iter().any(|v| !v.is_finite()) {
        return Err(bad("inertia has a non-finite entry".into()));
    }
    let eig = ic.symmetric_eigenvalues();
    if eig.iter().any(|&e| e < -1e-12) {
        return Err(bad(format!(
            "inertia about the centre of mass is not positive semi-definite (eigenvalues {:.3e}, {:.3e}, {:.3e})",
            eig[0], eig[1], eig[2]
        )));
    }
    let origin = Transform::from_xyz_rpy(i.origin.xyz.0, i.origin.rpy.0);
    let ic_link = origin.rotation * ic * origin.rotation.transpose();
    Ok(SpatialInertia::from_com(m, origin.translation, ic_link))
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn builtin_iiwa14_loads_as_seven_joint_chain() {
        let c = load_chain(IIWA14_URDF).unwrap();
        assert_eq!(c.joint_names[0], "iiwa_joint_1");
        assert_eq!(c.joint_names[6], "iiwa_joint_7");
        let total: f64 = c.links.iter().map(|l| l.mass).sum();
        assert!((total - 25.61).abs() < 1e-12, "links 1–7 weigh {total} kg");
        assert!((c.limits.effort[0] - 320.0).abs() < 1e-12);
        assert!((c.limits.upper[6].to_degrees() - 175.0).abs() < 1e-9);
        let flange = c
            .frames
            .iter()
            .find(|f| f.name == "iiwa_link_ee_kuka")
            .unwrap();
        assert_eq!(flange.body, 7);
        assert!((flange.offset.translation - Vector3::new(0.0, 0.0, 0.045)).norm() < 1e-15);
    }

    #[test]
    fn prismatic_joint_is_rejected_by_name() {
        let urdf = IIWA14_URDF.replacen(
            "name=\"iiwa_joint_3\" type=\"revolute\"",
            "name=\"iiwa_joint_3\" type=\"prismatic\"",
            1,
        );
        let e = load_chain(&urdf).unwrap_err();
        assert!(
            matches!(e, UrdfError::UnsupportedJoint { ref joint, .. } if joint == "iiwa_joint_3")
        );
    }

    #[test]
    fn wrong_joint_count_is_reported() {
        let urdf = IIWA14_URDF.replacen(
            "name=\"iiwa_joint_7\" type=\"revolute\"",
            "name=\"iiwa_joint_7\" type=\"fixed\"",
            1,
        );
        let e = load_chain(&urdf).unwrap_err();
        assert!(matches!(e, UrdfError::JointCount { found: 6, .. }), "{e}");
    }

    #[test]
    fn broken_xml_is_a_parse_error() {
        assert!(matches!(
            load_chain("<robot name=\"x\"><link"),
            Err(UrdfError::Parse(_))
        ));
    }

    #[test]
    fn negative_mass_names_the_link() {
        let urdf = IIWA14_URDF.replacen("<mass value=\"3.5\"/>", "<mass value=\"-3.5\"/>", 1);
        let e = load_chain(&urdf).unwrap_err();
        assert!(
            matches!(e, UrdfError::BadInertial { ref link, .. } if link == "iiwa_link_3"),
            "{e}"
        );
    }
}
