//! The robot model: the canonical chain in the thesis base frame 0, the DH
//! table 2.1 it agrees with, the pen tool and the mounting.
//!
//! Design:
//! - **Frames.** The user-facing base frame `0` is DH frame 0 of table 2.1
//!   (α = π/2, −π/2, −π/2, π/2, π/2, −π/2, 0; a = 0; d1, d3, d5). It is derived
//!   from the URDF at load time: `z0` is joint 1's axis, `y0 = −` joint 2's
//!   axis at q = 0 (because α1 = +π/2), the origin lies on axis 1 at the URDF
//!   root's height, and d1, d3, d5 are the distances base→shoulder→elbow→wrist
//!   found by intersecting the joint axes. For the built-in iiwa this is the
//!   Drake base rotated by π about z. Every canonical link frame then differs
//!   from its DH frame by a constant transform, checked at load time on a set
//!   of configurations: "DH FK equals URDF FK" is an identity.
//! - **Frame 7 and the tool.** Table 2.1 puts frame 7 with d7 = 0, i.e. at the
//!   wrist centre W (eq. 2.6 computes `p_0^7` as the wrist point); the flange
//!   is 0.126 m further along z7. The pen tip is `T_7^e = Trans_z(d_e)` with
//!   d_e = 0.276 m (table A.1) measured from frame 7, so the pen protrudes
//!   d_e − 0.126 m = 0.150 m past the flange. [`Tool::from_flange`] converts a
//!   length measured from the flange.
//! - **Mounting** sets the gravity vector in frame 0 (floor: −z; ceiling, as in
//!   the thesis cell: +z, eq. 2.34).
//! - **Kinematics** (2.3), (2.25)–(2.28): one forward pass gives every link
//!   frame; a joint's axis is the z column of its frame, so the geometric
//!   Jacobian of any point of body k has columns `[z_j × (p − o_j); z_j]`,
//!   j ≤ k (linear part first, as in eq. 2.25). `J̇q̇` comes from a forward
//!   acceleration pass with q̈ = 0. Fixed-size nalgebra types, no allocation.

use crate::spatial::{JointFrame, SpatialInertia, Transform, rot_x, rot_z};
use crate::urdf::{Chain, JointLimits, N_JOINTS, NamedFrame, UrdfError, load_chain};
use nalgebra::{Matrix3, SMatrix, SVector, Vector3, Vector6};
use schemars::JsonSchema;
use serde::{Deserialize, Serialize};
use std::f64::consts::FRAC_PI_2;

/// A joint-space vector (rad, rad/s, rad/s², N m).
pub type Joints = SVector<f64, N_JOINTS>;
/// A joint-space matrix (mass matrix, Coriolis matrix).
pub type JointMatrix = SMatrix<f64, N_JOINTS, N_JOINTS>;
/// A geometric Jacobian, rows `[v; ω]` (eq. 2.25).
pub type Jacobian = SMatrix<f64, 6, N_JOINTS>;

/// Standard gravity used for the mounts (m/s²) (the thesis's g).
pub const STANDARD_GRAVITY: f64 = 9.81;

/// Twist angles α_i of table 2.1.
pub const DH_ALPHA: [f64; N_JOINTS] = [
    FRAC_PI_2, -FRAC_PI_2, -FRAC_PI_2, FRAC_PI_2, FRAC_PI_2, -FRAC_PI_2, 0.0,
];

/// Distance from DH frame 7 (wrist centre) to the iiwa flange along z7 (m).
pub const IIWA_WRIST_TO_FLANGE: f64 = 0.126;

/// How the robot is mounted: the direction of gravity in base frame 0.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize, Default, JsonSchema)]
pub enum Mount {
    /// Standing on the floor: g along −z of the base.
    #[default]
    Floor,
    /// Hanging from the ceiling (the thesis cell): g along +z of the base, eq. (2.34).
    Ceiling,
    /// Any gravity acceleration vector in base frame 0 (m/s²).
    Custom([f64; 3]),
}

