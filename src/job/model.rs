//! The job file's types: what a user writes in `job.toml`.
//!
//! Rules these types follow (and `schemas/job.schema.json` is generated
//! from them):
//! - every table has `deny_unknown_fields`, so a typo is an error that
//!   names the nearest valid key;
//! - enums are externally tagged (`anchor = { point_mm = [...] }`) because
//!   spans are lost inside untagged or internally tagged enums;
//! - units are in the key name (`size_mm`, `rotation_deg`, `target_n`), in
//!   millimetres, degrees, newtons and seconds; the engine converts to SI
//!   once, when it builds each stage's configuration;
//! - every key has a default except the two a job cannot do without,
//!   `object.mesh` and `pattern.file`.

use schemars::JsonSchema;
use serde::{Deserialize, Serialize};

/// A robodraw job: what to draw, on what, where, and how.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize, JsonSchema)]
#[serde(deny_unknown_fields)]
pub struct Job {
    /// The object the robot draws on.
    pub object: Object,
    /// The 2D pattern to draw.
    pub pattern: Pattern,
    /// Cutting the surface into charts (thesis 3.2).
    #[serde(default)]
    pub segment: Segment,
    /// Flattening each chart by LSCM (thesis 3.1).
    #[serde(default)]
    pub flatten: Flatten,
    /// Where the pattern goes on the object (thesis 3.3).
    #[serde(default)]
    pub placement: Placement,
    /// Pen path: transitions, order, speeds (thesis 3.4, 5.2.1).
    #[serde(default)]
    pub path: PathSettings,
    /// The time law along the path (thesis Fig 3.4; chapter 7's outlook).
    #[serde(default)]
    pub timing: Timing,
    /// Contact force schedule (thesis 5.2.3).
    #[serde(default)]
    pub force: Force,
    /// The object's pose in the robot base frame (thesis 3.4.1).
    #[serde(default)]
    pub pose: Pose,
    /// The robot: tool and mounting (thesis chapter 2).
    #[serde(default)]
    pub robot: Robot,
    /// Running the plan: controllers and the simulated cell (chapters 4, 5).
    #[serde(default)]
    pub execute: robodraw_execute::ExecuteSettings,
}

/// `[object]`: the mesh of the object.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize, JsonSchema)]
#[serde(deny_unknown_fields)]
pub struct Object {
    /// Mesh file (OBJ, STL or PLY), relative to the job file.
    pub mesh: String,
    /// Length unit of the mesh file's coordinates.
    #[serde(default)]
    pub units: LengthUnit,
    /// File format; by default taken from the file extension.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub format: Option<MeshFormat>,
}

/// A length unit for coordinates in input files.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Serialize, Deserialize, JsonSchema)]
#[serde(rename_all = "lowercase")]
pub enum LengthUnit {
    /// Millimetres.
    #[default]
    Mm,
    /// Centimetres.
    Cm,
    /// Metres.
    M,
    /// Inches.
    In,
}

impl LengthUnit {
    /// Metres per unit.
    pub fn metres(self) -> f64 {
        match self {
            LengthUnit::Mm => 1e-3,
            LengthUnit::Cm => 1e-2,
            LengthUnit::M => 1.0,
            LengthUnit::In => 0.0254,
        }
    }

    /// The name as written in a job file.
    pub fn name(self) -> &'static str {
        match self {
            LengthUnit::Mm => "mm",
            LengthUnit::Cm => "cm",
            LengthUnit::M => "m",
            LengthUnit::In => "in",
        }
    }
}

/// Mesh file formats.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize, JsonSchema)]
#[serde(rename_all = "lowercase")]
pub enum MeshFormat {
    /// Wavefront OBJ.
    Obj,
    /// STL, ASCII or binary.
    Stl,
    /// PLY, ASCII or binary.
    Ply,
}

/// `[pattern]`: the drawing.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize, JsonSchema)]
#[serde(deny_unknown_fields)]
pub struct Pattern {
    /// SVG file or JSON stroke list, relative to the job file.
    pub file: String,
    /// Distance between resampled stroke points, mm: on the page when the
    /// pattern is read, and kept on the surface where the placed pattern is
    /// larger than drawn (`map` inserts points between).
    #[serde(default = "default_spacing_mm")]
    pub spacing_mm: f64,
    /// Largest deviation when curves are flattened to polylines, mm.
    #[serde(default = "default_tolerance_mm")]
    pub tolerance_mm: f64,
    /// Pixels per inch for unitless SVG sizes; by default the CSS rule, 96.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub px_per_inch: Option<f64>,
    /// Corners sharper than this stay corners; smoother runs are splined, degrees.
    #[serde(default = "default_corner_angle_deg")]
    pub corner_angle_deg: f64,
    /// Strokes shorter than this are dropped, mm (0 keeps dots).
    #[serde(default)]
    pub min_stroke_length_mm: f64,
}

