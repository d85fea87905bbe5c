//! Distortion of a flattened chart (notes/mesh.md §2): per triangle the
//! singular values σ1 ≥ σ2 of the Jacobian J of the linear map from the
//! triangle's own plane to UV, then area-weighted aggregates.
//!
//! J in closed form: with the triangle in its plane as z0 = 0,
//! z1 = (a, 0), z2 = (c, d) and UV edges q1 = U1 − U0, q2 = U2 − U0,
//! J = [q1 | q2]·[z1 | z2]⁻¹, i.e. column 0 is q1/a and column 1 is
//! (a·q2 − c·q1)/(a·d). Its singular values come from the conformal /
//! anticonformal split J = [E −H; H E] + [F G; G −F]: σ1 = Q + R and
//! σ2 = |Q − R| with Q = |(E, H)|, R = |(F, G)|, so a similarity has
//! R = 0 and σ1/σ2 = 1 up to rounding.

use robodraw_mesh::mesh::{cross, dot, norm, sub};

use super::chart_mesh::ChartMesh;
use super::overlap::boundary_crossings;
use crate::atlas::ChartMetrics;

/// σ1 ≥ σ2 and the signed area scale det J of one triangle's map, or
/// `None` for a triangle without 3D area.
pub fn singular_values(p: [[f64; 3]; 3], uv: [[f64; 2]; 3]) -> Option<(f64, f64, f64)> {
    let twice_area = norm(cross(sub(p[1], p[0]), sub(p[2], p[0])));
    singular_values_with_area(p, uv, twice_area)
}

/// [`singular_values`] with the triangle's doubled 3D area given, so the
/// metrics loop computes it once. Two divisions: a·d is the doubled area.
fn singular_values_with_area(
    p: [[f64; 3]; 3],
    uv: [[f64; 2]; 3],
    twice_area: f64,
) -> Option<(f64, f64, f64)> {
    let e1 = sub(p[1], p[0]);
    let e2 = sub(p[2], p[0]);
    let a = norm(e1);
    if a == 0.0 || twice_area == 0.0 {
        return None;
    }
    let inv_a = 1.0 / a;
    let inv_ad = 1.0 / twice_area;
    let c = dot(e2, e1) * inv_a;
    let q1 = [uv[1][0] - uv[0][0], uv[1][1] - uv[0][1]];
    let q2 = [uv[2][0] - uv[0][0], uv[2][1] - uv[0][1]];
    let j00 = q1[0] * inv_a;
    let j10 = q1[1] * inv_a;
    let j01 = (a * q2[0] - c * q1[0]) * inv_ad;
    let j11 = (a * q2[1] - c * q1[1]) * inv_ad;
    let (e, f) = (0.5 * (j00 + j11), 0.5 * (j00 - j11));
    let (g, h) = (0.5 * (j10 + j01), 0.5 * (j10 - j01));
    let q = (e * e + h * h).sqrt();
    let r = (f * f + g * g).sqrt();
    Some((q + r, (q - r).abs(), j00 * j11 - j01 * j10))
}

/// Signed UV area of triangle `t`.
#[inline]
pub fn uv_area(uv: &[[f64; 2]], t: [u32; 3]) -> f64 {
    let [a, b, c] = t.map(|v| uv[v as usize]);
    0.5 * ((b[0] - a[0]) * (c[1] - a[1]) - (b[1] - a[1]) * (c[0] - a[0]))
}

/// Orientation of one UV triangle relative to its 3D face.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Orientation {
    /// Positive area beyond rounding.
    Positive,
    /// Negative area beyond rounding: folded over.
    Flipped,
    /// |area| within the rounding error of its own computation, so its sign
    /// means nothing: a barycentric lookup there is ill-posed.
    Collapsed,
}

/// Classifies triangle `t`. The rounding bound: UV coordinates of size up
/// to `radius` carry absolute error ~ε·radius, so the area error is at most
/// ~ε·radius·(|q1| + |q2|); we use 8× that.
pub fn orientation(uv: &[[f64; 2]], t: [u32; 3], radius: f64) -> Orientation {
    let [a, b, c] = t.map(|v| uv[v as usize]);
    let q1 = ((b[0] - a[0]).powi(2) + (b[1] - a[1]).powi(2)).sqrt();
    let q2 = ((c[0] - a[0]).powi(2) + (c[1] - a[1]).powi(2)).sqrt();
    let area = uv_area(uv, t);
    let tol = 8.0 * f64::EPSILON * radius.max(q1.max(q2)) * (q1 + q2);
    if area.abs() <= tol {
        Orientation::Collapsed
    } else if area < 0.0 {
        Orientation::Flipped
    } else {
        Orientation::Positive
    }
}

