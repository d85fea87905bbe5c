//! The plan as the runtime's [`Reference`]: the `transform` trajectory
//! sampled by its cursor, and the touch-down of every drawing segment.

use nalgebra::{UnitQuaternion, Vector3};
use robodraw_path::{Sampler, Trajectory};
use robodraw_runtime::control::{Desired, Reference};

/// The trajectory in the base frame, ready for the executor.
pub struct PlanReference<'a> {
    sampler: Sampler<'a>,
    duration: f64,
    /// (time, position) of every contact ramp's start, in time order.
    touchdowns: Vec<(f64, Vector3<f64>)>,
}

impl<'a> PlanReference<'a> {
    /// The reference of `traj`.
    pub fn new(traj: &'a Trajectory) -> Self {
        let touchdowns = traj
            .segments
            .iter()
            .filter(|s| s.kind.is_draw())
            .map(|s| (s.t_start, Vector3::from(traj.sample(s.t_start).position)))
            .collect();
        Self {
            sampler: traj.sampler(),
            duration: traj.duration(),
            touchdowns,
        }
    }
}

impl Reference for PlanReference<'_> {
    fn duration(&self) -> f64 {
        self.duration
    }

    fn sample(&mut self, t: f64) -> Desired {
        let s = self.sampler.sample(t);
        let [w, x, y, z] = s.orientation;
        Desired {
            position: s.position.into(),
            orientation: UnitQuaternion::new_normalize(nalgebra::Quaternion::new(w, x, y, z)),
            velocity: s.velocity.into(),
            angular_velocity: s.angular_velocity.into(),
            acceleration: s.acceleration.into(),
            angular_acceleration: s.angular_acceleration.into(),
            mode: s.mode,
            // the trajectory carries the thesis's signed f_d = −target · mode
            press_force: -s.force,
        }
    }

    fn next_touchdown(&self, t: f64) -> Option<(f64, Vector3<f64>)> {
        let i = self.touchdowns.partition_point(|(tt, _)| *tt < t);
        self.touchdowns.get(i).copied()
    }
}
