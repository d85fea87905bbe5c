//! The whole chain spline → timing → transform on analytic bodies, sampled
//! densely: continuity, rest at segment ends, every limit, clearance,
//! orientation continuity and the pen axis; and the same curves whichever
//! exact distance structure `spline` asks.

use robodraw_chart::SurfaceStrokes;
use robodraw_mesh::Mesh;
use robodraw_path::clearance::{Clearance, SignedDistance};
use robodraw_path::fixtures::{self, Body};
use robodraw_path::geom::{dist, dot, dot4, norm, qrotate, sub};
use robodraw_path::{
    Curves, PathError, SegmentKind, SplineConfig, StrokeOrder, TimedPath, Timeline, TimingConfig,
    spline, spline_on, timing,
};

/// The first transition among `segments` (curve or timed ones).
fn first_transition<S>(segments: &[S], kind: impl Fn(&S) -> &SegmentKind) -> &S {
    segments
        .iter()
        .find(|s| matches!(kind(s), SegmentKind::Transition { .. }))
        .expect("a transition")
}

/// Tolerances for "no jump": the difference between the two sides of a
/// piece boundary, evaluated exactly there.
const JUMP_POSITION: f64 = 1e-9; // m
const JUMP_VELOCITY: f64 = 1e-8; // m/s
const JUMP_ACCEL: f64 = 1e-6; // m/s²
const JUMP_ANGULAR_VELOCITY: f64 = 1e-7; // rad/s
/// Relative slack on the limits (rounding only).
const LIMIT_SLACK: f64 = 1e-9;
/// "At rest": speeds below this at segment ends.
const REST: f64 = 1e-9;

fn config() -> TimingConfig {
    TimingConfig {
        speed: 0.03,
        travel_speed: 0.08,
        accel: 0.5,
        angular_speed: 60f64.to_radians(),
        force_target: -3.0,
        force_ramp: 0.3,
    }
}

fn run(
    strokes: &SurfaceStrokes,
    mesh: &Mesh,
    scfg: &SplineConfig,
    tcfg: &TimingConfig,
) -> (Curves, TimedPath) {
    let curves = spline(strokes, mesh, scfg).expect("spline");
    let path = timing(&curves, tcfg).expect("timing");
    (curves, path)
}

/// Both sides of every piece boundary agree in position, velocity,
/// acceleration and angular velocity; quaternions are sign-continuous.
fn check_continuity(tl: &Timeline) {
    for i in 1..tl.pieces.len() {
        let t = tl.start[i];
        let a = tl.eval(i - 1, t);
        let b = tl.eval(i, t);
        let at = format!("piece {i} at t = {t:.6} s");
        assert!(
            dist(a.position, b.position) < JUMP_POSITION,
            "position jump {at}"
        );
        assert!(
            dist(a.velocity, b.velocity) < JUMP_VELOCITY,
            "velocity jump {at}: {:?} {:?}",
            a.velocity,
            b.velocity
        );
        assert!(
            dist(a.acceleration, b.acceleration) < JUMP_ACCEL,
            "acceleration jump {at}: {:?} vs {:?}",
            a.acceleration,
            b.acceleration
        );
        assert!(
            dist(a.angular_velocity, b.angular_velocity) < JUMP_ANGULAR_VELOCITY,
            "angular velocity jump {at}"
        );
        assert!(
            dot4(a.orientation, b.orientation) > 1.0 - 1e-12,
            "orientation jump {at}"
        );
    }
}

