//! Stage `spline` (thesis 3.4, 5.2.1): from surface strokes to C2 position
//! and orientation curves, with pen lifts between the strokes.
//!
//! Design:
//! - **Order.** Strokes are drawn as given, or in the shortest-travel order
//!   of [`crate::order`] (greedy with reversal, then 2-opt).
//! - **Segments.** The path is a chain of segments: an approach (descend
//!   along the first start's normal from `lift` above it), then alternately a
//!   drawing segment per stroke and a transition, and a retreat (rise along
//!   the last end's normal). The time law rests at every segment end, so the
//!   segments only have to meet in position and orientation; each is its own
//!   spline and the whole path is still C2 in time.
//! - **Position.** Per segment, an interpolating C2 cubic spline
//!   ([`crate::cubic`]) in a chord-length (or centripetal) parameter `s`.
//!   Drawing segments have natural ends; transitions and approach/retreat are
//!   clamped to leave and arrive along the surface normal (5.2.1).
//! - **Orientation.** The pen axis (tool z) is `-n`. The tool x axis is
//!   carried from key to key by parallel transport (the smallest rotation
//!   taking one pen axis to the next), through strokes *and* transitions, so
//!   the rotation about the pen axis never flips or twists. Keys become unit
//!   quaternions (3.34) made sign-continuous (`q·q_prev ≥ 0`); the four
//!   components are splined like the position and renormalised on
//!   evaluation, which keeps them C2 and never wraps by 180°.
//! - **Transitions** (5.2.1). From stroke end `P` (normal `n`) to the next
//!   start `Q` (normal `m`): knots `P, P + n·lift/2, A = P + n·lift`, travel
//!   knots from `A` to `B = Q + m·lift`, then `Q + m·lift/2, Q`. The number
//!   of travel knots is proportional to the distance (`transition_spacing`),
//!   and also large enough that the pen axis turns by at most `max_key_turn`
//!   between keys. Each travel knot gets an "up" direction interpolated on
//!   the great circle from `n` to `m`; a knot closer than `lift` to the mesh
//!   (or inside it) is raised along its up direction until it is `lift`
//!   clear. The spline is then checked against the mesh (see
//!   [`Clearance`]); where it comes closer than `lift / 2` the travel is
//!   rebuilt with twice as many knots, a few times. The pen axis follows
//!   the up directions, so during travel the pen points at the surface
//!   below.
//! - **The whole pen** (issue 13). With `pen_length > 0` the check of a
//!   travel covers the pen, not only its tip: the segment from the tip
//!   `pen_length` up its axis must keep `lift / 2` from the mesh (a capsule
//!   of that radius), proven by the same Lipschitz bisection as the tip,
//!   along the axis and along the piece (`pen_clearance`); a failing
//!   pen also sends the travel round the object. While drawing, the tip is
//!   on the surface, so the pen is checked from two lifts above the tip up
//!   (`DRAW_PEN_FROM`; a wall beside the stroke that the pen leans into is
//!   caught): a failing draw is refused, naming the stroke. Approach and
//!   retreat need no check of their own: their pen sweeps heights
//!   `t + 2 lift … t + pen_length` above the stroke end for
//!   `t ∈ [0, lift]`, inside what the draw's first (last) point and the
//!   lift point's travel check cover. The default is the tip alone (see
//!   `path.pen_length_mm`).
//! - **Round the object** ([`crate::around`]). Where no raised travel
//!   clears the mesh (a hop across a thin wall, over a ridge higher than
//!   the lift, or where the pen would hit an overhang), the pen rises along
//!   the normal out of the object's bounding polytope grown by `lift`, goes
//!   along its outside, and comes down along the next normal; checked the
//!   same way, with denser keys a few times, before an error that names the
//!   transition.
//! - **Checks.** Every point must be finite with a normal of about unit
//!   length (renormalised); repeated points are dropped; the point `lift`
//!   above each stroke end must lie outside the object, which catches
//!   inward normals before the pen is sent through the object. The
//!   approach and retreat are not checked for clearance beyond that.
//! - **Distances.** Every mesh query (lift points, raising, the clearance
//!   bound) goes to a [`Clearance`] that holds only the faces near the
//!   strokes ([`REACH`]), so a re-plan costs in proportion to the pattern,
//!   not to the mesh; its answers are those of the whole mesh (the proof is
//!   in [`crate::clearance`] and [`crate::grid`]).

use schemars::JsonSchema;
use serde::{Deserialize, Serialize};

use robodraw_chart::SurfaceStrokes;
use robodraw_mesh::Mesh;

use crate::PathError;
use crate::around::{Hull, WayEnds, WayKey};
use crate::clearance::{Clearance, SignedDistance};
use crate::cubic::{self, End, Poly3};
use crate::geom::{
    add_scaled, cross, dist, dot, dot4, finite3, frame_from_quat, lerp, norm, quat_from_frame,
    reference_perpendicular, scale, slerp_dir, transport,
};
use crate::grid::Aabb;
use crate::order::{self, Oriented};

/// Order in which the strokes are drawn (`path.order`).
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Serialize, Deserialize, JsonSchema)]
#[serde(rename_all = "snake_case")]
pub enum StrokeOrder {
    /// As the pattern gives them, each stroke forward.
    #[default]
    Given,
    /// Shortest travel: greedy nearest neighbour with stroke reversal, then
    /// 2-opt (as vpype `linesort --two-opt`).
    Shortest,
}

/// Spline parameter (`path.parameterization`).
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Serialize, Deserialize, JsonSchema)]
#[serde(rename_all = "snake_case")]
pub enum Parameterization {
    /// Knot spacing = distance between the points; `s` is close to arc
    /// length in metres, so `|dx/ds| ≈ 1`.
    #[default]
    ChordLength,
    /// Knot spacing = square root of the distance (Lee's centripetal
    /// parameter): less overshoot where the point spacing changes abruptly.
    Centripetal,
}

