//! The frame tree of one log row (`foxglove.FrameTransforms`).

use foxglove::messages::{FrameTransform, FrameTransforms, Quaternion, Vector3 as FgVector3};
use nalgebra::{Isometry3, Rotation3, UnitQuaternion, Vector3};
use robodraw_runtime::{Joints, RobotModel, Transform};

use crate::{LogRow, LoggedPose};

/// The robot base, the root of the tree.
pub const WORLD: &str = "world";
/// The links, by the URDF's names.
pub const LINKS: [&str; 7] = [
    "iiwa_link_1",
    "iiwa_link_2",
    "iiwa_link_3",
    "iiwa_link_4",
    "iiwa_link_5",
    "iiwa_link_6",
    "iiwa_link_7",
];

struct Frame<'a> {
    parent: &'a str,
    child: &'a str,
    rotation: UnitQuaternion<f64>,
    translation: Vector3<f64>,
}

impl Frame<'_> {
    fn message(&self, t_s: f64) -> FrameTransform {
        let (r, p) = (&self.rotation, &self.translation);
        FrameTransform {
            timestamp: Some(super::stamp(t_s)),
            parent_frame_id: self.parent.into(),
            child_frame_id: self.child.into(),
            translation: Some(FgVector3 {
                x: p.x,
                y: p.y,
                z: p.z,
            }),
            rotation: Some(Quaternion {
                x: r.i,
                y: r.j,
                z: r.k,
                w: r.w,
            }),
        }
    }
}

fn quaternion(t: &Transform) -> UnitQuaternion<f64> {
    UnitQuaternion::from_rotation_matrix(&Rotation3::from_matrix_unchecked(t.rotation))
}

fn logged(p: &LoggedPose) -> UnitQuaternion<f64> {
    let [w, x, y, z] = p.q;
    UnitQuaternion::new_normalize(nalgebra::Quaternion::new(w, x, y, z))
}

/// Every frame at `row`: the links and the pen by the nominal model at the
/// encoder angles (each relative to its parent), the true, desired and
/// estimated pen and both object poses relative to `world`.
pub fn transforms(
    model: &RobotModel,
    row: &LogRow,
    object_measured: &Isometry3<f64>,
    object_true: &Isometry3<f64>,
) -> FrameTransforms {
    let q = Joints::from(row.q);
    let links = model.link_frames(&q);
    let tool = model.tool_pose(&q);
    let mut frames = Vec::with_capacity(14);
    let mut parent_pose = Transform::IDENTITY;
    for (i, link) in links.iter().enumerate() {
        let rel = parent_pose.inverse().compose(link);
        frames.push(Frame {
            parent: if i == 0 { WORLD } else { LINKS[i - 1] },
            child: LINKS[i],
            rotation: quaternion(&rel),
            translation: rel.translation,
        });
        parent_pose = *link;
    }
    let pen = parent_pose.inverse().compose(&tool);
    frames.push(Frame {
        parent: LINKS[6],
        child: "pen",
        rotation: quaternion(&pen),
        translation: pen.translation,
    });
    let world = |child, rotation, translation| Frame {
        parent: WORLD,
        child,
        rotation,
        translation,
    };
    frames.push(world(
        "pen_true",
        logged(&row.pen_true),
        row.pen_true.p.into(),
    ));
    frames.push(world(
        "pen_desired",
        logged(&row.pen_desired),
        row.pen_desired.p.into(),
    ));
    frames.push(world(
        "pen_estimate",
        quaternion(&tool),
        row.pen_controlled.into(),
    ));
    for (child, pose) in [
        ("object_measured", object_measured),
        ("object_true", object_true),
    ] {
        frames.push(world(child, pose.rotation, pose.translation.vector));
    }
    FrameTransforms {
        transforms: frames.iter().map(|f| f.message(row.t)).collect(),
    }
}