fn default_spacing_mm() -> f64 {
    1.0
}
fn default_tolerance_mm() -> f64 {
    0.05
}
fn default_corner_angle_deg() -> f64 {
    35.0
}

/// `[segment]`: chart construction (thesis 3.2).
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize, JsonSchema)]
#[serde(deny_unknown_fields, default)]
pub struct Segment {
    /// Edges whose dihedral angle (3.21) exceeds this start a feature curve, degrees.
    pub feature_angle_deg: f64,
    /// Longest string of edges a feature curve looks ahead when choosing its
    /// continuation (Lévy 2002).
    pub search_depth: u32,
    /// A feature curve continues while its best string's mean sharpness is at
    /// least this fraction of `feature_angle_deg`.
    pub continuation_ratio: f64,
    /// Feature curves shorter than this fraction of the bounding-box diagonal
    /// are dropped as noise.
    pub min_feature_length_ratio: f64,
    /// Charts that meet within this fraction of their seeds' distance to
    /// features are merged (3.2.2).
    pub merge_distance_ratio: f64,
    /// Largest deviation of a face normal from its chart's mean normal,
    /// degrees; keeps the LSCM distortion low.
    pub max_normal_deviation_deg: f64,
    /// Most faces in one chart.
    pub max_chart_faces: u32,
    /// Charts with fewer faces join a neighbour.
    pub min_chart_faces: u32,
}

impl Default for Segment {
    fn default() -> Self {
        let d = robodraw_chart::SegmentConfig::default();
        Segment {
            feature_angle_deg: d.feature_angle_deg,
            search_depth: d.search_depth,
            continuation_ratio: d.continuation_ratio,
            min_feature_length_ratio: d.min_feature_length_ratio,
            merge_distance_ratio: d.merge_distance_ratio,
            max_normal_deviation_deg: d.max_normal_deviation_deg,
            max_chart_faces: d.max_chart_faces,
            min_chart_faces: d.min_chart_faces,
        }
    }
}

/// `[flatten]`: LSCM parameterisation (thesis 3.1), refined as rigid as
/// possible by default. Charts that fold (flipped or overlapping
/// triangles) are always split and flattened again; the limits add
/// optional quality limits that split too.
#[derive(Clone, Debug, Default, PartialEq, Serialize, Deserialize, JsonSchema)]
#[serde(deny_unknown_fields)]
pub struct Flatten {
    /// `"arap"` (default): the LSCM refined as rigid as possible (Liu et
    /// al. 2008), so a stroke is drawn as long as it was asked for — on the
    /// shared meshes' curved charts LSCM draws strokes up to about 30 %
    /// long, ARAP within a few percent, with corner angles still within a
    /// few degrees. `"lscm"`: least-squares conformal maps only (thesis
    /// 3.1), angles best, lengths drift where the chart curves. Both are
    /// computed; `map` reports every stroke under each.
    #[serde(default)]
    pub method: FlattenMethod,
    /// Split a chart whose area-weighted mean quasi-conformal error σ1/σ2
    /// exceeds this (off by default: splitting shrinks the chart the
    /// pattern lands on; segmentation keeps charts flat enough).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub max_qc_mean: Option<f64>,
    /// Split a chart whose 99th-percentile area distortion exceeds this (off by default).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub max_area_p99: Option<f64>,
}

/// `[placement]`: where the pattern goes (thesis 3.3).
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize, JsonSchema)]
#[serde(deny_unknown_fields)]
pub struct Placement {
    /// The point on the object where the pattern's centre goes; without it,
    /// the pattern goes where it fits largest (or, with `size_mm`, where that
    /// size has the most room) on any chart.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub anchor: Option<Anchor>,
    /// Width of the pattern on the surface, mm; without it, the largest
    /// pattern that fits inside the chart with `margin`, at most the γ fit
    /// of (3.25).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub size_mm: Option<f64>,
    /// Scale coefficient γ of (3.25): without `size_mm` the pattern is at
    /// most γ times the fit of its bounding box into the chart's.
    #[serde(default = "default_gamma")]
    pub gamma: f64,
    /// Least distance from every pattern point to the chart's boundary, as a
    /// fraction of the pattern's larger side, where robodraw chooses the size
    /// or the place (no anchor, no size, the hints, `fit = "shrink"`).
    #[serde(default = "default_margin")]
    pub margin: f64,
    /// When `size_mm` does not fit: `"refuse"` (name the largest size that
    /// fits and where the size fits) or `"shrink"` (the largest that fits,
    /// with a warning).
    #[serde(default)]
    pub fit: Fit,
    /// Rotation of the pattern about the surface normal (3.26), degrees.
    #[serde(default)]
    pub rotation_deg: f64,
    /// Object-frame direction the pattern's +y follows at the anchor.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub up: Option<[f64; 3]>,
    /// Cut strokes at the chart boundary instead of refusing the job.
    #[serde(default)]
    pub clip: bool,
    /// Pen orientation from interpolated vertex normals or face normals.
    #[serde(default)]
    pub normals: Normals,
}