impl Mount {
    /// Gravity acceleration in base frame 0 (m/s²).
    pub fn gravity(&self) -> Vector3<f64> {
        match self {
            Mount::Floor => Vector3::new(0.0, 0.0, -STANDARD_GRAVITY),
            Mount::Ceiling => Vector3::new(0.0, 0.0, STANDARD_GRAVITY),
            Mount::Custom(g) => Vector3::from(*g),
        }
    }
}

/// The pen: a tool frame `T_7^e = Trans_z(d_e)` (table 2.1, row e).
///
/// The tool mass is optional: when non-zero it is added to link 7 as a point
/// mass on z7 at `com_distance` from frame 7 (a pen holder is light and
/// slender; a point mass is the honest amount of detail we know).
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize, JsonSchema)]
pub struct Tool {
    /// d_e: distance from DH frame 7 (the wrist centre) to the pen tip along z7 (m).
    pub length: f64,
    /// Tool mass (kg); 0 ignores the tool in the dynamics.
    pub mass: f64,
    /// Distance of the tool's centre of mass from frame 7 along z7 (m).
    pub com_distance: f64,
}

impl Default for Tool {
    /// The thesis pen: d_e = 0.276 m (table A.1), massless.
    fn default() -> Self {
        Self {
            length: 0.276,
            mass: 0.0,
            com_distance: 0.0,
        }
    }
}

impl Tool {
    /// A massless tool whose tip is `length_past_flange` beyond the iiwa flange.
    pub fn from_flange(length_past_flange: f64) -> Self {
        Self {
            length: IIWA_WRIST_TO_FLANGE + length_past_flange,
            ..Self::default()
        }
    }
}

/// The S-R-S link lengths of table A.1 (m).
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize, JsonSchema)]
pub struct DhParameters {
    /// Base to shoulder, d1.
    pub d1: f64,
    /// Shoulder to elbow, d3.
    pub d3: f64,
    /// Elbow to wrist, d5.
    pub d5: f64,
}

impl DhParameters {
    /// d_i of table 2.1 in joint order.
    pub fn d(&self) -> [f64; N_JOINTS] {
        [self.d1, 0.0, self.d3, 0.0, self.d5, 0.0, 0.0]
    }
}

/// Why a URDF does not make a robot model.
#[derive(Debug, thiserror::Error, PartialEq)]
pub enum ModelError {
    /// The URDF itself is unusable.
    #[error(transparent)]
    Urdf(#[from] UrdfError),
    /// The chain is not a spherical-revolute-spherical arm.
    #[error("not an S-R-S arm: {0}")]
    NotSrs(String),
    /// The chain is S-R-S but its joint zeros or signs differ from table 2.1.
    #[error(
        "the URDF chain does not match the DH convention of thesis table 2.1 (frame {frame} differs by {error:.3e} at q = {q:?}); joint zeros or axis signs differ"
    )]
    DhMismatch {
        /// DH frame index 1..=7.
        frame: usize,
        /// Largest deviation (m or rad).
        error: f64,
        /// The configuration where it was found.
        q: [f64; N_JOINTS],
    },
    /// A tool or mount parameter is not usable.
    #[error("{0}")]
    BadParameter(String),
}

/// A 7-joint serial revolute robot in canonical form, in base frame 0.
#[derive(Clone, Debug)]
pub struct RobotModel {
    pub(crate) name: String,
    pub(crate) joint_names: [String; N_JOINTS],
    /// `X_i`: canonical frame i at q_i = 0 in canonical frame i−1 (frame 0 =
    /// DH base), in the form the recursions use.
    pub(crate) fast: [JointFrame; N_JOINTS],
    /// Link inertias in canonical frames, tool mass included in link 7.
    pub(crate) links: [SpatialInertia; N_JOINTS],
    bare_link7: SpatialInertia,
    pub(crate) limits: JointLimits,
    pub(crate) dh: DhParameters,
    /// `T_dh_i^canon_i` (constant): canonical link frame i in DH frame i.
    dh_to_link: [Transform; N_JOINTS],
    /// Pen tip in canonical frame 7.
    pub(crate) tool_in_link7: Transform,
    tool: Tool,
    mount: Mount,
    pub(crate) gravity: Vector3<f64>,
    /// `T_0_root`: the URDF root link in base frame 0.
    base_from_root: Transform,
    frames: Vec<NamedFrame>,
    urdf: String,
}