/// Dense samples: unit quaternions, sign continuity, small steps, limits.
fn check_dense(path: &TimedPath, cfg: &TimingConfig, dt: f64) {
    let tl = &path.timeline;
    let mut sampler = tl.sampler();
    let mut prev: Option<robodraw_path::Sample> = None;
    let mut seg = 0;
    let n = (tl.duration / dt).ceil() as usize;
    for k in 0..=n {
        let t = (k as f64 * dt).min(tl.duration);
        while seg + 1 < path.segments.len() && t >= path.segments[seg].t_end {
            seg += 1;
        }
        let s = sampler.sample(t);
        assert_eq!(
            s,
            tl.sample(t),
            "sampler and binary search disagree at t = {t}"
        );
        let draw = path.segments[seg].kind.is_draw();
        let v_max = if draw { cfg.speed } else { cfg.travel_speed };
        assert!(
            norm(s.velocity) <= v_max * (1.0 + LIMIT_SLACK),
            "speed {} at t = {t}",
            norm(s.velocity)
        );
        assert!(
            norm(s.acceleration) <= cfg.accel * (1.0 + LIMIT_SLACK),
            "accel {} at t = {t}",
            norm(s.acceleration)
        );
        assert!(
            norm(s.angular_velocity) <= cfg.angular_speed * (1.0 + LIMIT_SLACK),
            "angular speed {} at t = {t}",
            norm(s.angular_velocity)
        );
        assert!((dot4(s.orientation, s.orientation) - 1.0).abs() < 1e-12);
        assert!((s.force - cfg.force_target * s.mode).abs() < 1e-12);
        if let Some(p) = prev {
            assert!(
                dot4(p.orientation, s.orientation) > 0.0,
                "quaternion sign flip at t = {t}"
            );
            let turn = 2.0 * dot4(p.orientation, s.orientation).min(1.0).acos();
            assert!(
                turn <= cfg.angular_speed * dt * 1.01 + 1e-9,
                "orientation step {turn} rad at t = {t}"
            );
        }
        prev = Some(s);
    }
}

/// Every segment starts and ends at rest; contact mode 1 while drawing, 0
/// elsewhere, with ramps of `force_ramp` at each switch.
fn check_segments(path: &TimedPath, cfg: &TimingConfig) {
    let tl = &path.timeline;
    for (i, seg) in path.segments.iter().enumerate() {
        for t in [seg.t_start, seg.t_end] {
            let s = tl.sample(t);
            assert!(
                norm(s.velocity) < REST,
                "segment {i} not at rest at t = {t}: {:?}",
                s.velocity
            );
            assert!(
                norm(s.acceleration) < 1e-6,
                "segment {i} accelerating at t = {t}"
            );
            assert!(
                norm(s.angular_velocity) < REST,
                "segment {i} turning at t = {t}"
            );
        }
        let mid = tl.sample(0.5 * (seg.t_start + seg.t_end));
        if seg.kind.is_draw() {
            assert_eq!(
                tl.sample(seg.t_start + cfg.force_ramp + 1e-9).mode,
                1.0,
                "segment {i}"
            );
            assert_eq!(
                tl.sample(seg.t_end - cfg.force_ramp - 1e-9).mode,
                1.0,
                "segment {i}"
            );
            let half = tl.sample(seg.t_start + 0.5 * cfg.force_ramp);
            assert!(
                (half.mode - 0.5).abs() < 1e-9,
                "ramp midpoint {}",
                half.mode
            );
            assert!(norm(half.velocity) == 0.0, "the pen rests during the ramp");
            assert_eq!(mid.mode, 1.0);
        } else {
            assert_eq!(mid.mode, 0.0, "segment {i} {:?}", seg.kind);
        }
    }
}

/// Transition samples farther than `lift` from both ends stay `lift / 2`
/// clear of the mesh: the smallest distance found.
fn check_clearance(path: &TimedPath, mesh: &Mesh, lift: f64) -> f64 {
    let worst = pen_clearance(path, mesh, lift, 0.0);
    assert!(
        worst >= 0.5 * lift,
        "a transition comes only {worst} m from the mesh"
    );
    worst
}

/// During drawing the pen axis (tool z) is −n of the body at the tip.
fn check_pen_axis(path: &TimedPath, body: Body) {
    let tl = &path.timeline;
    for seg in path.segments.iter().filter(|s| s.kind.is_draw()) {
        for k in 0..=20 {
            let s = tl.sample(seg.t_start + (seg.t_end - seg.t_start) * k as f64 / 20.0);
            let z = qrotate(s.orientation, [0.0, 0.0, 1.0]);
            let n = match body {
                Body::Plane => [0.0, 0.0, 1.0],
                Body::Sphere(_) => robodraw_path::geom::normalize(s.position),
                Body::Cylinder(_) => {
                    robodraw_path::geom::normalize([s.position[0], 0.0, s.position[2]])
                }
            };
            assert!(dot(z, n) < -0.999, "pen axis {z:?} vs normal {n:?}");
        }
    }
}