/// Settings of the `spline` stage, SI units.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize, JsonSchema)]
pub struct SplineConfig {
    /// Pen lift between strokes, m (`path.lift_mm`). The travel keeps the tip
    /// at least `lift / 2` from the mesh.
    pub lift: f64,
    /// Stroke order (`path.order`).
    pub order: StrokeOrder,
    /// Distance between transition knots, m (`path.transition_spacing_mm`):
    /// the number of transition points is proportional to the distance
    /// (5.2.1).
    pub transition_spacing: f64,
    /// Spline parameter.
    pub parameterization: Parameterization,
    /// Largest turn of the pen axis between two transition keys, rad. Keeps
    /// the quaternion spline close to the great-circle interpolation.
    pub max_key_turn: f64,
    /// Arc-length window over which the surface normals are averaged along
    /// each stroke before they set the pen axis, m
    /// (`path.pen_axis_smoothing_mm`). 0 keeps the pen exactly along `-n`
    /// at every point, as in the thesis. On scanned meshes with face
    /// normals, a window of a few millimetres removes the facet-to-facet
    /// jitter of the pen axis, which otherwise forces the angular-speed
    /// limit to slow the drawing down.
    pub pen_axis_smoothing: f64,
    /// Length of the pen above its tip that must clear the object on every
    /// travel, m (`path.pen_length_mm`): the pen is checked as a segment
    /// from the tip up its axis, kept `lift / 2` from the mesh like the
    /// tip (a capsule of radius `lift / 2`). 0 (the default) checks the tip
    /// alone; [`PEN_LENGTH`] is the thesis pen.
    pub pen_length: f64,
}

impl Default for SplineConfig {
    fn default() -> Self {
        Self {
            lift: 0.010,
            order: StrokeOrder::Given,
            transition_spacing: 0.005,
            parameterization: Parameterization::ChordLength,
            max_key_turn: 10f64.to_radians(),
            pen_axis_smoothing: 0.0,
            pen_length: 0.0,
        }
    }
}

/// The thesis pen's length past the flange, m: d_e = 276 mm from the
/// wrist centre (table A.1) less the iiwa's 126 mm from the wrist centre to
/// the flange.
pub const PEN_LENGTH: f64 = 0.150;

impl SplineConfig {
    fn validate(&self) -> Result<(), PathError> {
        positive("path.lift_mm", self.lift * 1e3)?;
        positive("path.transition_spacing_mm", self.transition_spacing * 1e3)?;
        positive("path.max_key_turn_deg", self.max_key_turn.to_degrees())?;
        for (key, value) in [
            ("path.pen_axis_smoothing_mm", self.pen_axis_smoothing),
            ("path.pen_length_mm", self.pen_length),
        ] {
            if !(value.is_finite() && value >= 0.0) {
                return Err(PathError::BadConfig {
                    key,
                    value: value * 1e3,
                    requirement: "a finite number ≥ 0",
                });
            }
        }
        Ok(())
    }
}

/// `Err(BadConfig)` unless `value` is finite and > 0.
pub(crate) fn positive(key: &'static str, value: f64) -> Result<(), PathError> {
    if value.is_finite() && value > 0.0 {
        Ok(())
    } else {
        Err(PathError::BadConfig {
            key,
            value,
            requirement: "a finite number > 0",
        })
    }
}

/// Artifact of `spline`: the pen path as a chain of C2 spline segments, in
/// the object frame `j`.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize, JsonSchema)]
pub struct Curves {
    /// Segments in drawing order: approach, then strokes and transitions
    /// alternating, then retreat.
    pub segments: Vec<CurveSegment>,
    /// Spline pieces of all segments, concatenated in order.
    pub pieces: Vec<CurvePiece>,
    /// Figures for the report.
    pub report: SplineReport,
}

/// What a segment is for.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize, JsonSchema)]
#[serde(rename_all = "snake_case")]
pub enum SegmentKind {
    /// Descent from `lift` above the first stroke's start onto it.
    Approach,
    /// Drawing one stroke (contact mode 1).
    Draw {
        /// Index of the stroke in the surface strokes.
        stroke: u32,
        /// Drawn from its last point to its first.
        reversed: bool,
    },
    /// Lift, travel and descent between two strokes (contact mode 0).
    Transition {
        /// Stroke index the pen leaves.
        from: u32,
        /// Stroke index the pen goes to.
        to: u32,
    },
    /// Rise from the last stroke's end to `lift` above it.
    Retreat,
}

impl SegmentKind {
    /// Whether the pen is in contact (drawing) in this segment.
    pub fn is_draw(&self) -> bool {
        matches!(self, SegmentKind::Draw { .. })
    }
}

/// One segment: a run of spline pieces with a common parameter `s` from 0
/// to `length`.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize, JsonSchema)]
pub struct CurveSegment {
    /// What the segment is for.
    pub kind: SegmentKind,
    /// Index of its first piece in [`Curves::pieces`].
    pub first_piece: u32,
    /// Number of pieces (at least 1; a one-point stroke has one piece of
    /// length 0).
    pub piece_count: u32,
    /// Parameter length (sum of the piece lengths); metres for chord length.
    pub length: f64,
    /// Transitions: a proven lower bound of the travel part's distance to
    /// the mesh, m (at least `lift / 2`; see the module documentation).
    pub min_clearance: Option<f64>,
    /// Transitions: whether travel knots had to be raised above `lift`.
    pub raised: bool,
    /// Transitions: whether the travel goes round the object (out of its
    /// bounding polytope and along it, [`crate::around`]) because no raised
    /// travel cleared the mesh.
    pub around: bool,
}

/// One cubic piece, in the local parameter `u ∈ [0, length]`.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize, JsonSchema)]
pub struct CurvePiece {
    /// Parameter length of the piece.
    pub length: f64,
    /// Position `x, y, z` (m) as cubics `c0 + c1 u + c2 u² + c3 u³`.
    pub position: [Poly3; 3],
    /// Unnormalised quaternion `w, x, y, z` as cubics; the orientation is
    /// this divided by its norm.
    pub orientation: [Poly3; 4],
}

/// Figures of the `spline` stage for the report.
#[derive(Clone, Debug, Default, PartialEq, Serialize, Deserialize, JsonSchema)]
pub struct SplineReport {
    /// Strokes drawn.
    pub strokes: u32,
    /// Stroke points used (after dropping repeated points).
    pub points: u32,
    /// Consecutive repeated points dropped (closer than 1 nm).
    pub repeated_points_dropped: u32,
    /// Strokes drawn backwards by the order.
    pub reversed_strokes: u32,
    /// Straight travel between strokes in the given order, m.
    pub travel_given: f64,
    /// Straight travel between strokes in the chosen order, m.
    pub travel_ordered: f64,
    /// Parameter length of all drawing segments (m for chord length).
    pub draw_length: f64,
    /// Parameter length of all transitions, approach and retreat.
    pub transition_length: f64,
    /// Transitions whose travel had to be raised to clear the mesh.
    pub raised_transitions: u32,
    /// Transitions that go round the object.
    pub around_transitions: u32,
    /// Smallest proven travel clearance over all transitions, m.
    pub min_clearance: Option<f64>,
}