/// `(sin q_i, cos q_i)` of every joint.
///
/// Why a cache: one control tick evaluates the same q in several
/// algorithms (pose, Jacobian, J̇q̇, M, C, g — six times in the executor;
/// the mass matrix and the first RK4 stage in the plant), and the seven
/// `sin_cos` calls were a fifth of the simulated cell's time. The last two
/// angle vectors of each thread are remembered, by their exact bits, so the
/// results are bit-identical to computing them again.
pub(crate) fn joint_trig(q: &Joints) -> [(f64, f64); N_JOINTS] {
    use std::cell::RefCell;
    type Entry = ([u64; N_JOINTS], [(f64, f64); N_JOINTS]);
    thread_local! {
        static LAST: RefCell<[Option<Entry>; 2]> = const { RefCell::new([None, None]) };
    }
    let key: [u64; N_JOINTS] = std::array::from_fn(|i| q[i].to_bits());
    LAST.with_borrow_mut(|last| {
        for (k, entry) in last.iter().enumerate() {
            if let Some((bits, trig)) = entry
                && bits.iter().zip(&key).all(|(a, b)| a == b)
            {
                let trig = *trig;
                if k == 1 {
                    last.swap(0, 1);
                }
                return trig;
            }
        }
        let trig = std::array::from_fn(|i| crate::fastmath::sin_cos(q[i]));
        last[1] = last[0];
        last[0] = Some((key, trig));
        trig
    })
}

/// Configurations where the DH identity is verified at load time.
const CHECK_CONFIGS: [[f64; N_JOINTS]; 4] = [
    [0.3, -0.7, 1.1, -1.4, 0.5, 1.2, -0.9],
    [-2.1, 1.3, -0.4, 0.8, -2.6, -0.3, 2.2],
    [1.0, 0.2, 2.5, 1.9, 0.1, -1.7, 0.6],
    [0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0],
];

impl RobotModel {
    /// The built-in iiwa 14 R820 on the floor with the thesis pen.
    ///
    /// Parsed once per process (about a millisecond: the URDF text, the
    /// frames and inertias) and cloned after that: `check` and `execute`
    /// each need one, and a re-plan should not pay for parsing twice.
    pub fn iiwa14() -> Self {
        static BUILT_IN: std::sync::OnceLock<RobotModel> = std::sync::OnceLock::new();
        BUILT_IN
            .get_or_init(|| {
                Self::from_urdf(crate::urdf::IIWA14_URDF).expect("the built-in URDF is valid")
            })
            .clone()
    }

    /// Loads a 7-joint S-R-S arm from URDF text (floor mount, thesis pen).
    pub fn from_urdf(urdf: &str) -> Result<Self, ModelError> {
        let chain = load_chain(urdf)?;
        Self::from_chain(chain, urdf)
    }

    fn from_chain(chain: Chain, urdf: &str) -> Result<Self, ModelError> {
        let (base_from_root, dh) = derive_dh_base(&chain)?;
        let mut joints = chain.joints;
        joints[0] = base_from_root.compose(&joints[0]);
        let mut model = RobotModel {
            name: chain.name,
            joint_names: chain.joint_names,
            fast: joints.map(|x| JointFrame::new(&x)),
            links: chain.links,
            bare_link7: chain.links[6],
            limits: chain.limits,
            dh,
            dh_to_link: [Transform::IDENTITY; N_JOINTS],
            tool_in_link7: Transform::IDENTITY,
            tool: Tool::default(),
            mount: Mount::Floor,
            gravity: Mount::Floor.gravity(),
            base_from_root,
            frames: chain.frames,
            urdf: urdf.to_string(),
        };
        let zero = Joints::zeros();
        let canon = model.link_frames(&zero);
        let dhf = model.dh_frames(&zero);
        for i in 0..N_JOINTS {
            model.dh_to_link[i] = dhf[i].inverse().compose(&canon[i]);
        }
        model.verify_dh()?;
        model.set_tool(Tool::default())?;
        Ok(model)
    }