fn full_check(body: Body, mesh: &Mesh, strokes: &SurfaceStrokes, scfg: &SplineConfig) -> TimedPath {
    let cfg = config();
    let (curves, path) = run(strokes, mesh, scfg, &cfg);
    assert_eq!(path.segments.len(), curves.segments.len());
    check_continuity(&path.timeline);
    check_segments(&path, &cfg);
    check_dense(&path, &cfg, 2e-3);
    check_clearance(&path, mesh, scfg.lift);
    check_pen_axis(&path, body);
    path
}

#[test]
fn plane_pattern_keeps_every_limit() {
    let strokes = fixtures::plane_pattern(6, 80);
    let mesh = fixtures::plane_mesh(0.2, 20);
    let path = full_check(Body::Plane, &mesh, &strokes, &SplineConfig::default());
    // On a plane the tool frame never turns.
    let q0 = path.sample(0.0).orientation;
    let q1 = path.sample(path.duration()).orientation;
    assert!(dot4(q0, q1) > 1.0 - 1e-9);
}

#[test]
fn sphere_pattern_keeps_every_limit() {
    let body = Body::Sphere(0.06);
    let strokes = body.wrap(&fixtures::pattern(6, 80));
    let mesh = body.mesh(0.0, 40);
    full_check(
        body,
        &mesh,
        &strokes,
        &SplineConfig {
            order: StrokeOrder::Shortest,
            ..SplineConfig::default()
        },
    );
}

#[test]
fn cylinder_pattern_keeps_every_limit() {
    let body = Body::Cylinder(0.03);
    let strokes = body.wrap(&fixtures::pattern(5, 60));
    let mesh = body.mesh(0.2, 30);
    full_check(body, &mesh, &strokes, &SplineConfig::default());
}

#[test]
fn hop_around_a_sphere_is_raised_and_clears_it() {
    // Two short strokes on opposite sides of a small sphere: the straight
    // travel would go through it.
    let body = Body::Sphere(0.03);
    let r = 0.03 * std::f64::consts::PI;
    let strokes = body.wrap(&[
        vec![[0.0, 0.0], [0.005, 0.0], [0.01, 0.0]],
        vec![[r * 0.8, 0.0], [r * 0.8, 0.005], [r * 0.8, 0.01]],
    ]);
    let mesh = body.mesh(0.0, 32);
    let scfg = SplineConfig::default();
    let cfg = config();
    let (curves, path) = run(&strokes, &mesh, &scfg, &cfg);
    let tr = first_transition(&curves.segments, |s| &s.kind);
    assert!(tr.raised, "the travel had to be raised");
    assert!(tr.min_clearance.unwrap() >= 0.5 * scfg.lift);
    let worst = check_clearance(&path, &mesh, scfg.lift);
    assert!(worst >= 0.5 * scfg.lift, "worst clearance {worst}");
    check_continuity(&path.timeline);
    check_dense(&path, &cfg, 2e-3);
}

#[test]
fn transitions_leave_and_arrive_along_the_normal() {
    let body = Body::Sphere(0.06);
    let strokes = body.wrap(&fixtures::pattern(3, 40));
    let mesh = body.mesh(0.0, 40);
    let (_, path) = run(&strokes, &mesh, &SplineConfig::default(), &config());
    let tl = &path.timeline;
    for seg in path
        .segments
        .iter()
        .filter(|s| matches!(s.kind, SegmentKind::Transition { .. }))
    {
        let p = tl.sample(seg.t_start).position;
        let q = tl.sample(seg.t_end).position;
        // Shortly after leaving, the tip has moved along +n at P.
        let a = tl.sample(seg.t_start + 0.05).position;
        let b = tl.sample(seg.t_end - 0.05).position;
        let n_p = robodraw_path::geom::normalize(p);
        let n_q = robodraw_path::geom::normalize(q);
        let up = robodraw_path::geom::normalize(sub(a, p));
        let down = robodraw_path::geom::normalize(sub(q, b));
        assert!(dot(up, n_p) > 0.999, "leaves along {up:?}, normal {n_p:?}");
        assert!(
            dot(down, n_q) < -0.999,
            "arrives along {down:?}, normal {n_q:?}"
        );
    }
}

