//! Placement of the pattern on a flattened chart (thesis 3.3, (3.22)–(3.27)).
//!
//! The placement is a similarity h = M·(p − p_cent) + c from the pattern
//! plane to the chart's UV plane:
//! - c is the chart's bounding-box centre (3.22), or the anchor's UV point;
//! - p_cent is the pattern's bounding-box centre (3.23);
//! - M = F·s·R(θ). s is `size / pattern width` when `placement.size_mm` is
//!   given, else the γ-fit (3.25) of the rotated pattern into the chart's
//!   bounding box; θ is `rotation`, plus the angle that turns the pattern's
//!   +y onto `placement.up` when it is given; F = diag(1, ±1) undoes a
//!   mirrored chart (one whose UV triangles are clockwise), so the drawing
//!   is never seen mirrored from outside the object.
//!
//! (3.27) literally adds Δ = c − p_cent after scaling and rotating about
//! the origin, which puts the pattern centre on c only when s = 1 and θ = 0;
//! we scale and rotate about the pattern centre, which is what (3.24)
//! intends.

/// A similarity (possibly with a reflection) from the pattern plane to UV.
#[derive(Clone, Copy, Debug, PartialEq)]
pub(crate) struct Similarity {
    /// Linear part M.
    pub m: [[f64; 2]; 2],
    /// Pattern centre p_cent.
    pub from: [f64; 2],
    /// UV centre c.
    pub to: [f64; 2],
}

impl Similarity {
    /// Builds M = F·s·R(θ) with F = diag(1, `mirror`).
    pub fn new(scale: f64, theta: f64, mirror: f64, from: [f64; 2], to: [f64; 2]) -> Similarity {
        let (s, c) = theta.sin_cos();
        let m = [
            [scale * c, -scale * s],
            [mirror * scale * s, mirror * scale * c],
        ];
        Similarity { m, from, to }
    }

    /// h = M·(p − p_cent) + c (3.27).
    #[inline]
    pub fn apply(&self, p: [f64; 2]) -> [f64; 2] {
        let d = [p[0] - self.from[0], p[1] - self.from[1]];
        [
            self.m[0][0] * d[0] + self.m[0][1] * d[1] + self.to[0],
            self.m[1][0] * d[0] + self.m[1][1] * d[1] + self.to[1],
        ]
    }
}

/// Extent (width, height) of the pattern bounding box after rotating it by θ.
pub(crate) fn rotated_extent(lo: [f64; 2], hi: [f64; 2], theta: f64) -> [f64; 2] {
    let (s, c) = theta.sin_cos();
    let (w, h) = (hi[0] - lo[0], hi[1] - lo[1]);
    [(w * c).abs() + (h * s).abs(), (w * s).abs() + (h * c).abs()]
}

/// The γ-fit scale (3.25): the largest scale that fits a pattern of extent
/// `pattern` into `chart`, times γ. Dimensions where the pattern has no
/// extent do not limit it; a pattern of one point keeps scale 1.
pub(crate) fn fit_scale(gamma: f64, chart: [f64; 2], pattern: [f64; 2]) -> f64 {
    let ratios = (0..2)
        .filter(|&k| pattern[k] > 0.0)
        .map(|k| chart[k] / pattern[k]);
    let min = ratios.fold(f64::INFINITY, f64::min);
    if min.is_finite() { gamma * min } else { 1.0 }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_pattern_centre_lands_on_the_chart_centre() {
        let t = Similarity::new(2.0, 0.3, 1.0, [1.0, 2.0], [5.0, -1.0]);
        assert_eq!(t.apply([1.0, 2.0]), [5.0, -1.0]);
        let a = t.apply([2.0, 2.0]);
        let len = ((a[0] - 5.0).powi(2) + (a[1] + 1.0).powi(2)).sqrt();
        assert!((len - 2.0).abs() < 1e-12);
        assert!(((a[1] + 1.0).atan2(a[0] - 5.0) - 0.3).abs() < 1e-12);
    }

    #[test]
    fn the_fit_follows_3_25() {
        assert_eq!(fit_scale(0.8, [2.0, 1.0], [1.0, 1.0]), 0.8);
        assert_eq!(fit_scale(0.5, [2.0, 1.0], [0.0, 0.25]), 2.0);
        assert_eq!(fit_scale(0.5, [2.0, 1.0], [0.0, 0.0]), 1.0);
        let e = rotated_extent([0.0, 0.0], [2.0, 1.0], std::f64::consts::FRAC_PI_2);
        assert!((e[0] - 1.0).abs() < 1e-12 && (e[1] - 2.0).abs() < 1e-12);
    }
}