fn default_gamma() -> f64 {
    0.8
}

fn default_margin() -> f64 {
    0.02
}

/// What `map` does when `placement.size_mm` does not fit.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Serialize, Deserialize, JsonSchema)]
#[serde(rename_all = "lowercase")]
pub enum Fit {
    /// Refuse the job, naming the largest size that fits and the nearest
    /// anchor at which the size fits.
    #[default]
    Refuse,
    /// Shrink the pattern to the largest size that fits, with a warning.
    Shrink,
}

impl Default for Placement {
    fn default() -> Self {
        Placement {
            anchor: None,
            size_mm: None,
            gamma: default_gamma(),
            margin: default_margin(),
            fit: Fit::default(),
            rotation_deg: 0.0,
            up: None,
            clip: false,
            normals: Normals::default(),
        }
    }
}

/// A point on the object.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize, JsonSchema)]
#[serde(rename_all = "snake_case", deny_unknown_fields)]
pub enum Anchor {
    /// A point in the object frame, mm, snapped to the closest surface point.
    PointMm([f64; 3]),
    /// A mesh face and barycentric coordinates in it.
    Face {
        /// Face index in the cleaned mesh.
        index: u32,
        /// Barycentric coordinates, summing to 1.
        bary: [f64; 3],
    },
}

/// How `flatten` maps a chart to the plane: the chart library's own enum,
/// so the job and the atlas cannot disagree on the methods.
pub use robodraw_chart::FlattenMethod;

/// Where pen normals come from.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Serialize, Deserialize, JsonSchema)]
#[serde(rename_all = "lowercase")]
pub enum Normals {
    /// Vertex normals interpolated by the barycentric coordinates, so the
    /// pen does not jump at triangle edges.
    #[default]
    Interpolated,
    /// The normal of the face holding the point, as in the thesis.
    Face,
}

/// `[path]`: pen path and speeds.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize, JsonSchema)]
#[serde(deny_unknown_fields)]
pub struct PathSettings {
    /// Height the pen lifts between strokes, along the surface normal, mm.
    #[serde(default = "default_lift_mm")]
    pub lift_mm: f64,
    /// Stroke order: as given, or shortest travel.
    #[serde(default)]
    pub order: StrokeOrder,
    /// Pen speed while drawing, mm/s.
    #[serde(default = "default_speed")]
    pub speed_mm_s: f64,
    /// Pen speed in transitions, mm/s.
    #[serde(default = "default_travel_speed")]
    pub travel_speed_mm_s: f64,
    /// Path acceleration limit of the smooth time law, mm/s² (the
    /// time-optimal law is bounded by the joints' accelerations instead).
    #[serde(default = "default_accel")]
    pub accel_mm_s2: f64,
    /// Angular speed limit of the pen, degrees/s.
    #[serde(default = "default_angular_speed")]
    pub angular_speed_deg_s: f64,
    /// Distance between the knots of a transition, mm: the number of
    /// transition points is proportional to the distance (5.2.1).
    #[serde(default = "default_transition_spacing")]
    pub transition_spacing_mm: f64,
    /// Spline parameter of the strokes.
    #[serde(default)]
    pub parameterization: Parameterization,
    /// Smooth the pen axis along a stroke over this arc length, mm (0: the
    /// surface normal at every point). A few millimetres keep a scanned
    /// mesh's normal noise from slowing the pen through the angular limit
    /// (on the Stanford bunny 3 mm took a drawing from 95 s to 36 s); the
    /// spring-loaded pen tolerates the few degrees this tilts it.
    #[serde(default = "default_pen_axis_smoothing")]
    pub pen_axis_smoothing_mm: f64,
    /// Largest turn of the pen axis between two transition knots, degrees.
    #[serde(default = "default_max_key_turn")]
    pub max_key_turn_deg: f64,
    /// Length of the pen above its tip that every travel keeps clear of the
    /// object (as it keeps the tip: `lift_mm / 2` away), mm. 0 (the
    /// default) checks the tip alone; the thesis pen is 150 mm past the
    /// flange. Not on by default: on the Stanford bunny's back next to the
    /// ears that pen is refused (it goes through an ear), and where it is
    /// planned the stage takes about 30 times longer on a 70,000-face mesh
    /// (the distance queries along the pen; README, "Travels").
    #[serde(default)]
    pub pen_length_mm: f64,
}