/// Stroke points are considered repeated below this distance, m.
const REPEAT_EPS: f64 = 1e-9;
/// Rebuilds of a transition with doubled knot density before giving up.
const TRANSITION_RETRIES: usize = 5;

/// A validated stroke: positions and unit normals, and the input indices
/// of its first and last point (for messages).
struct Clean {
    points: Vec<[f64; 3]>,
    normals: Vec<[f64; 3]>,
    first_index: usize,
    last_index: usize,
}

/// Runs the `spline` stage. See the module documentation for the design.
///
/// Distances to the mesh come from a [`Clearance`] whose reach is the box
/// of the stroke points grown by [`REACH`] lifts: every query the stage
/// makes is answered exactly as from the whole mesh (see
/// [`crate::clearance`]), and those whose nearest surface point lies within
/// the reach, which are all of them on ordinary patterns, look only at the
/// faces in it.
pub fn spline(
    strokes: &SurfaceStrokes,
    mesh: &Mesh,
    cfg: &SplineConfig,
) -> Result<Curves, PathError> {
    let input = Input::new(strokes, cfg)?;
    let points = input.clean.iter().flat_map(|c| c.points.iter().copied());
    let reach = Aabb::around(points, REACH * cfg.lift).expect("strokes have points");
    let clearance = Clearance::near(mesh, reach)?;
    input.plan(cfg, &clearance)
}

/// [`spline()`] with distances to the object from `distance` instead of a
/// [`Clearance`] of a mesh; for comparing distance structures.
pub fn spline_on(
    strokes: &SurfaceStrokes,
    distance: &dyn SignedDistance,
    cfg: &SplineConfig,
) -> Result<Curves, PathError> {
    Input::new(strokes, cfg)?.plan(cfg, distance)
}

/// How far the reach of the distance queries extends beyond the stroke
/// points, in lifts. The stage queries points within about two lifts of
/// the strokes (lift points and travel knots a lift up, raised knots up to
/// a lift more) whose nearest surface point is about a lift away; three
/// lifts keep those inside the reach. A query beyond it is still exact,
/// from a grid of the whole mesh.
pub const REACH: f64 = 3.0;

/// Validated strokes with their order.
struct Input {
    clean: Vec<Clean>,
    dropped: u32,
}

impl Input {
    fn new(strokes: &SurfaceStrokes, cfg: &SplineConfig) -> Result<Self, PathError> {
        cfg.validate()?;
        let (mut clean, dropped) = clean_strokes(strokes)?;
        if cfg.pen_axis_smoothing > 0.0 {
            for c in &mut clean {
                c.normals = smooth_normals(&c.points, &c.normals, cfg.pen_axis_smoothing);
            }
        }
        Ok(Self { clean, dropped })
    }

    /// Orders the strokes, checks the lift points and builds the segments.
    fn plan(self, cfg: &SplineConfig, distance: &dyn SignedDistance) -> Result<Curves, PathError> {
        let clean = self.clean;
        let endpoints: Vec<_> = clean
            .iter()
            .map(|c| (c.points[0], *c.points.last().expect("non-empty")))
            .collect();
        let given = order::given(clean.len());
        let chosen = match cfg.order {
            StrokeOrder::Given => given.clone(),
            StrokeOrder::Shortest => order::shortest(&endpoints),
        };
        check_lift_points(&clean, cfg.lift, distance)?;

        let mut b = Builder::new(cfg);
        let first = oriented(&clean[chosen[0].stroke], chosen[0]);
        b.approach(first.0[0], first.1[0]);
        let mut prev: Option<(Oriented, [f64; 3], [f64; 3])> = None;
        for &o in &chosen {
            let (pts, nrm) = oriented(&clean[o.stroke], o);
            if let Some((from, p, n)) = prev {
                b.transition(
                    Hop {
                        from: from.stroke,
                        to: o.stroke,
                        p,
                        n,
                        q: pts[0],
                        m: nrm[0],
                    },
                    distance,
                )?;
            }
            b.draw(o, &pts, &nrm, distance)?;
            prev = Some((
                o,
                *pts.last().expect("non-empty"),
                *nrm.last().expect("non-empty"),
            ));
        }
        let (_, p, n) = prev.expect("at least one stroke");
        b.retreat(p, n);

        let report = SplineReport {
            strokes: clean.len() as u32,
            points: clean.iter().map(|c| c.points.len() as u32).sum(),
            repeated_points_dropped: self.dropped,
            reversed_strokes: chosen.iter().filter(|o| o.reversed).count() as u32,
            travel_given: order::travel(&given, &endpoints),
            travel_ordered: order::travel(&chosen, &endpoints),
            ..SplineReport::default()
        };
        Ok(b.finish(report))
    }
}

/// The pen leaves and reaches every stroke along its normal, so the point
/// `lift` above each stroke end must lie outside the object. When it does
/// not, the normals point inward (or the lift does not fit above the
/// surface there), and the approach, retreat or a transition would go
/// through the object: refuse with the place.
fn check_lift_points(
    clean: &[Clean],
    lift: f64,
    clearance: &dyn SignedDistance,
) -> Result<(), PathError> {
    for (stroke, c) in clean.iter().enumerate() {
        let last = c.points.len() - 1;
        for (point, i) in [(c.first_index, 0), (c.last_index, last)] {
            let above = add_scaled(c.points[i], c.normals[i], lift);
            let d = clearance.signed(above);
            if d <= 0.0 {
                return Err(PathError::LiftInside {
                    stroke,
                    point,
                    depth_mm: -d * 1e3,
                    lift_mm: lift * 1e3,
                });
            }
        }
    }
    Ok(())
}

/// The stroke's points and normals in drawing direction.
fn oriented(c: &Clean, o: Oriented) -> (Vec<[f64; 3]>, Vec<[f64; 3]>) {
    let (mut p, mut n) = (c.points.clone(), c.normals.clone());
    if o.reversed {
        p.reverse();
        n.reverse();
    }
    (p, n)
}

