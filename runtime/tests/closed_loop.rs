//! The controllers and the simulated cell in closed loop on the plate
//! scene (`sim::fixtures`): the pen presses 4 N while drawing a circle.

use robodraw_runtime::control::executor::Phase;
use robodraw_runtime::control::{ControlMode, Robot};
use robodraw_runtime::sim::SimConfig;
use robodraw_runtime::sim::fixtures::scene;

/// Runs `seconds` and returns (true force RMS error after the ramp, its
/// estimate's RMS error, the largest true force).
fn run(mode: ControlMode, sim: &SimConfig, seconds: f64) -> (f64, f64, f64) {
    let (mut cell, mut exec) = scene(mode, sim, seconds);
    let (mut e2, mut est2, mut n, mut max) = (0.0, 0.0, 0, 0.0f64);
    while exec.phase() != Phase::Done {
        let s = cell.read();
        let (tau, rec) = exec.step(&s);
        cell.write(&tau);
        let f = cell.truth().contact.map_or(0.0, |c| c.force);
        max = max.max(f);
        if rec.phase == Phase::Draw && rec.plan_t > 2.0 {
            e2 += (f - rec.desired.press_force).powi(2);
            est2 += (rec.press_force - f).powi(2);
            n += 1;
        }
        assert!(s.time < seconds + 10.0, "the run does not end");
    }
    assert!(exec.faults().is_empty(), "{:?}", exec.faults());
    ((e2 / n as f64).sqrt(), (est2 / n as f64).sqrt(), max)
}

#[test]
fn hybrid_control_holds_the_force_on_the_plate() {
    let (rms, est, max) = run(ControlMode::Hybrid, &SimConfig::default(), 5.0);
    assert!(rms < 0.2, "true force RMS error {rms} N");
    assert!(est < 0.4, "estimate RMS error {est} N");
    assert!(max < 6.0, "largest force {max} N");
}

/// Without calibration error, a perfect plate and no noise, the motion
/// controller presses the depth that gives the target on the nominal pen:
/// the force is right on average; with a 2 mm error it is not.
#[test]
fn motion_control_presses_by_depth_and_feels_the_calibration_error() {
    let ideal = SimConfig {
        calibration_error_mm: 0.0,
        inertia_error: 0.0,
        ..SimConfig::default()
    };
    let (rms_ideal, _, _) = run(ControlMode::Motion, &ideal, 5.0);
    let (rms_real, _, _) = run(ControlMode::Motion, &SimConfig::default(), 5.0);
    assert!(rms_ideal < 0.5, "{rms_ideal}");
    assert!(rms_real > rms_ideal, "{rms_real} vs {rms_ideal}");
}

#[test]
fn the_same_seed_gives_the_same_run_bit_for_bit() {
    let go = || {
        let (mut cell, mut exec) = scene(ControlMode::HybridOptical, &SimConfig::default(), 1.0);
        let mut trace = Vec::new();
        for _ in 0..16000 {
            let s = cell.read();
            let (tau, _) = exec.step(&s);
            cell.write(&tau);
            trace.push(tau[1].to_bits());
        }
        trace
    };
    assert_eq!(go(), go());
}