    fn verify_dh(&self) -> Result<(), ModelError> {
        for q in CHECK_CONFIGS {
            let qv = Joints::from(q);
            let canon = self.link_frames(&qv);
            let dhf = self.dh_frames(&qv);
            for i in 0..N_JOINTS {
                let (dp, dr) = dhf[i].compose(&self.dh_to_link[i]).distance(&canon[i]);
                let error = dp.max(dr);
                if error > 1e-9 {
                    return Err(ModelError::DhMismatch {
                        frame: i + 1,
                        error,
                        q,
                    });
                }
            }
        }
        Ok(())
    }

    /// Sets the pen (d_e, optional mass).
    pub fn set_tool(&mut self, tool: Tool) -> Result<(), ModelError> {
        if !(tool.length.is_finite() && tool.length >= 0.0) {
            return Err(ModelError::BadParameter(format!(
                "tool length d_e = {} m must be finite and ≥ 0",
                tool.length
            )));
        }
        if !(tool.mass.is_finite() && tool.mass >= 0.0 && tool.com_distance.is_finite()) {
            return Err(ModelError::BadParameter(format!(
                "tool mass {} kg must be finite and ≥ 0, its centre of mass finite",
                tool.mass
            )));
        }
        let link_from_dh7 = self.dh_to_link[6].inverse();
        self.tool_in_link7 = link_from_dh7.compose(&Transform::from_translation(Vector3::new(
            0.0,
            0.0,
            tool.length,
        )));
        let com = link_from_dh7.transform_point(&Vector3::new(0.0, 0.0, tool.com_distance));
        self.links[6] = self
            .bare_link7
            .add(&SpatialInertia::point_mass(tool.mass, com));
        self.tool = tool;
        Ok(())
    }

    /// Builder form of [`RobotModel::set_tool`].
    pub fn with_tool(mut self, tool: Tool) -> Result<Self, ModelError> {
        self.set_tool(tool)?;
        Ok(self)
    }

    /// Sets the mounting, i.e. gravity in base frame 0.
    pub fn set_mount(&mut self, mount: Mount) -> Result<(), ModelError> {
        let g = mount.gravity();
        if g.iter().any(|v| !v.is_finite()) {
            return Err(ModelError::BadParameter(format!(
                "gravity {g:?} must be finite"
            )));
        }
        self.mount = mount;
        self.gravity = g;
        Ok(())
    }

    /// Builder form of [`RobotModel::set_mount`].
    pub fn with_mount(mut self, mount: Mount) -> Result<Self, ModelError> {
        self.set_mount(mount)?;
        Ok(self)
    }

    /// The URDF robot name.
    pub fn name(&self) -> &str {
        &self.name
    }
    /// The URDF text the model was loaded from.
    pub fn urdf(&self) -> &str {
        &self.urdf
    }
    /// URDF joint names, base to tip.
    pub fn joint_names(&self) -> &[String; N_JOINTS] {
        &self.joint_names
    }
    /// Joint limits.
    pub fn limits(&self) -> &JointLimits {
        &self.limits
    }
    /// d1, d3, d5 (table A.1), derived from the URDF.
    pub fn dh(&self) -> &DhParameters {
        &self.dh
    }
    /// The pen.
    pub fn tool(&self) -> &Tool {
        &self.tool
    }
    /// The mounting.
    pub fn mount(&self) -> Mount {
        self.mount
    }
    /// Gravity acceleration in base frame 0 (m/s²).
    pub fn gravity(&self) -> Vector3<f64> {
        self.gravity
    }
    /// `T_0_root`: where the URDF root link sits in base frame 0.
    pub fn base_from_urdf_root(&self) -> &Transform {
        &self.base_from_root
    }
    /// `T_i^link_i`: each canonical (URDF) link frame in its DH frame — a
    /// constant, so `dh_frames(q)[i] · offset[i] = link_frames(q)[i]` for all q.
    pub fn dh_frame_offsets(&self) -> &[Transform; N_JOINTS] {
        &self.dh_to_link
    }
    /// Link inertias (canonical frames, tool included), base to tip.
    pub fn link_inertias(&self) -> &[SpatialInertia; N_JOINTS] {
        &self.links
    }

    /// Whether every joint of `q` is within its position limits.
    pub fn within_limits(&self, q: &Joints) -> bool {
        (0..N_JOINTS).all(|i| q[i] >= self.limits.lower[i] && q[i] <= self.limits.upper[i])
    }