/// Checks every point, normalises slightly-off normals and drops repeated
/// points. Returns the strokes and the number of points dropped.
fn clean_strokes(strokes: &SurfaceStrokes) -> Result<(Vec<Clean>, u32), PathError> {
    if strokes.strokes.is_empty() {
        return Err(PathError::NoStrokes);
    }
    let mut dropped = 0;
    let mut out = Vec::with_capacity(strokes.strokes.len());
    for (si, stroke) in strokes.strokes.iter().enumerate() {
        if stroke.points.is_empty() {
            return Err(PathError::EmptyStroke { stroke: si });
        }
        let mut c = Clean {
            points: Vec::new(),
            normals: Vec::new(),
            first_index: 0,
            last_index: 0,
        };
        for (pi, sp) in stroke.points.iter().enumerate() {
            if !finite3(sp.position) {
                return Err(PathError::NonFinite {
                    stroke: si,
                    point: pi,
                    what: "position",
                    value: sp.position,
                });
            }
            let len = norm(sp.normal);
            if !(0.5..=1.5).contains(&len) {
                return Err(PathError::BadNormal {
                    stroke: si,
                    point: pi,
                    normal: sp.normal,
                    length: len,
                });
            }
            if c.points
                .last()
                .is_some_and(|&q| dist(q, sp.position) < REPEAT_EPS)
            {
                dropped += 1;
                continue;
            }
            c.last_index = pi;
            c.points.push(sp.position);
            c.normals.push(scale(sp.normal, 1.0 / len));
        }
        out.push(c);
    }
    Ok((out, dropped))
}

/// Averages each normal with those within `window / 2` of arc length on
/// either side (a box filter, two pointers, O(n)) and renormalises. A
/// normal sum that cancels (a fold) keeps the point's own normal.
fn smooth_normals(points: &[[f64; 3]], normals: &[[f64; 3]], window: f64) -> Vec<[f64; 3]> {
    let mut s = vec![0.0; points.len()];
    for i in 1..points.len() {
        s[i] = s[i - 1] + dist(points[i - 1], points[i]);
    }
    let (mut lo, mut hi) = (0, 0);
    let mut sum = [0.0; 3];
    let half = 0.5 * window;
    (0..points.len())
        .map(|i| {
            while hi < points.len() && s[hi] <= s[i] + half {
                sum = add_scaled(sum, normals[hi], 1.0);
                hi += 1;
            }
            while s[lo] < s[i] - half {
                sum = add_scaled(sum, normals[lo], -1.0);
                lo += 1;
            }
            let n = norm(sum);
            if n > 1e-6 * (hi - lo) as f64 {
                scale(sum, 1.0 / n)
            } else {
                normals[i]
            }
        })
        .collect()
}

/// A key of a segment: position, pen axis, whether it belongs to the
/// travel part of a transition (checked for clearance), and a lower bound
/// of its distance to the mesh when one is known (a raised travel knot is
/// at least `lift` clear), which saves a query.
#[derive(Clone, Copy)]
struct Key {
    p: [f64; 3],
    z: [f64; 3],
    travel: bool,
    clear: Option<f64>,
}

/// How a segment's travel was made (nothing but the lift for segments
/// without one).
#[derive(Clone, Copy, PartialEq, Eq)]
enum Travel {
    /// Along the interpolated normals, `lift` up.
    Lifted,
    /// Some travel knots raised further to clear the mesh.
    Raised,
    /// Round the object's bounding polytope.
    Around,
}

/// End tangent of a segment.
#[derive(Clone, Copy)]
enum Tangent {
    /// Natural end.
    Free,
    /// Leave/arrive along this unit direction.
    Along([f64; 3]),
}

/// The running tool frame, carried through the whole path.
#[derive(Clone, Copy)]
struct Frame {
    z: [f64; 3],
    x: [f64; 3],
    q: [f64; 4],
}

impl Frame {
    fn seed(z: [f64; 3]) -> Self {
        let x = reference_perpendicular(z);
        Self {
            z,
            x,
            q: quat_from_frame(x, cross(z, x), z),
        }
    }

    /// Moves the frame to pen axis `z` by parallel transport, returns the
    /// sign-continuous quaternion.
    fn advance(&mut self, z: [f64; 3]) -> [f64; 4] {
        self.x = transport(self.x, self.z, z);
        self.z = z;
        let mut q = quat_from_frame(self.x, cross(z, self.x), z);
        if dot4(q, self.q) < 0.0 {
            q = [-q[0], -q[1], -q[2], -q[3]];
        }
        self.q = q;
        q
    }
}

/// A transition to build: from `p` (normal `n`) on stroke `from` to `q`
/// (normal `m`) on stroke `to`.
#[derive(Clone, Copy)]
struct Hop {
    from: usize,
    to: usize,
    p: [f64; 3],
    n: [f64; 3],
    q: [f64; 3],
    m: [f64; 3],
}

/// Pieces of one segment before they are committed.
struct Built {
    pieces: Vec<CurvePiece>,
    /// For each piece: both ends are travel keys.
    travel: Vec<bool>,
    /// For each key: known lower bound of its distance to the mesh.
    clear: Vec<Option<f64>>,
    frame: Frame,
}

struct Builder<'a> {
    cfg: &'a SplineConfig,
    frame: Option<Frame>,
    pieces: Vec<CurvePiece>,
    segments: Vec<CurveSegment>,
}

impl<'a> Builder<'a> {
    fn new(cfg: &'a SplineConfig) -> Self {
        Self {
            cfg,
            frame: None,
            pieces: Vec::new(),
            segments: Vec::new(),
        }
    }

    fn approach(&mut self, p: [f64; 3], n: [f64; 3]) {
        let l = self.cfg.lift;
        let z = scale(n, -1.0);
        let keys = [
            p_key(add_scaled(p, n, l), z),
            p_key(add_scaled(p, n, 0.5 * l), z),
            p_key(p, z),
        ];
        let built = self.build(&keys, Tangent::Along(z), Tangent::Along(z));
        self.commit(SegmentKind::Approach, built, None, Travel::Lifted);
    }

    fn retreat(&mut self, p: [f64; 3], n: [f64; 3]) {
        let l = self.cfg.lift;
        let z = scale(n, -1.0);
        let keys = [
            p_key(p, z),
            p_key(add_scaled(p, n, 0.5 * l), z),
            p_key(add_scaled(p, n, l), z),
        ];
        let built = self.build(&keys, Tangent::Along(n), Tangent::Along(n));
        self.commit(SegmentKind::Retreat, built, None, Travel::Lifted);
    }

    fn draw(
        &mut self,
        o: Oriented,
        pts: &[[f64; 3]],
        nrm: &[[f64; 3]],
        clearance: &dyn SignedDistance,
    ) -> Result<(), PathError> {
        let keys: Vec<Key> = pts
            .iter()
            .zip(nrm)
            .map(|(&p, &n)| p_key(p, scale(n, -1.0)))
            .collect();
        let built = self.build(&keys, Tangent::Free, Tangent::Free);
        self.pen_clear_while_drawing(o.stroke, &built, clearance)?;
        let kind = SegmentKind::Draw {
            stroke: o.stroke as u32,
            reversed: o.reversed,
        };
        self.commit(kind, built, None, Travel::Lifted);
        Ok(())
    }