/// Largest |UV| coordinate: the scale of rounding in UV.
pub fn uv_radius(uv: &[[f64; 2]]) -> f64 {
    uv.iter()
        .fold(0.0f64, |m, p| m.max(p[0].abs()).max(p[1].abs()))
}

/// All [`ChartMetrics`] of `chart` flattened to `uv`.
pub fn chart_metrics(chart: &ChartMesh, uv: &[[f64; 2]]) -> ChartMetrics {
    let nt = chart.triangles.len();
    let radius = uv_radius(uv);
    let mut m = ChartMetrics::default();
    let (mut area3_total, mut area_uv_total, mut qc_sum, mut l2_sum) = (0.0, 0.0, 0.0, 0.0);
    let mut qc = Vec::with_capacity(nt);
    // (det J, 3D area); det J becomes r_T once ΣA_uv is known.
    let mut ad = Vec::with_capacity(nt);
    for (&t, &twice_area) in chart.triangles.iter().zip(&chart.twice_area) {
        match orientation(uv, t, radius) {
            Orientation::Positive => {}
            Orientation::Flipped => m.flipped += 1,
            Orientation::Collapsed => m.collapsed += 1,
        }
        let p = t.map(|v| chart.positions[v as usize]);
        let w = 0.5 * twice_area;
        area3_total += w;
        area_uv_total += uv_area(uv, t);
        let Some((s1, s2, det)) =
            singular_values_with_area(p, t.map(|v| uv[v as usize]), twice_area)
        else {
            continue;
        };
        // σ1/σ2 and Sander's stretch of the inverse map (singular values
        // 1/σ2, 1/σ1): ½(1/σ1² + 1/σ2²) = ½(σ1² + σ2²)/(σ1σ2)², one division.
        let (k, l2) = if s2 > 0.0 {
            let inv = 1.0 / (s1 * s2);
            (s1 * s1 * inv, 0.5 * (s1 * s1 + s2 * s2) * inv * inv)
        } else {
            (f64::INFINITY, f64::INFINITY)
        };
        qc_sum += w * k;
        l2_sum += w * l2;
        m.qc_max = m.qc_max.max(k);
        qc.push((k, w));
        ad.push((det, w));
    }
    m.area = area3_total;
    // r_T = (A_uv/ΣA_uv)/(A_3d/ΣA_3d) = det J · ΣA_3d/ΣA_uv.
    let norm_area = if area_uv_total > 0.0 {
        area3_total / area_uv_total
    } else {
        f64::NAN
    };
    for e in &mut ad {
        let r = e.0 * norm_area;
        e.0 = if r > 0.0 {
            r.max(1.0 / r)
        } else {
            f64::INFINITY
        };
    }
    m.qc_mean = qc_sum / area3_total;
    // Normalised by sqrt(ΣA_uv/ΣA_3d), so a uniform scale does not count.
    m.l2_stretch = (l2_sum / area3_total / norm_area).sqrt();
    m.qc_p99 = weighted_percentile(&mut qc, 0.99);
    m.area_p99 = weighted_percentile(&mut ad, 0.99);
    m.overlaps = boundary_crossings(uv, &chart.boundary_edges());
    m
}

/// Smallest value v such that the weight of values ≤ v is at least `q` of
/// the total (NaN for no weight). Weighted quickselect: expected O(n), so
/// the metrics of a 70k-triangle chart cost no sort.
pub fn weighted_percentile(values: &mut [(f64, f64)], q: f64) -> f64 {
    let total: f64 = values.iter().map(|v| v.1).sum();
    if total.is_nan() || total <= 0.0 {
        return f64::NAN;
    }
    let target = q * total;
    let by_value = |a: &(f64, f64), b: &(f64, f64)| a.0.total_cmp(&b.0);
    // Invariant: the answer is in values[lo..hi]; `below` weighs values[..lo].
    let (mut lo, mut hi, mut below) = (0, values.len(), 0.0);
    while hi - lo > 32 {
        let mid = lo + (hi - lo) / 2;
        values[lo..hi].select_nth_unstable_by(mid - lo, by_value);
        let left: f64 = values[lo..mid].iter().map(|v| v.1).sum();
        if below + left >= target {
            hi = mid;
        } else if below + left + values[mid].1 >= target {
            return values[mid].0;
        } else {
            below += left + values[mid].1;
            lo = mid + 1;
        }
    }
    values[lo..hi].sort_unstable_by(by_value);
    for &(v, w) in &values[lo..hi] {
        below += w;
        if below >= target {
            return v;
        }
    }
    // Rounding left the target just above the running sum: the largest value.
    values[lo..hi]
        .last()
        .map_or(values[lo.saturating_sub(1)].0, |v| v.0)
}