    /// `T_0_i` after `T_0_{i−1}` = `parent` (one step of eq. 2.3), from
    /// `(sin q_i, cos q_i)`.
    #[inline(always)]
    pub(crate) fn child_frame(
        &self,
        parent: &Transform,
        i: usize,
        (s, c): (f64, f64),
    ) -> Transform {
        self.fast[i].compose_after(parent, c, s)
    }

    /// `T_0_i` of every canonical link frame (the URDF chain), eq. (2.3).
    pub fn link_frames(&self, q: &Joints) -> [Transform; N_JOINTS] {
        let trig = joint_trig(q);
        let mut out = [Transform::IDENTITY; N_JOINTS];
        let mut t = Transform::IDENTITY;
        for (i, o) in out.iter_mut().enumerate() {
            t = self.child_frame(&t, i, trig[i]);
            *o = t;
        }
        out
    }

    /// `T_0^i` of every DH frame by table 2.1 and eq. (2.2) (frame 7 at the wrist).
    pub fn dh_frames(&self, q: &Joints) -> [Transform; N_JOINTS] {
        let d = self.dh.d();
        let mut out = [Transform::IDENTITY; N_JOINTS];
        let mut t = Transform::IDENTITY;
        for i in 0..N_JOINTS {
            let step = Transform::new(
                rot_z(q[i]) * rot_x(DH_ALPHA[i]),
                Vector3::new(0.0, 0.0, d[i]),
            );
            t = t.compose(&step);
            out[i] = t;
        }
        out
    }

    /// Pen-tip pose `T_0_e` by the URDF chain.
    pub fn tool_pose(&self, q: &Joints) -> Transform {
        let trig = joint_trig(q);
        let mut t = Transform::IDENTITY;
        for (i, &sc) in trig.iter().enumerate() {
            t = self.child_frame(&t, i, sc);
        }
        t.compose(&self.tool_in_link7)
    }

    /// Pen-tip pose `T_0^e` by the DH table, eq. (2.3).
    pub fn dh_tool_pose(&self, q: &Joints) -> Transform {
        self.dh_frames(q)[6].compose(&Transform::from_translation(Vector3::new(
            0.0,
            0.0,
            self.tool.length,
        )))
    }

    /// Pose of any URDF link (e.g. `iiwa_link_ee_kuka`, the flange) in frame 0.
    pub fn frame_pose(&self, name: &str, q: &Joints) -> Option<Transform> {
        let f = self.frames.iter().find(|f| f.name == name)?;
        let body = if f.body == 0 {
            self.base_from_root
        } else {
            self.link_frames(q)[f.body - 1]
        };
        Some(body.compose(&f.offset))
    }

    /// Centre of mass of every link in frame 0.
    pub fn link_coms(&self, q: &Joints) -> [Vector3<f64>; N_JOINTS] {
        let frames = self.link_frames(q);
        std::array::from_fn(|i| frames[i].transform_point(&self.links[i].com()))
    }

    /// Geometric Jacobian (2.25) of the pen tip.
    pub fn tool_jacobian(&self, q: &Joints) -> Jacobian {
        self.tool_pose_jacobian(q).1
    }

    /// The pen-tip pose and its Jacobian from one forward pass (a control
    /// step needs both).
    pub fn tool_pose_jacobian(&self, q: &Joints) -> (Transform, Jacobian) {
        let frames = self.link_frames(q);
        let pose = frames[6].compose(&self.tool_in_link7);
        let j = point_jacobian(&frames, N_JOINTS, &pose.translation);
        (pose, j)
    }

    /// Geometric Jacobians (2.25), (2.28) of every link's centre of mass.
    pub fn com_jacobians(&self, q: &Joints) -> [Jacobian; N_JOINTS] {
        let frames = self.link_frames(q);
        std::array::from_fn(|k| {
            let p = frames[k].transform_point(&self.links[k].com());
            point_jacobian(&frames, k + 1, &p)
        })
    }