    /// While the tip draws, the pen from two lifts up keeps `lift / 2`
    /// from the mesh (see the module documentation): a pen leaning into a
    /// wall beside the stroke is refused. Nothing to check for a pen no
    /// longer than the lift.
    fn pen_clear_while_drawing(
        &self,
        stroke: usize,
        built: &Built,
        clearance: &dyn SignedDistance,
    ) -> Result<(), PathError> {
        let (from, length) = (DRAW_PEN_FROM * self.cfg.lift, self.cfg.pen_length);
        if length <= from {
            return Ok(());
        }
        let span = PenSpan { from, to: length };
        let (min, at) = pen_clearance(built, clearance, self.required(), span, Pieces::All);
        if min >= self.required() {
            return Ok(());
        }
        Err(PathError::PenTouches {
            stroke,
            clearance_mm: min * 1e3,
            required_mm: self.required() * 1e3,
            at_mm: scale(at, 1e3),
        })
    }

    /// Builds a transition that keeps the pen `lift / 2` from the mesh:
    /// raised along the normals, retried with denser travel knots, and round
    /// the object when no raised travel clears it (see the module
    /// documentation).
    fn transition(&mut self, hop: Hop, clearance: &dyn SignedDistance) -> Result<(), PathError> {
        let kind = SegmentKind::Transition {
            from: hop.from as u32,
            to: hop.to as u32,
        };
        let refusal = match self.raised_travel(hop, clearance) {
            Ok((built, min, travel)) => {
                // No travel pieces (the next stroke starts where this one
                // ended): nothing to bound.
                self.commit(kind, built, min.is_finite().then_some(min), travel);
                return Ok(());
            }
            Err(e) => e,
        };
        let round = clearance
            .hull()
            .and_then(|hull| self.travel_round(hop, hull, clearance));
        let (built, min) = round.ok_or(refusal)?;
        self.commit(kind, built, Some(min), Travel::Around);
        Ok(())
    }

    /// The travel raised along the interpolated normals, with its proven
    /// clearance; doubles the travel knots a few times before refusing.
    fn raised_travel(
        &self,
        hop: Hop,
        clearance: &dyn SignedDistance,
    ) -> Result<(Built, f64, Travel), PathError> {
        let l = self.cfg.lift;
        let (a, b) = (add_scaled(hop.p, hop.n, l), add_scaled(hop.q, hop.m, l));
        let turn = dot(hop.n, hop.m).clamp(-1.0, 1.0).acos();
        let by_distance = (dist(a, b) / self.cfg.transition_spacing).ceil();
        let by_turn = (turn / self.cfg.max_key_turn).ceil();
        let mut count = by_distance.max(by_turn).max(1.0) as usize;
        let via = clearance.probe(lerp(a, b, 0.5)).outward(lerp(a, b, 0.5));
        let via = if norm(via) > 0.5 {
            via
        } else {
            reference_perpendicular(hop.n)
        };
        let mut worst = (f64::INFINITY, a);
        for _ in 0..TRANSITION_RETRIES {
            let (keys, raised) = self.transition_keys(hop, count, via, clearance)?;
            let (built, min, at) = self.proven_travel(hop, &keys, clearance);
            if min >= self.required() {
                let travel = if raised {
                    Travel::Raised
                } else {
                    Travel::Lifted
                };
                return Ok((built, min, travel));
            }
            worst = (min, at);
            count *= 2;
        }
        Err(PathError::Clearance {
            from: hop.from,
            to: hop.to,
            clearance_mm: worst.0 * 1e3,
            required_mm: self.required() * 1e3,
            at_mm: scale(worst.1, 1e3),
        })
    }

    /// The travel round the object ([`crate::around`]) with its proven
    /// clearance, keys halved in spacing and turn a few times; `None` if none
    /// clears the mesh.
    fn travel_round(
        &self,
        hop: Hop,
        hull: &Hull,
        clearance: &dyn SignedDistance,
    ) -> Option<(Built, f64)> {
        let ends = WayEnds {
            p: hop.p,
            n: hop.n,
            q: hop.q,
            m: hop.m,
        };
        let (mut spacing, mut turn) = (self.cfg.transition_spacing, self.cfg.max_key_turn);
        for _ in 0..TRANSITION_RETRIES {
            let way = hull.way_round(ends, self.cfg.lift, spacing, turn);
            let keys = self.round_keys(hop, &way, spacing);
            let (built, min, _) = self.proven_travel(hop, &keys, clearance);
            if min >= self.required() {
                return Some((built, min));
            }
            spacing *= 0.5;
            turn *= 0.5;
        }
        None
    }

    /// Keys of a travel round the object: off the stroke along `n` to
    /// `lift`, on along `n` to the way's first key, the way, and down the
    /// same way to the next stroke.
    fn round_keys(&self, hop: Hop, way: &[WayKey], spacing: f64) -> Vec<Key> {
        let l = self.cfg.lift;
        let (zn, zm) = (scale(hop.n, -1.0), scale(hop.m, -1.0));
        let travel = |p: [f64; 3], z: [f64; 3]| Key {
            p,
            z,
            travel: true,
            clear: None,
        };
        let straight = |from: [f64; 3], to: [f64; 3], z: [f64; 3]| {
            let count = (dist(from, to) / spacing).ceil().max(1.0) as usize;
            (0..=count).map(move |k| travel(lerp(from, to, k as f64 / count as f64), z))
        };
        let first = way.first().expect("a way has its two exit points");
        let last = way.last().expect("a way has its two exit points");
        let mut keys = vec![
            p_key(hop.p, zn),
            p_key(add_scaled(hop.p, hop.n, 0.5 * l), zn),
        ];
        keys.extend(straight(add_scaled(hop.p, hop.n, l), first.p, zn));
        keys.extend(way.iter().map(|w| travel(w.p, scale(w.up, -1.0))));
        keys.extend(straight(last.p, add_scaled(hop.q, hop.m, l), zm));
        keys.push(p_key(add_scaled(hop.q, hop.m, 0.5 * l), zm));
        keys.push(p_key(hop.q, zm));
        keys
    }

    /// The clearance every travel keeps: `lift / 2`.
    fn required(&self) -> f64 {
        0.5 * self.cfg.lift
    }