#[test]
fn one_point_stroke_is_a_dot() {
    let strokes = Body::Plane.wrap(&[vec![[0.0, 0.0], [0.01, 0.0]], vec![[0.02, 0.0]]]);
    let mesh = fixtures::plane_mesh(0.1, 4);
    let cfg = config();
    let (_, path) = run(&strokes, &mesh, &SplineConfig::default(), &cfg);
    let dot_seg = path
        .segments
        .iter()
        .filter(|s| s.kind.is_draw())
        .nth(1)
        .unwrap();
    assert!((dot_seg.t_end - dot_seg.t_start - 2.0 * cfg.force_ramp).abs() < 1e-12);
    let s = path.sample(0.5 * (dot_seg.t_start + dot_seg.t_end));
    assert!((s.mode - 1.0).abs() < 1e-12 && dist(s.position, [0.02, 0.0, 0.0]) < 1e-12);
}

#[test]
fn slow_angular_limit_dominates_on_a_tight_sphere() {
    // On a small sphere the pen axis turns with the tip; a low angular limit
    // must slow the tip below the linear limit.
    let body = Body::Sphere(0.02);
    let strokes = body.wrap(&[(0..60)
        .map(|i| [-0.02 + 0.04 * i as f64 / 59.0, 0.0])
        .collect()]);
    let mesh = body.mesh(0.0, 30);
    let cfg = TimingConfig {
        angular_speed: 10f64.to_radians(),
        ..config()
    };
    let (_, path) = run(&strokes, &mesh, &SplineConfig::default(), &cfg);
    check_dense(&path, &cfg, 1e-3);
    // ω = v / R on a sphere: the tip cannot exceed R·ω_max.
    let cap = 0.02 * cfg.angular_speed;
    assert!(
        path.report.max_draw_speed <= cap * 1.05 + 1e-12,
        "{:?}",
        path.report
    );
    assert!(cap < cfg.speed);
}

#[test]
fn same_inputs_give_the_same_bytes() {
    let body = Body::Sphere(0.05);
    let strokes = body.wrap(&fixtures::pattern(7, 30));
    let mesh = body.mesh(0.0, 24);
    let scfg = SplineConfig {
        order: StrokeOrder::Shortest,
        ..SplineConfig::default()
    };
    let bytes = || {
        let (c, p) = run(&strokes, &mesh, &scfg, &config());
        (
            serde_json::to_vec(&c).unwrap(),
            serde_json::to_vec(&p).unwrap(),
        )
    };
    assert_eq!(bytes(), bytes());
}

mod random {
    use super::*;
    use proptest::prelude::*;

    fn strokes() -> impl Strategy<Value = Vec<Vec<[f64; 2]>>> {
        prop::collection::vec(
            prop::collection::vec(
                (-0.03f64..0.03, -0.03f64..0.03).prop_map(|(u, v)| [u, v]),
                1..15,
            ),
            1..5,
        )
    }

    proptest! {
        #![proptest_config(ProptestConfig { cases: 24, ..ProptestConfig::default() })]
        /// Random polylines (sharp corners, uneven spacing, repeated and
        /// single points) on a cylinder keep continuity, rest and limits.
        #[test]
        fn random_strokes_keep_every_limit(
            pattern in strokes(),
            lift in 0.002f64..0.02,
            speed in 0.005f64..0.05,
            accel in 0.05f64..2.0,
            angular_deg in 10.0f64..120.0,
            ramp in 0.0f64..0.5,
        ) {
            let body = Body::Cylinder(0.04);
            let mesh = body.mesh(0.2, 16);
            let scfg = SplineConfig { lift, ..SplineConfig::default() };
            let cfg = TimingConfig {
                speed,
                travel_speed: 2.0 * speed,
                accel,
                angular_speed: angular_deg.to_radians(),
                force_target: -2.0,
                force_ramp: ramp,
            };
            let (_, path) = run(&body.wrap(&pattern), &mesh, &scfg, &cfg);
            check_continuity(&path.timeline);
            check_dense(&path, &cfg, (path.duration() / 3000.0).max(1e-4));
            for seg in &path.segments {
                let s = path.sample(seg.t_end);
                prop_assert!(norm(s.velocity) < REST);
            }
        }

        /// Strokes anywhere on a sphere (some on opposite sides, so travel
        /// lines pass through it and queries leave the strokes' reach) give
        /// the same bytes, or the same error, whether the distances come
        /// from the faces near the strokes, a grid of the whole mesh or
        /// parry's `TriMesh`.
        #[test]
        fn the_fast_path_gives_the_whole_mesh_curves(
            pattern in prop::collection::vec(
                prop::collection::vec(
                    (-0.1f64..0.1, -0.1f64..0.1).prop_map(|(u, v)| [u, v]),
                    1..6,
                ),
                1..5,
            ),
            lift in 0.002f64..0.02,
            shortest in any::<bool>(),
        ) {
            let body = Body::Sphere(0.04);
            let mesh = body.mesh(0.0, 20);
            let strokes = body.wrap(&pattern);
            let order = if shortest { StrokeOrder::Shortest } else { StrokeOrder::Given };
            let scfg = SplineConfig { lift, order, ..SplineConfig::default() };
            let json = |c: Result<Curves, PathError>| match c {
                Ok(c) => serde_json::to_string(&c).unwrap(),
                Err(e) => format!("{e:?}"),
            };
            let fast = json(spline(&strokes, &mesh, &scfg));
            let whole = Clearance::whole(&mesh).unwrap();
            prop_assert_eq!(&fast, &json(spline_on(&strokes, &whole, &scfg)));
            let parry = fixtures::ParryDistance::new(&mesh);
            prop_assert_eq!(&fast, &json(spline_on(&strokes, &parry, &scfg)));
        }
    }
}