    /// World-frame joint motion axes of all joints (Pinocchio's "joint
    /// Jacobians"): column j is `[o_j × z_j; z_j]`, the spatial velocity of
    /// the base-frame origin point per unit q̇_j. Any point p of body k has
    /// the Jacobian column `[col_v + z_j × p; z_j]` for j ≤ k.
    pub fn joint_jacobians(&self, q: &Joints) -> Jacobian {
        let trig = joint_trig(q);
        let mut j = Jacobian::zeros();
        let mut t = Transform::IDENTITY;
        for (i, &sc) in trig.iter().enumerate() {
            t = self.child_frame(&t, i, sc);
            let z = t.rotation.column(2).into_owned();
            let v = t.translation.cross(&z);
            j.fixed_view_mut::<3, 1>(0, i).copy_from(&v);
            j.fixed_view_mut::<3, 1>(3, i).copy_from(&z);
        }
        j
    }

    /// `J̇(q, q̇) q̇` of the pen tip: the tip's linear and angular acceleration
    /// when q̈ = 0 (rows `[v̇; ω̇]` as in eq. 2.25).
    pub fn tool_jdot_qdot(&self, q: &Joints, qd: &Joints) -> Vector6<f64> {
        let trig = joint_trig(q);
        let mut w = Vector3::zeros();
        let mut wd = Vector3::zeros();
        let mut a = Vector3::zeros(); // acceleration of the current frame origin
        let mut t = Transform::IDENTITY;
        for i in 0..N_JOINTS {
            let next = self.child_frame(&t, i, trig[i]);
            // the origin of frame i is fixed on body i−1
            let r = next.translation - t.translation;
            a += wd.cross(&r) + w.cross(&w.cross(&r));
            let z = next.rotation.column(2).into_owned();
            let wz = z * qd[i];
            wd += w.cross(&wz);
            w += wz;
            t = next;
        }
        let r = t.rotation * self.tool_in_link7.translation;
        a += wd.cross(&r) + w.cross(&w.cross(&r));
        let mut out = Vector6::zeros();
        out.fixed_rows_mut::<3>(0).copy_from(&a);
        out.fixed_rows_mut::<3>(3).copy_from(&wd);
        out
    }
}

/// Jacobian of point `p` (frame 0) fixed on body `k` (1-based) from link frames.
fn point_jacobian(frames: &[Transform; N_JOINTS], k: usize, p: &Vector3<f64>) -> Jacobian {
    let mut j = Jacobian::zeros();
    for (i, f) in frames.iter().enumerate().take(k) {
        let z = f.rotation.column(2).into_owned();
        let v = z.cross(&(p - f.translation));
        j.fixed_view_mut::<3, 1>(0, i).copy_from(&v);
        j.fixed_view_mut::<3, 1>(3, i).copy_from(&z);
    }
    j
}

/// Closest points of two lines `a + s u`, `b + t v`: (midpoint, gap).
fn line_intersection(
    a: &Vector3<f64>,
    u: &Vector3<f64>,
    b: &Vector3<f64>,
    v: &Vector3<f64>,
) -> Option<(Vector3<f64>, f64)> {
    let w = a - b;
    let (uu, uv, vv) = (u.dot(u), u.dot(v), v.dot(v));
    let den = uu * vv - uv * uv;
    if den.abs() < 1e-12 {
        return None;
    }
    let s = (uv * v.dot(&w) - vv * u.dot(&w)) / den;
    let t = (uu * v.dot(&w) - uv * u.dot(&w)) / den;
    let pa = a + u * s;
    let pb = b + v * t;
    Some(((pa + pb) * 0.5, (pa - pb).norm()))
}