#[cfg(test)]
mod tests {
    use super::*;

    const TRI: [[f64; 3]; 3] = [[0.0, 0.0, 0.0], [2.0, 0.0, 1.0], [0.5, 1.5, -0.5]];

    #[test]
    fn a_similarity_has_equal_singular_values() {
        // Map: rotate the triangle into its plane, scale by 3, turn by 0.7 rad.
        let e1 = sub(TRI[1], TRI[0]);
        let e2 = sub(TRI[2], TRI[0]);
        let x = robodraw_mesh::mesh::normalize(e1);
        let y = robodraw_mesh::mesh::normalize(cross(cross(e1, e2), e1));
        let (c, s) = (0.7f64.cos(), 0.7f64.sin());
        let uv = TRI.map(|p| {
            let (u, v) = (3.0 * dot(sub(p, TRI[0]), x), 3.0 * dot(sub(p, TRI[0]), y));
            [c * u - s * v + 5.0, s * u + c * v - 2.0]
        });
        let (s1, s2, det) = singular_values(TRI, uv).unwrap();
        assert!((s1 - 3.0).abs() < 1e-12 && (s2 - 3.0).abs() < 1e-12);
        assert!((det - 9.0).abs() < 1e-11);
    }

    #[test]
    fn a_stretch_and_a_mirror_show_in_sigma_and_det() {
        let p = [[0.0, 0.0, 0.0], [1.0, 0.0, 0.0], [0.0, 1.0, 0.0]];
        let (s1, s2, det) = singular_values(p, [[0.0, 0.0], [4.0, 0.0], [0.0, 1.0]]).unwrap();
        assert_eq!((s1, s2, det), (4.0, 1.0, 4.0));
        let (_, _, det) = singular_values(p, [[0.0, 0.0], [0.0, 1.0], [1.0, 0.0]]).unwrap();
        assert_eq!(det, -1.0);
        assert_eq!(singular_values([[0.0; 3]; 3], [[0.0; 2]; 3]), None);
    }

    #[test]
    fn orientation_classes() {
        let uv = [[0.0, 0.0], [1.0, 0.0], [0.0, 1.0], [2.0, 0.0]];
        assert_eq!(orientation(&uv, [0, 1, 2], 2.0), Orientation::Positive);
        assert_eq!(orientation(&uv, [0, 2, 1], 2.0), Orientation::Flipped);
        assert_eq!(orientation(&uv, [0, 1, 3], 2.0), Orientation::Collapsed);
    }

    #[test]
    fn quickselect_percentile_equals_the_sorted_walk() {
        let mut s = 12345u64;
        let mut v: Vec<(f64, f64)> = (0..5000)
            .map(|_| {
                s = s.wrapping_mul(6364136223846793005).wrapping_add(1);
                ((s >> 40) as f64, ((s >> 20) & 0xff) as f64 + 1.0)
            })
            .collect();
        let mut sorted = v.clone();
        sorted.sort_by(|a, b| a.0.total_cmp(&b.0));
        let total: f64 = sorted.iter().map(|x| x.1).sum();
        for q in [0.0, 0.1, 0.5, 0.9, 0.99, 1.0] {
            let mut acc = 0.0;
            let want = sorted.iter().find(|x| {
                acc += x.1;
                acc >= q * total
            });
            assert_eq!(weighted_percentile(&mut v, q), want.unwrap().0, "q = {q}");
        }
    }

    #[test]
    fn percentile_is_weighted() {
        let mut v = vec![(3.0, 1.0), (1.0, 98.0), (2.0, 1.0)];
        assert_eq!(weighted_percentile(&mut v, 0.5), 1.0);
        assert_eq!(weighted_percentile(&mut v, 0.99), 2.0);
        assert_eq!(weighted_percentile(&mut v, 1.0), 3.0);
        assert!(weighted_percentile(&mut [], 0.5).is_nan());
    }
}