#[test]
fn stroke_that_starts_where_the_last_ended_lifts_and_comes_back() {
    let strokes = Body::Plane.wrap(&[
        vec![[0.0, 0.0], [0.01, 0.0]],
        vec![[0.01, 0.0], [0.01, 0.01]],
    ]);
    let mesh = fixtures::plane_mesh(0.1, 4);
    let cfg = config();
    let (curves, path) = run(&strokes, &mesh, &SplineConfig::default(), &cfg);
    let tr = first_transition(&curves.segments, |s| &s.kind);
    assert_eq!(tr.min_clearance, None, "no travel part to bound");
    // The pen still goes up by the lift and comes back down.
    let seg = first_transition(&path.segments, |s| &s.kind);
    let top = (0..=100)
        .map(|k| {
            path.sample(seg.t_start + (seg.t_end - seg.t_start) * k as f64 / 100.0)
                .position[2]
        })
        .fold(0.0, f64::max);
    assert!((top - 0.01).abs() < 1e-3, "lifted to {top}");
    check_continuity(&path.timeline);
    check_dense(&path, &cfg, 1e-3);
    // Every number is finite (serde_json would write an infinity as null,
    // which does not read back as a number).
    let finite = |v: &f64| v.is_finite();
    assert!(
        curves
            .segments
            .iter()
            .all(|s| s.length.is_finite() && s.min_clearance.is_none_or(|c| c.is_finite()))
    );
    assert!(curves.pieces.iter().all(|p| {
        p.position
            .iter()
            .chain(&p.orientation)
            .flatten()
            .all(finite)
    }));
    assert!(serde_json::from_str::<Curves>(&serde_json::to_string(&curves).unwrap()).is_ok());
}

mod noisy {
    use super::*;
    use proptest::prelude::*;

    proptest! {
        #![proptest_config(ProptestConfig { cases: 24, ..ProptestConfig::default() })]
        /// Normals tilted at random by up to 40° from point to point (a
        /// faceted scan at its worst): the quaternion spline swings between
        /// keys, and the angular limit must still hold everywhere.
        #[test]
        fn jittered_normals_keep_the_angular_limit(
            tilts in prop::collection::vec((-0.7f64..0.7, -0.7f64..0.7), 3..40),
            spacing in 0.0002f64..0.003,
            angular_deg in 5.0f64..90.0,
        ) {
            let mut strokes = Body::Plane.wrap(&[tilts.iter().enumerate().map(|(i, _)| [i as f64 * spacing, 0.0]).collect()]);
            for (p, (a, b)) in strokes.strokes[0].points.iter_mut().zip(&tilts) {
                p.normal = robodraw_path::geom::normalize([a.sin(), b.sin(), 1.0]);
            }
            let mesh = fixtures::plane_mesh(0.5, 4);
            let cfg = TimingConfig { angular_speed: angular_deg.to_radians(), ..config() };
            let (_, path) = run(&strokes, &mesh, &SplineConfig::default(), &cfg);
            check_continuity(&path.timeline);
            check_dense(&path, &cfg, (path.duration() / 20000.0).max(2e-5));
        }
    }
}