    /// The transition through `keys`, leaving and arriving along the
    /// normals, with the pen's proven clearance and where it is least.
    fn proven_travel(
        &self,
        hop: Hop,
        keys: &[Key],
        clearance: &dyn SignedDistance,
    ) -> (Built, f64, [f64; 3]) {
        let built = self.build(
            keys,
            Tangent::Along(hop.n),
            Tangent::Along(scale(hop.m, -1.0)),
        );
        let (min, at) = pen_clearance(
            &built,
            clearance,
            self.required(),
            self.travel_pen(),
            Pieces::Travel,
        );
        (built, min, at)
    }

    /// The part of the pen a travel keeps clear: from the tip up.
    fn travel_pen(&self) -> PenSpan {
        PenSpan {
            from: 0.0,
            to: self.cfg.pen_length,
        }
    }

    /// Keys of a transition with `count` travel intervals; travel knots
    /// below `lift` are raised along their up direction.
    fn transition_keys(
        &self,
        hop: Hop,
        count: usize,
        via: [f64; 3],
        clearance: &dyn SignedDistance,
    ) -> Result<(Vec<Key>, bool), PathError> {
        let l = self.cfg.lift;
        let (zn, zm) = (scale(hop.n, -1.0), scale(hop.m, -1.0));
        let (a, b) = (add_scaled(hop.p, hop.n, l), add_scaled(hop.q, hop.m, l));
        let mut keys = vec![
            p_key(hop.p, zn),
            p_key(add_scaled(hop.p, hop.n, 0.5 * l), zn),
        ];
        keys.push(Key {
            p: a,
            z: zn,
            travel: true,
            clear: None,
        });
        let mut raised = false;
        for k in 1..count {
            let t = k as f64 / count as f64;
            let up = slerp_dir(hop.n, hop.m, t, via);
            let on_line = lerp(a, b, t);
            let p = clearance
                .raise(on_line, up, l)
                .ok_or(PathError::Clearance {
                    from: hop.from,
                    to: hop.to,
                    clearance_mm: clearance.signed(on_line) * 1e3,
                    required_mm: 0.5 * l * 1e3,
                    at_mm: scale(on_line, 1e3),
                })?;
            raised |= p != on_line;
            keys.push(Key {
                p,
                z: scale(up, -1.0),
                travel: true,
                clear: Some(l),
            });
        }
        keys.push(Key {
            p: b,
            z: zm,
            travel: true,
            clear: None,
        });
        keys.push(p_key(add_scaled(hop.q, hop.m, 0.5 * l), zm));
        keys.push(p_key(hop.q, zm));
        Ok((keys, raised))
    }

    /// Splines one segment through `keys` (repeated keys dropped), carrying
    /// a copy of the running frame.
    fn build(&self, keys: &[Key], start: Tangent, end: Tangent) -> Built {
        let mut kept: Vec<Key> = Vec::with_capacity(keys.len());
        for k in keys {
            if kept.last().is_none_or(|l| dist(l.p, k.p) >= REPEAT_EPS) {
                kept.push(*k);
            }
        }
        let mut frame = self.frame.unwrap_or_else(|| Frame::seed(kept[0].z));
        let quats: Vec<[f64; 4]> = kept.iter().map(|k| frame.advance(k.z)).collect();
        let points: Vec<[f64; 3]> = kept.iter().map(|k| k.p).collect();
        if kept.len() == 1 {
            let piece = constant_piece(points[0], quats[0]);
            return Built {
                pieces: vec![piece],
                travel: vec![false],
                clear: vec![None],
                frame,
            };
        }
        let spacing: Vec<f64> = points
            .windows(2)
            .map(|w| match self.cfg.parameterization {
                Parameterization::ChordLength => dist(w[0], w[1]),
                Parameterization::Centripetal => dist(w[0], w[1]).sqrt(),
            })
            .collect();
        let last = points.len() - 1;
        // dx/ds at an end: the direction times chord / spacing of the end interval.
        let rate = |i: usize| dist(points[i], points[i + 1]) / spacing[i];
        let end_of = |t: Tangent, i: usize| match t {
            Tangent::Free => End::Natural,
            Tangent::Along(d) => End::Clamped(scale(d, rate(i))),
        };
        let pos = cubic::interpolate(&points, &spacing, end_of(start, 0), end_of(end, last - 1));
        let rot = cubic::interpolate(&quats, &spacing, End::Natural, End::Natural);
        let pieces = pos
            .into_iter()
            .zip(rot)
            .zip(&spacing)
            .map(|((position, orientation), &length)| CurvePiece {
                length,
                position,
                orientation,
            })
            .collect();
        let travel = kept
            .windows(2)
            .map(|w| w[0].travel && w[1].travel)
            .collect();
        Built {
            pieces,
            travel,
            clear: kept.iter().map(|k| k.clear).collect(),
            frame,
        }
    }

    fn commit(
        &mut self,
        kind: SegmentKind,
        built: Built,
        min_clearance: Option<f64>,
        travel: Travel,
    ) {
        self.frame = Some(built.frame);
        let length = built.pieces.iter().map(|p| p.length).sum();
        self.segments.push(CurveSegment {
            kind,
            first_piece: self.pieces.len() as u32,
            piece_count: built.pieces.len() as u32,
            length,
            min_clearance,
            raised: travel == Travel::Raised,
            around: travel == Travel::Around,
        });
        self.pieces.extend(built.pieces);
    }

    fn finish(self, mut report: SplineReport) -> Curves {
        for s in &self.segments {
            if s.kind.is_draw() {
                report.draw_length += s.length;
            } else {
                report.transition_length += s.length;
            }
            report.raised_transitions += u32::from(s.raised);
            report.around_transitions += u32::from(s.around);
            if let Some(c) = s.min_clearance {
                report.min_clearance = Some(report.min_clearance.map_or(c, |m: f64| m.min(c)));
            }
        }
        Curves {
            segments: self.segments,
            pieces: self.pieces,
            report,
        }
    }
}

/// A key that is not part of a transition's travel.
fn p_key(p: [f64; 3], z: [f64; 3]) -> Key {
    Key {
        p,
        z,
        travel: false,
        clear: None,
    }
}

/// A piece of length 0 that stays at `p` with orientation `q` (a one-point
/// stroke: the pen touches down and lifts).
fn constant_piece(p: [f64; 3], q: [f64; 4]) -> CurvePiece {
    CurvePiece {
        length: 0.0,
        position: std::array::from_fn(|k| [p[k], 0.0, 0.0, 0.0]),
        orientation: std::array::from_fn(|k| [q[k], 0.0, 0.0, 0.0]),
    }
}

/// Position of piece `c` at `u`.
pub(crate) fn position_at(c: &CurvePiece, u: f64) -> [f64; 3] {
    std::array::from_fn(|k| cubic::eval(&c.position[k], u).0)
}

