//! The cell's sensors: quantised encoders, joint-torque sensors with noise
//! and bias, and an optical tracker of the pen with rate, latency, noise and
//! dropouts (defaults like an OptiTrack at 120 Hz).

use nalgebra::{UnitQuaternion, Vector3};
use schemars::JsonSchema;
use serde::{Deserialize, Serialize};

use super::rng::Rng;
use crate::control::OpticalSample;
use crate::model::Joints;

/// Noise and resolution of the robot's own sensors.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize, JsonSchema)]
#[serde(deny_unknown_fields)]
pub struct JointSensorConfig {
    /// Encoder resolution, rad (2π / counts per link revolution).
    #[serde(default = "d_resolution")]
    pub encoder_resolution_rad: f64,
    /// Standard deviation of the torque-sensor noise, N m.
    #[serde(default = "d_torque_noise")]
    pub torque_noise_nm: f64,
    /// Standard deviation of each torque sensor's constant bias, N m.
    #[serde(default = "d_torque_bias")]
    pub torque_bias_nm: f64,
}

fn d_resolution() -> f64 {
    std::f64::consts::TAU / (1u64 << 21) as f64
}
fn d_torque_noise() -> f64 {
    0.1
}
fn d_torque_bias() -> f64 {
    0.05
}

impl Default for JointSensorConfig {
    fn default() -> Self {
        Self {
            encoder_resolution_rad: d_resolution(),
            torque_noise_nm: d_torque_noise(),
            torque_bias_nm: d_torque_bias(),
        }
    }
}

/// The optical tracker.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize, JsonSchema)]
#[serde(deny_unknown_fields)]
pub struct OpticalConfig {
    /// Frame rate, Hz.
    #[serde(default = "d_rate")]
    pub rate_hz: f64,
    /// Latency from capture to delivery, ms.
    #[serde(default = "d_latency")]
    pub latency_ms: f64,
    /// Position noise per axis (standard deviation), mm.
    #[serde(default = "d_noise_mm")]
    pub noise_mm: f64,
    /// Orientation noise per axis (standard deviation), degrees.
    #[serde(default = "d_noise_deg")]
    pub noise_deg: f64,
    /// Mean number of dropouts per second of tracking.
    #[serde(default = "d_dropout_rate")]
    pub dropout_rate_hz: f64,
    /// Length of a dropout, s.
    #[serde(default = "d_dropout_s")]
    pub dropout_s: f64,
}

fn d_rate() -> f64 {
    120.0
}
fn d_latency() -> f64 {
    5.0
}
fn d_noise_mm() -> f64 {
    0.1
}
fn d_noise_deg() -> f64 {
    0.05
}
fn d_dropout_rate() -> f64 {
    0.05
}
fn d_dropout_s() -> f64 {
    0.05
}

impl Default for OpticalConfig {
    fn default() -> Self {
        Self {
            rate_hz: d_rate(),
            latency_ms: d_latency(),
            noise_mm: d_noise_mm(),
            noise_deg: d_noise_deg(),
            dropout_rate_hz: d_dropout_rate(),
            dropout_s: d_dropout_s(),
        }
    }
}

/// Encoders and torque sensors.
#[derive(Clone, Debug)]
pub struct JointSensors {
    config: JointSensorConfig,
    bias: Joints,
    rng: Rng,
}

impl JointSensors {
    /// Sensors with biases drawn from `rng`.
    pub fn new(config: JointSensorConfig, mut rng: Rng) -> Self {
        let bias = Joints::from_fn(|_, _| rng.normal() * config.torque_bias_nm);
        Self { config, bias, rng }
    }

    /// The encoder reading of `q` (already offset by the calibration error).
    #[inline]
    pub fn encoders(&self, q: &Joints) -> Joints {
        let r = self.config.encoder_resolution_rad;
        if r > 0.0 {
            q.map(|v| (v / r).round() * r)
        } else {
            *q
        }
    }