/// The pen, from the tip `length` up its axis, sampled every millimetre
/// along every transition away from the stroke ends: the smallest distance
/// to the mesh.
/// The smallest distance to the mesh of the pen (`length` up its axis from
/// the tip; 0: the tip) over the transitions, at 1,000 samples each,
/// leaving out those within `lift` of either end.
fn pen_clearance(path: &TimedPath, mesh: &Mesh, lift: f64, length: f64) -> f64 {
    let c = Clearance::whole(mesh).unwrap();
    let tl = &path.timeline;
    let mut worst = f64::INFINITY;
    for seg in path
        .segments
        .iter()
        .filter(|s| matches!(s.kind, SegmentKind::Transition { .. }))
    {
        let (p, q) = (
            tl.sample(seg.t_start).position,
            tl.sample(seg.t_end).position,
        );
        for k in 0..=1000 {
            let s = tl.sample(seg.t_start + (seg.t_end - seg.t_start) * k as f64 / 1000.0);
            if dist(s.position, p) < lift || dist(s.position, q) < lift {
                continue;
            }
            let up = qrotate(s.orientation, [0.0, 0.0, -1.0]);
            let steps = (length / 1e-3).ceil() as usize;
            for j in 0..=steps {
                let h = length * j as f64 / steps as f64;
                let x = std::array::from_fn(|i| s.position[i] + h * up[i]);
                worst = worst.min(c.signed(x));
            }
        }
    }
    worst
}

/// A thin wall 4 mm thick, 60 mm wide and 60 mm tall (x, y, z), and two
/// short strokes across its two faces at the same height.
fn wall_and_strokes() -> (Mesh, SurfaceStrokes) {
    let mesh = fixtures::box_mesh([-0.002, -0.03, 0.0], [0.002, 0.03, 0.06], 12);
    let stroke = |x: f64, n: [f64; 3]| {
        (0..5)
            .map(|k| ([x, -0.01 + 0.005 * k as f64, 0.045], n))
            .collect::<Vec<_>>()
    };
    let strokes = fixtures::by_hand(&[
        stroke(-0.002, [-1.0, 0.0, 0.0]),
        stroke(0.002, [1.0, 0.0, 0.0]),
    ]);
    (mesh, strokes)
}

/// Distances of a mesh without the bounding polytope: the travel cannot
/// go round, as before travels could.
struct RaiseOnly<'m>(Clearance<'m>);

impl SignedDistance for RaiseOnly<'_> {
    fn probe(&self, p: [f64; 3]) -> robodraw_path::clearance::Probe {
        self.0.probe(p)
    }
    fn diagonal(&self) -> f64 {
        self.0.diagonal()
    }
}

#[test]
fn a_hop_across_a_thin_wall_goes_round_it_and_clears_it_with_the_whole_pen() {
    let (mesh, strokes) = wall_and_strokes();
    let scfg = SplineConfig {
        pen_length: robodraw_path::spline::PEN_LENGTH,
        ..SplineConfig::default()
    };
    // Raised along the normals, the travel cannot clear the wall.
    let raised = spline_on(
        &strokes,
        &RaiseOnly(Clearance::whole(&mesh).unwrap()),
        &scfg,
    );
    assert!(
        matches!(raised, Err(PathError::Clearance { from: 0, to: 1, .. })),
        "{raised:?}"
    );
    let cfg = config();
    let (curves, path) = run(&strokes, &mesh, &scfg, &cfg);
    let tr = first_transition(&curves.segments, |s| &s.kind);
    assert!(tr.around, "the travel goes round");
    assert_eq!(curves.report.around_transitions, 1);
    assert!(tr.min_clearance.unwrap() >= 0.5 * scfg.lift);
    // Over the top: the wall is 60 mm tall, the way round `lift` above it.
    let seg = first_transition(&path.segments, |s| &s.kind);
    let top = (0..=200)
        .map(|k| {
            let t = seg.t_start + (seg.t_end - seg.t_start) * k as f64 / 200.0;
            path.timeline.sample(t).position[2]
        })
        .fold(f64::NEG_INFINITY, f64::max);
    assert!(top >= 0.06 + 0.9 * scfg.lift, "highest point {top} m");
    let tip = check_clearance(&path, &mesh, scfg.lift);
    let pen = pen_clearance(&path, &mesh, scfg.lift, scfg.pen_length);
    assert!(tip >= 0.5 * scfg.lift, "tip {tip} m from the wall");
    assert!(pen >= 0.5 * scfg.lift, "pen {pen} m from the wall");
    check_continuity(&path.timeline);
    check_dense(&path, &cfg, 2e-3);
}