fn default_pen_axis_smoothing() -> f64 {
    2.0
}

fn default_max_key_turn() -> f64 {
    10.0
}

fn default_transition_spacing() -> f64 {
    5.0
}

/// Knot spacing of the stroke splines.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Serialize, Deserialize, JsonSchema)]
#[serde(rename_all = "lowercase")]
pub enum Parameterization {
    /// Chord length: the parameter is close to arc length.
    #[default]
    Chord,
    /// Centripetal (square root of the chord): less overshoot where point
    /// spacing changes abruptly.
    Centripetal,
}

fn default_lift_mm() -> f64 {
    10.0
}
fn default_speed() -> f64 {
    20.0
}
fn default_travel_speed() -> f64 {
    60.0
}
fn default_accel() -> f64 {
    200.0
}
/// 30°/s: a 276 mm pen tilting at this rate moves the wrist at ~0.15 m/s,
/// which keeps the elbow (whose speed no arm angle can change) well within
/// its 75°/s on curved objects; the thesis gives no value.
fn default_angular_speed() -> f64 {
    30.0
}

impl Default for PathSettings {
    fn default() -> Self {
        PathSettings {
            lift_mm: default_lift_mm(),
            order: StrokeOrder::default(),
            speed_mm_s: default_speed(),
            travel_speed_mm_s: default_travel_speed(),
            accel_mm_s2: default_accel(),
            angular_speed_deg_s: default_angular_speed(),
            transition_spacing_mm: default_transition_spacing(),
            parameterization: Parameterization::default(),
            pen_axis_smoothing_mm: default_pen_axis_smoothing(),
            pen_length_mm: 0.0,
            max_key_turn_deg: default_max_key_turn(),
        }
    }
}

/// `[timing]`: which time law the pen follows.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize, JsonSchema)]
#[serde(deny_unknown_fields)]
pub struct Timing {
    /// `"smooth"` (default): the `timing` stage's C2 Cartesian law with the
    /// fixed caps of `[path]`. `"time_optimal"`: `check` re-times that path
    /// in joint space (TOPP-RA: joint velocity, acceleration and torque
    /// limits with the contact force, the `[path]` speeds and angular speed
    /// as caps), smooths it to continuous acceleration with bounded jerk
    /// and checks it again; the rests and contact ramps stay.
    #[serde(default)]
    pub method: TimingMethod,
    /// `"time_optimal"` only: the moving-average window that makes the law
    /// C2, ms. Its jerk is at most `2 max|s̈| / window`; each motion between
    /// rests lasts about one window longer (the rabbit job: 15.69 s at
    /// 30 ms, 16.06 s at 50 ms). Longer is gentler on the arm and the pen.
    #[serde(default = "default_smoothing_ms")]
    pub smoothing_ms: f64,
}

fn default_smoothing_ms() -> f64 {
    30.0
}

impl Default for Timing {
    fn default() -> Self {
        Timing {
            method: TimingMethod::default(),
            smoothing_ms: default_smoothing_ms(),
        }
    }
}

/// The time law (`timing.method`).
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Serialize, Deserialize, JsonSchema)]
#[serde(rename_all = "snake_case")]
pub enum TimingMethod {
    /// The Cartesian C2 law of `timing` (thesis Fig 3.4).
    #[default]
    Smooth,
    /// Time-optimal in joint space along the checked path (issue 13).
    TimeOptimal,
}

/// Stroke order.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Serialize, Deserialize, JsonSchema)]
#[serde(rename_all = "lowercase")]
pub enum StrokeOrder {
    /// The order of the pattern file.
    #[default]
    Given,
    /// Greedy nearest neighbour with stroke reversal, then 2-opt.
    Shortest,
}

/// `[force]`: desired contact force (5.2.3).
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize, JsonSchema)]
#[serde(deny_unknown_fields)]
pub struct Force {
    /// Force the pen presses with while drawing, N (positive). The trajectory
    /// carries it signed as in the thesis: f_d = −target_n along the pen axis.
    #[serde(default = "default_target_n")]
    pub target_n: f64,
    /// Duration of the force ramp at each contact switch, s.
    #[serde(default = "default_ramp_s")]
    pub ramp_s: f64,
    /// A plan that would press harder than this is refused, N.
    #[serde(default = "default_limit_n")]
    pub limit_n: f64,
}

