//! The spring-loaded pen of thesis 5.1 touching the object.
//!
//! Model (quasi-static: the tip's own mass is negligible at 8 kHz): the pen
//! tip slides in its holder along the pen axis against a preloaded spring.
//! With `d` the depth of the *extended* tip past the surface along the axis,
//! the tip and the surface (contact stiffness `k_c`, plastic and felt) are
//! in series with the spring (stiffness `k`, preload `F₀`, travel `s_max`):
//! - `k_c d ≤ F₀`: the spring does not yield, `F = k_c d`;
//! - otherwise the spring compresses by `s = (k_c d − F₀)/(k_c + k)` and
//!   `F = F₀ + k s`; past the travel the holder is solid, `F = k_c (d − s_max)`.
//!
//! The force on the robot acts at the tool point: `−F a` along the pen axis
//! `a` (the spring), plus Coulomb friction `μ F` against the tip's sliding
//! velocity in the surface's tangent plane (smoothed over 1 mm/s so that an
//! explicit step can resolve it), with the moment of that friction about the
//! tool point (the compressed tip sits `s` behind it).

use nalgebra::Vector3;
use schemars::JsonSchema;
use serde::{Deserialize, Serialize};

use super::surface::{Cast, Surface};

/// The pen's mechanics.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize, JsonSchema)]
#[serde(deny_unknown_fields)]
pub struct PenConfig {
    /// Spring stiffness k, N/mm.
    #[serde(default = "d_stiffness")]
    pub stiffness_n_mm: f64,
    /// Spring preload F₀, N.
    #[serde(default = "d_preload")]
    pub preload_n: f64,
    /// Spring travel s_max, mm.
    #[serde(default = "d_travel")]
    pub travel_mm: f64,
    /// Contact stiffness of tip and surface k_c, N/mm.
    #[serde(default = "d_surface")]
    pub surface_stiffness_n_mm: f64,
    /// Coulomb friction coefficient μ of the tip on the surface.
    #[serde(default = "d_friction")]
    pub friction: f64,
}

fn d_stiffness() -> f64 {
    1.0
}
fn d_preload() -> f64 {
    0.3
}
fn d_travel() -> f64 {
    8.0
}
fn d_surface() -> f64 {
    20.0
}
fn d_friction() -> f64 {
    0.2
}

impl Default for PenConfig {
    fn default() -> Self {
        Self {
            stiffness_n_mm: d_stiffness(),
            preload_n: d_preload(),
            travel_mm: d_travel(),
            surface_stiffness_n_mm: d_surface(),
            friction: d_friction(),
        }
    }
}

impl PenConfig {
    /// Press force at depth `d` (m) past the surface.
    pub fn force(&self, d: f64) -> (f64, f64) {
        if d <= 0.0 {
            return (0.0, 0.0);
        }
        let (k, kc) = (self.stiffness_n_mm * 1e3, self.surface_stiffness_n_mm * 1e3);
        let (f0, travel) = (self.preload_n, self.travel_mm * 1e-3);
        if kc * d <= f0 {
            return (kc * d, 0.0);
        }
        let s = (kc * d - f0) / (kc + k);
        if s > travel {
            (kc * (d - travel), travel)
        } else {
            (f0 + k * s, s)
        }
    }

    /// The depth that gives press force `f` (the inverse of [`Self::force`]), m.
    pub fn depth_for(&self, f: f64) -> f64 {
        let (k, kc) = (self.stiffness_n_mm * 1e3, self.surface_stiffness_n_mm * 1e3);
        let f0 = self.preload_n;
        if f <= f0 {
            return f.max(0.0) / kc;
        }
        let s = ((f - f0) / k).min(self.travel_mm * 1e-3);
        if f - f0 > k * self.travel_mm * 1e-3 {
            return f / kc + self.travel_mm * 1e-3;
        }
        (f0 + k * s) / kc + s
    }
}

/// The contact at one instant.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Contact {
    /// Press force F, N.
    pub force: f64,
    /// Where the tip touches the surface, base frame, m.
    pub point: Vector3<f64>,
    /// Force on the robot at the tool point, N.
    pub wrench_force: Vector3<f64>,
    /// Moment about the tool point, N m.
    pub wrench_moment: Vector3<f64>,
}

/// Extra length behind the extended tip that the cast looks at, m: deeper
/// than the travel plus this and the holder is inside the object.
const BACK_MARGIN: f64 = 0.005;

/// The contact of a pen whose extended tip is at `tip` with axis `axis`
/// (unit, towards the tip), moving at `tip_velocity()` (asked for only when
/// the pen touches); `None` when free.
pub fn contact(
    pen: &PenConfig,
    surface: &Surface,
    tip: &Vector3<f64>,
    axis: &Vector3<f64>,
    tip_velocity: impl FnOnce() -> Vector3<f64>,
) -> Option<Contact> {
    let back = pen.travel_mm * 1e-3 + BACK_MARGIN;
    let from = tip - axis * back;
    let (depth, normal) = match surface.cast(&from, axis, back) {
        Cast::Miss => return None,
        Cast::Enter(hit) => (back - hit.t, hit.normal),
        // the holder itself is in the object: as deep as the cast can tell
        Cast::Inside => (back, -axis),
    };
    let (force, compression) = pen.force(depth);
    if force <= 0.0 {
        return None;
    }
    let point = tip - axis * depth;
    let v = tip_velocity();
    let vt = v - normal * normal.dot(&v);
    let v_s = 1e-3;
    let friction = -vt * (pen.friction * force / (vt.norm_squared() + v_s * v_s).sqrt());
    let wrench_force = -axis * force + friction;
    let wrench_moment = (-axis * compression).cross(&friction);
    Some(Contact {
        force,
        point,
        wrench_force,
        wrench_moment,
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn force_is_continuous_and_depth_for_inverts_it() {
        let pen = PenConfig::default();
        let mut last = 0.0;
        for i in 0..20000 {
            let d = i as f64 * 1e-6;
            let (f, _) = pen.force(d);
            assert!(f >= last - 1e-12 && f - last < 0.06, "d = {d}");
            last = f;
        }
        for f in [0.2, 0.5, 1.0, 4.0, 7.0] {
            let d = pen.depth_for(f);
            assert!((pen.force(d).0 - f).abs() < 1e-9, "{f}: {}", pen.force(d).0);
        }
    }
}