#[test]
fn the_whole_pen_is_kept_clear_not_only_its_tip() {
    // A floor and, 100 mm above it, a roof facing it; two strokes on the
    // floor. The tip's travel, 10 mm up, clears both; a 150 mm pen standing
    // on the floor goes through the roof already while the first stroke is
    // drawn.
    let mut mesh = fixtures::plane_mesh(0.3, 6);
    let roof = fixtures::plane_mesh(0.3, 6);
    let base = mesh.positions.len() as u32;
    mesh.positions
        .extend(roof.positions.iter().map(|p| [p[0], p[1], 0.1]));
    mesh.faces.extend(
        roof.faces
            .iter()
            .map(|f| [f[0] + base, f[2] + base, f[1] + base]),
    );
    let stroke = |x: f64| {
        (0..5)
            .map(|k| ([x, 0.005 * k as f64, 0.0], [0.0, 0.0, 1.0]))
            .collect::<Vec<_>>()
    };
    let strokes = fixtures::by_hand(&[stroke(0.0), stroke(0.03)]);
    let tip_only = SplineConfig::default();
    assert_eq!(tip_only.pen_length, 0.0, "the tip alone by default");
    assert!(spline(&strokes, &mesh, &tip_only).is_ok());
    let short = SplineConfig {
        pen_length: 0.08,
        ..SplineConfig::default()
    };
    assert!(spline(&strokes, &mesh, &short).is_ok(), "an 80 mm pen fits");
    let thesis_pen = SplineConfig {
        pen_length: robodraw_path::spline::PEN_LENGTH,
        ..SplineConfig::default()
    };
    let err = spline(&strokes, &mesh, &thesis_pen).unwrap_err();
    assert!(
        matches!(err, PathError::PenTouches { stroke: 0, clearance_mm, required_mm, .. } if clearance_mm < required_mm),
        "{err}"
    );
    assert!(err.to_string().contains("while stroke 0 is drawn"), "{err}");
}

#[test]
fn a_pen_leaning_into_a_wall_beside_the_stroke_is_refused_while_drawing() {
    // A floor with a wall 60 mm tall standing 20 mm beside a stroke whose
    // pen axis leans 30° towards it: 40 mm up the axis the pen is at the
    // wall, 30 mm up lift/2 from it. A pen upright there, or 25 mm long, is
    // clear.
    let mut mesh = fixtures::plane_mesh(0.3, 6);
    let wall = fixtures::box_mesh([-0.05, 0.02, 0.0], [0.05, 0.03, 0.06], 8);
    let base = mesh.positions.len() as u32;
    mesh.positions.extend(wall.positions.iter().copied());
    mesh.faces
        .extend(wall.faces.iter().map(|f| f.map(|v| v + base)));
    let (s, c) = (0.5f64, 0.75f64.sqrt());
    let stroke = |n: [f64; 3]| {
        (0..5)
            .map(|k| ([-0.01 + 0.005 * k as f64, 0.0, 0.0], n))
            .collect::<Vec<_>>()
    };
    let pen = |length: f64| SplineConfig {
        pen_length: length,
        pen_axis_smoothing: 0.0,
        ..SplineConfig::default()
    };
    let leaning = fixtures::by_hand(&[stroke([0.0, s, c])]);
    let err = spline(&leaning, &mesh, &pen(0.15)).unwrap_err();
    assert!(
        matches!(err, PathError::PenTouches { stroke: 0, .. }),
        "{err}"
    );
    assert!(spline(&leaning, &mesh, &pen(0.025)).is_ok(), "a 25 mm pen");
    let upright = fixtures::by_hand(&[stroke([0.0, 0.0, 1.0])]);
    assert!(spline(&upright, &mesh, &pen(0.15)).is_ok(), "upright");
}