/// A lower bound of the signed distance from the pen to the mesh over the
/// travel pieces, and the place where it is attained (or where the pen came
/// too close). The pen is the segment from the tip `pen_length` up its axis.
///
/// Rigorous up to a 1/256 subdivision of a piece: the signed distance is
/// 1-Lipschitz, so the distance of the pen is too, and over `Δu` the pen
/// moves at most `(speed + pen_length · turn rate) · Δu` (bounds of the
/// piece's cubics, [`speed_bound`], [`turn_bound`]); on an interval whose
/// ends are `d0` and `d1` from the mesh every point is at least
/// `(d0 + d1 − rate · Δu) / 2` away; an interval where that is below
/// `required` is halved. The distance of the pen at one `u` is bounded the
/// same way along its axis ([`pen_distance`]). Knot distances are shared by
/// neighbouring pieces, and the known bound of a raised knot (tip only) is
/// used without a query when there is no pen to check.
fn pen_clearance(
    built: &Built,
    clearance: &dyn SignedDistance,
    required: f64,
    pen: PenSpan,
    pieces: Pieces,
) -> (f64, [f64; 3]) {
    let mut worst = (f64::INFINITY, [0.0; 3]);
    let mut note = |d: f64, p: [f64; 3]| {
        if d < worst.0 {
            worst = (d, p);
        }
    };
    let probe = |u: f64, piece: &CurvePiece| pen_distance(piece, u, pen, required, clearance);
    let tip_only = pen.from == 0.0 && pen.to == 0.0;
    let known_clear = |i: usize| built.clear[i].filter(|_| tip_only);
    let mut known: Option<(usize, f64)> = None;
    let mut stack = Vec::new();
    for (i, piece) in built
        .pieces
        .iter()
        .enumerate()
        .filter(|(i, _)| pieces == Pieces::All || built.travel[*i])
    {
        let speed = if pen.to > 0.0 {
            speed_bound(piece) + pen.to * turn_bound(piece)
        } else {
            speed_bound(piece)
        };
        let d0 = match (known_clear(i), known) {
            (Some(d), _) => d,
            (None, Some((j, d))) if j + 1 == i => d,
            _ => probe(0.0, piece),
        };
        let d1 = known_clear(i + 1).unwrap_or_else(|| probe(piece.length, piece));
        known = Some((i, d1));
        stack.push((0.0, d0, piece.length, d1, 0u32));
        while let Some((u0, d0, u1, d1, depth)) = stack.pop() {
            let bound = 0.5 * (d0 + d1 - speed * (u1 - u0));
            if bound >= required {
                note(bound.min(d0).min(d1), position_at(piece, u0));
                continue;
            }
            if d0 < required || d1 < required || depth == 8 {
                let (d, u) = if d0 <= d1 { (d0, u0) } else { (d1, u1) };
                note(d, position_at(piece, u));
                continue;
            }
            let mid = 0.5 * (u0 + u1);
            let dm = probe(mid, piece);
            stack.push((u0, d0, mid, dm, depth + 1));
            stack.push((mid, dm, u1, d1, depth + 1));
        }
    }
    worst
}

/// A lower bound of the signed distance from the pen at `u` of `piece` to
/// the mesh: the segment of the pen axis from `pen.from` to `pen.to` above
/// the tip, bounded by the 1-Lipschitz rule along the axis (an interval of
/// the axis whose ends are `d0`, `d1` away is at least `(d0 + d1 − Δh) / 2`
/// away), halving intervals below `required` down to 1/1024 of the span.
/// Stops at the first point nearer than `required`.
fn pen_distance(
    piece: &CurvePiece,
    u: f64,
    pen: PenSpan,
    required: f64,
    clearance: &dyn SignedDistance,
) -> f64 {
    let tip = position_at(piece, u);
    if pen.to == 0.0 {
        return clearance.signed(tip);
    }
    let q: [f64; 4] = std::array::from_fn(|k| cubic::eval(&piece.orientation[k], u).0);
    let up = scale(frame_from_quat(normalize4(q))[2], -1.0);
    // A lower bound of the signed distance of the axis point at `h`: the
    // cheap far bound where that alone keeps `required` (a query that far
    // out costs the most and the exact answer matters the least), the exact
    // signed distance elsewhere.
    let at = |h: f64| {
        let x = add_scaled(tip, up, h);
        match clearance.far_bound(x) {
            far if far >= required => far,
            _ => clearance.signed(x),
        }
    };
    let d_from = if pen.from == 0.0 {
        clearance.signed(tip)
    } else {
        at(pen.from)
    };
    if d_from < required {
        return d_from;
    }
    let mut lowest = d_from;
    let mut stack = vec![(pen.from, d_from, pen.to, at(pen.to), 0u32)];
    while let Some((h0, d0, h1, d1, depth)) = stack.pop() {
        let bound = 0.5 * (d0 + d1 - (h1 - h0));
        if bound >= required {
            lowest = lowest.min(bound);
            continue;
        }
        if d1 < required || depth == 10 {
            return d1.min(bound);
        }
        let hm = 0.5 * (h0 + h1);
        let dm = at(hm);
        stack.push((hm, dm, h1, d1, depth + 1));
        stack.push((h0, d0, hm, dm, depth + 1));
    }
    lowest
}

/// While drawing, the pen is checked from this many lifts above the tip up.
/// Below that the pen is the tip's cone, meant to be near the surface; and
/// on a scanned surface (the bunny) with smoothed pen axes one lift up the
/// axis is often a little under `lift / 2` from a bump beside the stroke,
/// which no pen touches. Two lifts keep every real collision (a wall the pen
/// leans into, an ear) and none of those.
const DRAW_PEN_FROM: f64 = 2.0;

/// The part of the pen axis a clearance check covers, m above the tip.
#[derive(Clone, Copy)]
struct PenSpan {
    from: f64,
    to: f64,
}

/// Which pieces of a segment a clearance check covers.
#[derive(Clone, Copy, PartialEq, Eq)]
enum Pieces {
    /// Those between two travel keys (transitions).
    Travel,
    /// All (a drawing segment).
    All,
}

/// `q / |q|`.
fn normalize4(q: [f64; 4]) -> [f64; 4] {
    let n = dot4(q, q).sqrt();
    [q[0] / n, q[1] / n, q[2] / n, q[3] / n]
}