    /// The torque-sensor reading of the true link-side torque.
    #[inline]
    pub fn torques(&mut self, tau: &Joints) -> Joints {
        let s = self.config.torque_noise_nm;
        Joints::from_fn(|i, _| tau[i] + self.bias[i] + s * self.rng.normal())
    }
}

/// Ring of samples in flight (captured, not yet delivered).
const IN_FLIGHT: usize = 16;

/// The optical tracker: captures at its rate, delivers after the latency.
#[derive(Clone, Debug)]
pub struct OpticalTracker {
    config: OpticalConfig,
    rng: Rng,
    next_capture: f64,
    dropout_until: f64,
    queue: [Option<OpticalSample>; IN_FLIGHT],
    head: usize,
    len: usize,
}

impl OpticalTracker {
    /// A tracker whose first frame is at t = 0.
    pub fn new(config: OpticalConfig, rng: Rng) -> Self {
        Self {
            config,
            rng,
            next_capture: 0.0,
            dropout_until: f64::NEG_INFINITY,
            queue: [None; IN_FLIGHT],
            head: 0,
            len: 0,
        }
    }

    /// Captures the true pose if a frame is due at `t` (and not dropped).
    pub fn capture(&mut self, t: f64, p: &Vector3<f64>, q: &UnitQuaternion<f64>) {
        if self.config.rate_hz <= 0.0 || t + 1e-12 < self.next_capture {
            return;
        }
        let frame = 1.0 / self.config.rate_hz;
        self.next_capture += frame;
        if self.rng.uniform() < self.config.dropout_rate_hz * frame {
            self.dropout_until = t + self.config.dropout_s;
        }
        if t < self.dropout_until || self.len == IN_FLIGHT {
            return;
        }
        let n = self.config.noise_mm * 1e-3;
        let dp = Vector3::new(self.rng.normal(), self.rng.normal(), self.rng.normal()) * n;
        let a = self.config.noise_deg.to_radians();
        let dr = Vector3::new(self.rng.normal(), self.rng.normal(), self.rng.normal()) * a;
        let sample = OpticalSample {
            captured_at: t,
            position: p + dp,
            orientation: UnitQuaternion::from_scaled_axis(dr) * q,
        };
        self.queue[(self.head + self.len) % IN_FLIGHT] = Some(sample);
        self.len += 1;
    }

    /// The newest sample whose latency has passed by `t`, if any arrived.
    pub fn deliver(&mut self, t: f64) -> Option<OpticalSample> {
        let latency = self.config.latency_ms * 1e-3;
        let mut out = None;
        while self.len > 0 {
            let s = self.queue[self.head].expect("queued samples are present");
            if s.captured_at + latency > t + 1e-12 {
                break;
            }
            out = Some(s);
            self.queue[self.head] = None;
            self.head = (self.head + 1) % IN_FLIGHT;
            self.len -= 1;
        }
        out
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn tracker_delivers_late_at_its_rate() {
        let cfg = OpticalConfig {
            dropout_rate_hz: 0.0,
            ..OpticalConfig::default()
        };
        let mut tr = OpticalTracker::new(cfg, Rng::new(1));
        let (mut got, mut first) = (0, None);
        let h = 125e-6;
        for k in 0..8000 {
            let t = k as f64 * h;
            tr.capture(t, &Vector3::zeros(), &UnitQuaternion::identity());
            if let Some(s) = tr.deliver(t) {
                got += 1;
                first.get_or_insert((t, s.captured_at));
                assert!(t - s.captured_at >= 5e-3 - 1e-9 && t - s.captured_at < 5e-3 + h);
            }
        }
        assert!((119..=121).contains(&got), "{got}");
        assert!(first.unwrap().0 >= 5e-3);
    }

    #[test]
    fn encoders_quantise() {
        let s = JointSensors::new(JointSensorConfig::default(), Rng::new(2));
        let q = Joints::from_element(0.123456789);
        let r = JointSensorConfig::default().encoder_resolution_rad;
        let e = s.encoders(&q);
        assert!((e - q).amax() <= 0.5 * r + 1e-15);
    }
}