/// Finds DH frame 0 in the URDF root frame and d1, d3, d5 (see module doc).
fn derive_dh_base(chain: &Chain) -> Result<(Transform, DhParameters), ModelError> {
    let mut frames = [Transform::IDENTITY; N_JOINTS];
    let mut t = Transform::IDENTITY;
    for (frame, joint) in frames.iter_mut().zip(chain.joints.iter()) {
        t = t.compose(joint);
        *frame = t;
    }
    let axis = |i: usize| frames[i].rotation.column(2).into_owned();
    let point = |i: usize| frames[i].translation;
    let meet = |i: usize, j: usize, what: &str| -> Result<Vector3<f64>, ModelError> {
        match line_intersection(&point(i), &axis(i), &point(j), &axis(j)) {
            Some((p, gap)) if gap < 1e-9 => Ok(p),
            Some((_, gap)) => Err(ModelError::NotSrs(format!(
                "at q = 0 the axes of joints {} and {} miss each other by {gap:.3e} m, so there is no {what} point",
                i + 1,
                j + 1
            ))),
            None => Err(ModelError::NotSrs(format!(
                "at q = 0 the axes of joints {} and {} are parallel, so there is no {what} point",
                i + 1,
                j + 1
            ))),
        }
    };
    let shoulder = meet(0, 1, "shoulder")?;
    let elbow = meet(2, 3, "elbow")?;
    let wrist = meet(4, 5, "wrist")?;
    let z0 = axis(0);
    let y0 = -axis(1);
    let x0 = y0.cross(&z0);
    let d1 = shoulder.dot(&z0);
    let origin = shoulder - z0 * d1;
    let base = Transform::new(Matrix3::from_columns(&[x0, y0, z0]), origin);
    let dh = DhParameters {
        d1,
        d3: (elbow - shoulder).norm(),
        d5: (wrist - elbow).norm(),
    };
    // base is T_root_0; the model needs T_0_root
    Ok((base.inverse(), dh))
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn iiwa14_has_table_a1_lengths_and_rotated_base() {
        let m = RobotModel::iiwa14();
        let dh = m.dh();
        assert!((dh.d1 - 0.36).abs() < 1e-12);
        assert!((dh.d3 - 0.42).abs() < 1e-12);
        assert!((dh.d5 - 0.40).abs() < 1e-12);
        // the thesis base is the Drake base rotated by π about z
        let b = m.base_from_urdf_root();
        assert!((b.rotation - rot_z(std::f64::consts::PI)).norm() < 1e-12);
        assert!(b.translation.norm() < 1e-12);
    }

    #[test]
    fn flange_is_0126_m_past_frame_7_and_tip_at_1456_m_when_straight() {
        let m = RobotModel::iiwa14();
        let q = Joints::zeros();
        let flange = m.frame_pose("iiwa_link_ee_kuka", &q).unwrap();
        assert!((flange.translation - Vector3::new(0.0, 0.0, 1.306)).norm() < 1e-12);
        let root = m.frame_pose("iiwa_link_0", &q).unwrap();
        assert_eq!(&root, m.base_from_urdf_root());
        assert!(m.frame_pose("no_such_link", &q).is_none());
        let tip = m.tool_pose(&q);
        assert!(
            (tip.translation - Vector3::new(0.0, 0.0, 0.36 + 0.42 + 0.40 + 0.276)).norm() < 1e-12
        );
        // DH frame 7 shares z with the Drake flange frame and is turned by π
        // about it (the thesis base is the Drake base turned by π about z)
        let dh7 = m.dh_frames(&q)[6];
        let turned = flange.rotation * rot_z(std::f64::consts::PI);
        assert!((turned - dh7.rotation).norm() < 1e-12);
    }

    #[test]
    fn tool_mass_moves_link7_com() {
        let m = RobotModel::iiwa14()
            .with_tool(Tool {
                length: 0.276,
                mass: 0.5,
                com_distance: 0.2,
            })
            .unwrap();
        assert!((m.link_inertias()[6].mass - 1.7).abs() < 1e-12);
        assert!(
            m.clone()
                .set_tool(Tool {
                    length: -1.0,
                    ..Tool::default()
                })
                .is_err()
        );
    }

    #[test]
    fn mismatching_joint_zero_is_reported() {
        // rotating joint 4's zero by 0.1 rad breaks the DH identity
        let urdf = crate::urdf::IIWA14_URDF.replacen(
            "<origin xyz=\"0 0 0.2155\" rpy=\"1.5707963267948966 0 0\"/>",
            "<origin xyz=\"0 0 0.2155\" rpy=\"1.5707963267948966 0 0.1\"/>",
            1,
        );
        let e = RobotModel::from_urdf(&urdf).unwrap_err();
        assert!(
            matches!(e, ModelError::DhMismatch { .. } | ModelError::NotSrs(_)),
            "{e}"
        );
    }
}
