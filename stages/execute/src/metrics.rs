//! How well the drawing went: the figures of `metrics.json`, accumulated
//! tick by tick against the simulator's truth, and the ink judged against
//! the planned path on the object.
//!
//! Definitions (all in mm, N, s):
//! - *steady contact*: the Draw phase with the planned contact mode exactly
//!   1 (not ramping); the force figures compare the true press force with
//!   the desired one there, and the observer's estimate with the truth;
//! - *switching*: a ramp (0 < mode < 1) and the 0.3 s after it; its peak is
//!   the largest true force then;
//! - *tracking*: the planned pen position against the one the controller
//!   uses, without the pen-axis component where force control owns it
//!   (hybrid modes, mode > 0);
//! - *absolute error*: the true pen tip against the encoder-based one, and
//!   against the encoder pose corrected by the optical tracker, in steady
//!   contact (5.2.3's "absolute position error");
//! - *ink*: where the true tip touches the true surface with more than the
//!   ink threshold, expressed in the object's true frame; the plan is the
//!   pen-down path expressed in the object frame by the measured pose, so a
//!   pose error shows as ink off the plan. Deviation is each ink point's
//!   distance to the planned polyline; coverage the fraction of the planned
//!   pen-down path with ink within 1 mm.

use std::collections::HashMap;

use nalgebra::Vector3;
use schemars::JsonSchema;
use serde::{Deserialize, Serialize};

/// The deterministic figures of a run (the measured timing lives beside
/// the artifact, see the crate docs).
#[derive(Clone, Debug, Default, PartialEq, Serialize, Deserialize, JsonSchema)]
pub struct Metrics {
    /// Simulated duration of the whole run (approach, plan, hold), s.
    pub duration_s: f64,
    /// Ink figures.
    pub ink: InkMetrics,
    /// Force figures.
    pub force: ForceMetrics,
    /// Tracking figures.
    pub tracking: TrackingMetrics,
    /// Absolute pen-tip error, mm.
    pub absolute_error_mm: AbsoluteError,
}

/// Ink against the plan.
#[derive(Clone, Debug, Default, PartialEq, Serialize, Deserialize, JsonSchema)]
pub struct InkMetrics {
    /// Fraction of the planned pen-down path with ink within 1 mm.
    pub coverage: f64,
    /// Ink's distance to the planned path, mm.
    pub deviation_mm: Spread,
}

/// Mean, 95th percentile and maximum.
#[derive(Clone, Copy, Debug, Default, PartialEq, Serialize, Deserialize, JsonSchema)]
pub struct Spread {
    /// Mean.
    pub mean: f64,
    /// 95th percentile.
    pub p95: f64,
    /// Maximum.
    pub max: f64,
}

/// Contact force figures, N.
#[derive(Clone, Debug, Default, PartialEq, Serialize, Deserialize, JsonSchema)]
pub struct ForceMetrics {
    /// The desired press force while drawing.
    pub target_n: f64,
    /// RMS of true − desired in steady contact.
    pub rms_error_n: f64,
    /// Largest |true − desired| in steady contact.
    pub max_error_n: f64,
    /// Largest true force over the run.
    pub max_n: f64,
    /// Largest true force while switching.
    pub switch_peak_n: f64,
    /// RMS of the observer's estimate − true, in steady contact.
    pub estimate_rms_error_n: f64,
}

/// Tracking errors of the controlled pose.
#[derive(Clone, Debug, Default, PartialEq, Serialize, Deserialize, JsonSchema)]
pub struct TrackingMetrics {
    /// RMS position error, mm.
    pub position_rms_mm: f64,
    /// Largest position error, mm.
    pub position_max_mm: f64,
    /// RMS orientation error, degrees.
    pub orientation_rms_deg: f64,
}

/// RMS of the true tip against each estimate, mm.
#[derive(Clone, Debug, Default, PartialEq, Serialize, Deserialize, JsonSchema)]
pub struct AbsoluteError {
    /// Encoders and the nominal kinematics.
    pub encoder: f64,
    /// The encoders corrected by the optical tracker.
    pub optical: f64,
}

/// A running root mean square and maximum.
#[derive(Clone, Copy, Debug, Default)]
pub struct Rms {
    sum: f64,
    n: u64,
    max: f64,
}

impl Rms {
    /// Adds one value.
    #[inline]
    pub fn add(&mut self, v: f64) {
        self.sum += v * v;
        self.n += 1;
        self.max = self.max.max(v.abs());
    }
    /// √(mean v²), 0 when empty.
    pub fn rms(&self) -> f64 {
        if self.n == 0 {
            0.0
        } else {
            (self.sum / self.n as f64).sqrt()
        }
    }
    /// Largest |v|.
    pub fn max(&self) -> f64 {
        self.max
    }
}

/// Mean, p95 and max of `values` (sorted in place).
pub fn spread(values: &mut [f64]) -> Spread {
    if values.is_empty() {
        return Spread::default();
    }
    values.sort_by(f64::total_cmp);
    let n = values.len();
    let p95 = values[((0.95 * (n - 1) as f64).round() as usize).min(n - 1)];
    Spread {
        mean: values.iter().sum::<f64>() / n as f64,
        p95,
        max: values[n - 1],
    }
}