/// Upper bound of the rate `|dz/du|` at which the pen axis turns over a
/// piece: the orientation is `q / |q|` with `q` the quaternion cubics, and
/// `|d(q/|q|)/du| ≤ |q′| / |q|`, the axis turning at twice that. `|q′|` is
/// bounded like [`speed_bound`] and `|q|` from below by `|q(0)| − h·|q′|`;
/// infinite where that bound is not positive (the bisection then reports
/// the piece as too close rather than guess).
pub(crate) fn turn_bound(c: &CurvePiece) -> f64 {
    let h = c.length;
    let coef = |k: usize| {
        let v: [f64; 4] = std::array::from_fn(|i| c.orientation[i][k]);
        dot4(v, v).sqrt()
    };
    let rate = coef(1) + 2.0 * coef(2) * h + 3.0 * coef(3) * h * h;
    let low = coef(0) - h * rate;
    if low > 0.0 {
        2.0 * rate / low
    } else {
        f64::INFINITY
    }
}

/// Upper bound of `|dx/du|` over a piece: `|c1| + 2|c2| h + 3|c3| h²`.
pub(crate) fn speed_bound(c: &CurvePiece) -> f64 {
    let h = c.length;
    let n = |k: usize| norm([c.position[0][k], c.position[1][k], c.position[2][k]]);
    n(1) + 2.0 * n(2) * h + 3.0 * n(3) * h * h
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::fixtures;

    #[test]
    fn rejects_bad_strokes_with_their_place() {
        let mut s = fixtures::plane_pattern(3, 20);
        s.strokes[1].points[4].normal = [0.0, 0.0, 0.0];
        let mesh = fixtures::plane_mesh(0.3, 10);
        let err = spline(&s, &mesh, &SplineConfig::default()).unwrap_err();
        assert!(
            matches!(
                err,
                PathError::BadNormal {
                    stroke: 1,
                    point: 4,
                    ..
                }
            ),
            "{err}"
        );
        s.strokes[1].points[4].normal = [0.0, 0.0, 1.0];
        s.strokes[2].points[0].position[1] = f64::NAN;
        let err = spline(&s, &mesh, &SplineConfig::default()).unwrap_err();
        assert!(
            matches!(
                err,
                PathError::NonFinite {
                    stroke: 2,
                    point: 0,
                    ..
                }
            ),
            "{err}"
        );
        s.strokes[2].points.clear();
        let err = spline(&s, &mesh, &SplineConfig::default()).unwrap_err();
        assert!(matches!(err, PathError::EmptyStroke { stroke: 2 }), "{err}");
        s.strokes.clear();
        assert!(matches!(
            spline(&s, &mesh, &SplineConfig::default()),
            Err(PathError::NoStrokes)
        ));
    }

    #[test]
    fn inward_normals_are_refused_with_the_place() {
        let mut s = fixtures::plane_pattern(2, 10);
        for p in &mut s.strokes[1].points {
            p.normal = [0.0, 0.0, -1.0];
        }
        let mesh = fixtures::plane_mesh(0.3, 10);
        let err = spline(&s, &mesh, &SplineConfig::default()).unwrap_err();
        assert!(
            matches!(
                err,
                PathError::LiftInside {
                    stroke: 1,
                    point: 0,
                    ..
                }
            ),
            "{err}"
        );
        assert!(err.to_string().contains("point out of the object"), "{err}");
    }

    #[test]
    fn rejects_bad_config() {
        let s = fixtures::plane_pattern(2, 10);
        let mesh = fixtures::plane_mesh(0.3, 10);
        let cfg = SplineConfig {
            lift: 0.0,
            ..SplineConfig::default()
        };
        let err = spline(&s, &mesh, &cfg).unwrap_err();
        assert!(err.to_string().contains("path.lift_mm"), "{err}");
    }

    #[test]
    fn segments_alternate_and_meet() {
        let s = fixtures::plane_pattern(4, 30);
        let mesh = fixtures::plane_mesh(0.3, 10);
        let c = spline(&s, &mesh, &SplineConfig::default()).unwrap();
        let kinds: Vec<_> = c.segments.iter().map(|s| s.kind).collect();
        assert_eq!(kinds.len(), 1 + 4 + 3 + 1);
        assert_eq!(kinds[0], SegmentKind::Approach);
        assert_eq!(*kinds.last().unwrap(), SegmentKind::Retreat);
        for (i, k) in kinds[1..kinds.len() - 1].iter().enumerate() {
            assert_eq!(k.is_draw(), i % 2 == 0, "segment {}", i + 1);
        }
        // Consecutive segments meet in position and orientation.
        for w in c.segments.windows(2) {
            let last = &c.pieces[(w[0].first_piece + w[0].piece_count - 1) as usize];
            let first = &c.pieces[w[1].first_piece as usize];
            let end = position_at(last, last.length);
            assert!(dist(end, position_at(first, 0.0)) < 1e-12);
            let q0: [f64; 4] =
                std::array::from_fn(|k| cubic::eval(&last.orientation[k], last.length).0);
            let q1: [f64; 4] = std::array::from_fn(|k| first.orientation[k][0]);
            assert!(dot4(q0, q1) > 1.0 - 1e-12);
        }
    }

    #[test]
    fn smoothing_averages_normals_within_the_window() {
        // A zigzag of normals ±10° about +z, points 1 mm apart.
        let points: Vec<[f64; 3]> = (0..40).map(|i| [i as f64 * 0.001, 0.0, 0.0]).collect();
        let t = 10f64.to_radians();
        let normals: Vec<[f64; 3]> = (0..40)
            .map(|i| {
                if i % 2 == 0 {
                    [t.sin(), 0.0, t.cos()]
                } else {
                    [-t.sin(), 0.0, t.cos()]
                }
            })
            .collect();
        let smooth = smooth_normals(&points, &normals, 0.004);
        for n in &smooth[5..35] {
            // Five or so normals in each window: the tilt drops to a fifth.
            assert!(
                n[0].abs() < t.sin() / 4.0 && (norm(*n) - 1.0).abs() < 1e-12,
                "{n:?}"
            );
        }
        // A window narrower than the spacing keeps each normal.
        for (a, b) in smooth_normals(&points, &normals, 0.0001)
            .iter()
            .zip(&normals)
        {
            assert!(dist(*a, *b) < 1e-12);
        }
    }

    #[test]
    fn shortest_order_cuts_travel() {
        let s = fixtures::hatching(12, 0.1, 40);
        let mesh = fixtures::plane_mesh(0.3, 10);
        let cfg = SplineConfig {
            order: StrokeOrder::Shortest,
            ..SplineConfig::default()
        };
        let c = spline(&s, &mesh, &cfg).unwrap();
        let r = &c.report;
        assert!(r.travel_ordered < 0.25 * r.travel_given, "{r:?}");
        assert!(r.reversed_strokes > 0);
    }
}
