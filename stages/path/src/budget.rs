//! The longest plan robodraw accepts, and the one refusal every stage that
//! can tell gives for a longer one.
//!
//! Design: `check` samples the whole trajectory (every 5 ms), so an
//! impossibly long plan — a pattern of 200,000 strokes, a crawling pen —
//! would cost hours and gigabytes before it is refused. The refusal is
//! therefore given as soon as the duration is known: a proven lower bound
//! before `spline` ([`duration_floor`], from the surface strokes and the
//! timing settings), the exact duration at the end of `timing`, and again
//! in `check` for a trajectory that reaches it by another way. All three
//! share [`MAX_DURATION_S`] and the wording of [`TooLong`], so a user sees
//! one message whichever stage answers.

use robodraw_chart::SurfaceStrokes;

use crate::geom::dist;
use crate::timing::TimingConfig;

/// Longest plan checked: 12 h, 8.6 M samples at the check's 5 ms. A plan
/// that long is a mistake in the job (a crawling pen, or a pattern for
/// days), and checking it would need gigabytes.
pub const MAX_DURATION_S: f64 = 12.0 * 3600.0;

/// A plan longer than [`MAX_DURATION_S`]. `at_least`: the duration is a
/// lower bound (known before the time law is planned), not the exact one.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct TooLong {
    /// Duration of the plan (or its lower bound), s.
    pub duration_s: f64,
    /// Whether `duration_s` is a lower bound.
    pub at_least: bool,
}

impl TooLong {
    /// `Err` if a plan of `duration_s` (exact, or a lower bound when
    /// `at_least`) is longer than [`MAX_DURATION_S`].
    pub fn check(duration_s: f64, at_least: bool) -> Result<(), TooLong> {
        if duration_s > MAX_DURATION_S {
            Err(TooLong {
                duration_s,
                at_least,
            })
        } else {
            Ok(())
        }
    }
}

impl std::fmt::Display for TooLong {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        write!(
            f,
            "the plan lasts {}{:.0} s ({:.1} h), longer than the {:.0} h robodraw checks; \
             draw faster (path.speed_mm_s, path.accel_mm_s2), shorten force.ramp_s, or split the pattern",
            if self.at_least { "at least " } else { "" },
            self.duration_s,
            self.duration_s / 3600.0,
            MAX_DURATION_S / 3600.0
        )
    }
}

impl std::error::Error for TooLong {}

/// A lower bound of the duration `timing` will give the path that `spline`
/// builds through `strokes` with pen lift `lift` (m). O(points), no mesh.
///
/// Why it is a bound: the time law keeps the tip speed within
/// `cfg.speed` while drawing and `cfg.travel_speed` elsewhere, and a spline
/// through knots is at least as long as the polyline through them. So:
/// - a stroke takes at least its polyline length / `speed`, plus the two
///   contact ramps of `force_ramp` each (placed where the pen rests);
/// - the approach and the retreat each cover `lift` along the normal;
/// - a transition passes through the points `lift` above both stroke ends,
///   so it is at least `2 lift` long.
///
/// Repeated points (which `spline` drops) add nothing to a polyline's
/// length. The sum is scaled down by 1e-9 so that rounding can never make
/// it exceed the exact duration.
pub fn duration_floor(strokes: &SurfaceStrokes, lift: f64, cfg: &TimingConfig) -> f64 {
    let n = strokes.strokes.len();
    if n == 0 || !(cfg.speed > 0.0 && cfg.travel_speed > 0.0) {
        return 0.0;
    }
    let drawn: f64 = strokes
        .strokes
        .iter()
        .map(|s| {
            s.points
                .windows(2)
                .map(|w| dist(w[0].position, w[1].position))
                .sum::<f64>()
        })
        .sum();
    let ramps = 2.0 * n as f64 * cfg.force_ramp.max(0.0);
    let travel = (2.0 + 2.0 * (n - 1) as f64) * lift.max(0.0);
    let floor = drawn / cfg.speed + ramps + travel / cfg.travel_speed;
    if floor.is_finite() {
        floor * (1.0 - 1e-9)
    } else {
        0.0
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::fixtures;
    use crate::{SplineConfig, spline, timing};

    #[test]
    fn the_floor_is_below_the_planned_duration() {
        let mesh = fixtures::plane_mesh(0.3, 10);
        for (strokes, points) in [(1, 2), (4, 30), (25, 3)] {
            let s = fixtures::plane_pattern(strokes, points);
            let scfg = SplineConfig::default();
            let tcfg = TimingConfig::default();
            let planned = timing(&spline(&s, &mesh, &scfg).unwrap(), &tcfg)
                .unwrap()
                .duration();
            let floor = duration_floor(&s, scfg.lift, &tcfg);
            assert!(
                floor <= planned && floor > 0.3 * planned,
                "{strokes} strokes: floor {floor} s, planned {planned} s"
            );
        }
    }

    #[test]
    fn the_message_says_whether_it_is_a_bound() {
        let exact = TooLong::check(709_200.0, false).unwrap_err().to_string();
        assert!(exact.starts_with("the plan lasts 709200 s (197.0 h), longer than the 12 h"));
        let bound = TooLong::check(709_200.0, true).unwrap_err().to_string();
        assert!(
            bound.starts_with("the plan lasts at least 709200 s"),
            "{bound}"
        );
        assert!(TooLong::check(MAX_DURATION_S, false).is_ok());
    }
}