/// Points in 1 mm cells, for nearest-point queries.
struct Grid {
    cell: f64,
    cells: HashMap<[i64; 3], Vec<u32>>,
}

impl Grid {
    fn new(points: &[Vector3<f64>], cell: f64) -> Self {
        let mut cells: HashMap<[i64; 3], Vec<u32>> = HashMap::new();
        for (i, p) in points.iter().enumerate() {
            cells.entry(key(p, cell)).or_default().push(i as u32);
        }
        Self { cell, cells }
    }

    /// Indices of points in the cells within `rings` of `p`'s cell.
    fn near(&self, p: &Vector3<f64>, rings: i64, mut f: impl FnMut(u32)) {
        let k = key(p, self.cell);
        for dz in -rings..=rings {
            for dy in -rings..=rings {
                for dx in -rings..=rings {
                    if let Some(v) = self.cells.get(&[k[0] + dx, k[1] + dy, k[2] + dz]) {
                        v.iter().for_each(|&i| f(i));
                    }
                }
            }
        }
    }
}

fn key(p: &Vector3<f64>, cell: f64) -> [i64; 3] {
    [0, 1, 2].map(|k| (p[k] / cell).floor() as i64)
}

/// Distance from `p` to the segment `a`–`b`.
fn segment_distance(p: &Vector3<f64>, a: &Vector3<f64>, b: &Vector3<f64>) -> f64 {
    let ab = b - a;
    let l2 = ab.norm_squared();
    let t = if l2 > 0.0 {
        ((p - a).dot(&ab) / l2).clamp(0.0, 1.0)
    } else {
        0.0
    };
    (p - (a + ab * t)).norm()
}

/// Ink coverage and deviation (m in, the figures in mm). `planned` and
/// `ink` are polylines in the same (object) frame.
pub fn judge_ink(planned: &[Vec<Vector3<f64>>], ink: &[Vec<Vector3<f64>>]) -> InkMetrics {
    let cell = 1e-3;
    let plan_pts: Vec<Vector3<f64>> = planned.iter().flatten().copied().collect();
    let ink_pts: Vec<Vector3<f64>> = ink.iter().flatten().copied().collect();
    if plan_pts.is_empty() {
        return InkMetrics::default();
    }
    // segments of the plan, indexed by their first point
    let mut seg_of_point = Vec::with_capacity(plan_pts.len());
    for line in planned {
        for i in 0..line.len() {
            seg_of_point.push((i + 1 < line.len()).then_some(()));
        }
    }
    let plan_grid = Grid::new(&plan_pts, cell);
    let ink_grid = Grid::new(&ink_pts, cell);
    let mut deviations: Vec<f64> = ink_pts
        .iter()
        .map(|p| {
            let mut best = f64::INFINITY;
            for rings in [1, 4, 16] {
                plan_grid.near(p, rings, |i| {
                    let i = i as usize;
                    let a = &plan_pts[i];
                    best = best.min((p - a).norm());
                    if seg_of_point[i].is_some() {
                        best = best.min(segment_distance(p, a, &plan_pts[i + 1]));
                    }
                });
                if best <= rings as f64 * cell {
                    break;
                }
            }
            if !best.is_finite() {
                best = plan_pts
                    .iter()
                    .map(|a| (p - a).norm())
                    .fold(f64::INFINITY, f64::min);
            }
            best * 1e3
        })
        .collect();
    let covered = plan_pts
        .iter()
        .filter(|p| {
            let mut hit = false;
            ink_grid.near(p, 1, |i| hit |= (ink_pts[i as usize] - *p).norm() <= cell);
            hit
        })
        .count();
    InkMetrics {
        coverage: covered as f64 / plan_pts.len() as f64,
        deviation_mm: spread(&mut deviations),
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn line(y: f64, n: usize) -> Vec<Vector3<f64>> {
        (0..=n)
            .map(|i| Vector3::new(i as f64 * 1e-4, y, 0.0))
            .collect()
    }

    #[test]
    fn ink_on_the_plan_is_perfect_and_offset_ink_is_measured() {
        let plan = vec![line(0.0, 200)];
        let m = judge_ink(&plan, &plan);
        assert_eq!(m.coverage, 1.0);
        assert!(m.deviation_mm.max < 1e-12);
        let off = vec![line(0.5e-3, 200)];
        let m = judge_ink(&plan, &off);
        assert_eq!(m.coverage, 1.0);
        assert!(
            (m.deviation_mm.mean - 0.5).abs() < 1e-9 && (m.deviation_mm.p95 - 0.5).abs() < 1e-9
        );
        let far = vec![line(3e-3, 100)];
        let m = judge_ink(&plan, &far);
        assert_eq!(m.coverage, 0.0);
        assert!((m.deviation_mm.max - 3.0).abs() < 1e-9);
        let half = vec![line(0.0, 100)];
        let m = judge_ink(&plan, &half);
        assert!((m.coverage - 111.0 / 201.0).abs() < 0.02, "{}", m.coverage);
    }

    #[test]
    fn spread_of_known_values() {
        let mut v: Vec<f64> = (1..=100).map(f64::from).collect();
        let s = spread(&mut v);
        assert_eq!(s.max, 100.0);
        assert!((s.mean - 50.5).abs() < 1e-12);
        assert_eq!(s.p95, 95.0);
    }
}