fn default_target_n() -> f64 {
    4.0
}
fn default_ramp_s() -> f64 {
    0.3
}
fn default_limit_n() -> f64 {
    10.0
}

impl Default for Force {
    fn default() -> Self {
        Force {
            target_n: default_target_n(),
            ramp_s: default_ramp_s(),
            limit_n: default_limit_n(),
        }
    }
}

/// `[pose]`: the object's pose. At most one of `fixed`, `inline`, `json`,
/// `motive`; with none, the object sits at the default pose in front of the
/// robot (see `fixed`).
#[derive(Clone, Debug, Default, PartialEq, Serialize, Deserialize, JsonSchema)]
#[serde(deny_unknown_fields)]
pub struct Pose {
    /// Known object pose in the robot base frame, T_0^j (no motion capture).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub fixed: Option<PoseValue>,
    /// Measured rigid-body pose T_m^r written in the job.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub inline: Option<PoseValue>,
    /// Measured rigid-body pose T_m^r in a JSON file.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub json: Option<PoseFile>,
    /// Measured rigid-body pose T_m^r from a Motive (OptiTrack) CSV export.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub motive: Option<Motive>,
    /// Object frame in the rigid-body frame, T_r^j; default (3.36) with Table A.4.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub t_r_j: Option<PoseValue>,
    /// Motion-capture frame in the robot base frame, T_0^m; default (3.37) with Table A.4.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub t_0_m: Option<PoseValue>,
}

/// A rigid transform written as a position and a quaternion.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize, JsonSchema)]
#[serde(deny_unknown_fields)]
pub struct PoseValue {
    /// Translation, mm.
    pub position_mm: [f64; 3],
    /// Rotation as a unit quaternion in the order `order` names.
    pub quaternion: [f64; 4],
    /// Order of the quaternion's components.
    #[serde(default)]
    pub order: QuaternionOrder,
}

/// Component order of a quaternion.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Serialize, Deserialize, JsonSchema)]
#[serde(rename_all = "lowercase")]
pub enum QuaternionOrder {
    /// (w, x, y, z), as robodraw uses inside.
    #[default]
    Wxyz,
    /// (x, y, z, w), as Motive, ROS and Eigen's coeffs() use.
    Xyzw,
}

/// A pose file.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize, JsonSchema)]
#[serde(deny_unknown_fields)]
pub struct PoseFile {
    /// File, relative to the job file.
    pub file: String,
}

/// A Motive CSV export and how to read it.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize, JsonSchema)]
#[serde(deny_unknown_fields)]
pub struct Motive {
    /// CSV file, relative to the job file.
    pub file: String,
    /// Name of the rigid body on the object.
    pub rigid_body: String,
    /// Time window averaged, seconds `[from, to]`; default the whole take.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub window_s: Option<[f64; 2]>,
    /// Frames whose mean marker error exceeds this are dropped, mm.
    #[serde(default = "default_max_marker_error_mm")]
    pub max_marker_error_mm: f64,
}

fn default_max_marker_error_mm() -> f64 {
    1.0
}

/// `[robot]`: the robot and its tool.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize, JsonSchema)]
#[serde(deny_unknown_fields)]
pub struct Robot {
    /// A URDF of the arm (a serial chain of 7 revolute joints with the
    /// iiwa's S-R-S geometry), relative to the job file; default the built-in
    /// KUKA LBR iiwa 14 R820 with Drake's inertial parameters
    /// (`robodraw robot urdf` prints it).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub urdf: Option<String>,
    /// Pen tip distance past the flange along z7 (d_e, Table A.1), mm.
    #[serde(default = "default_tool_length_mm")]
    pub tool_length_mm: f64,
    /// How the robot is mounted; sets gravity in the base frame.
    #[serde(default)]
    pub mount: Mount,
}

fn default_tool_length_mm() -> f64 {
    276.0
}

impl Default for Robot {
    fn default() -> Self {
        Robot {
            urdf: None,
            tool_length_mm: default_tool_length_mm(),
            mount: Mount::default(),
        }
    }
}

/// Robot mounting.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Serialize, Deserialize, JsonSchema)]
#[serde(rename_all = "lowercase")]
pub enum Mount {
    /// On the floor: gravity along −z of the base.
    #[default]
    Floor,
    /// Hanging from the ceiling, as in the thesis cell: gravity along +z (2.34).
    Ceiling,
}
