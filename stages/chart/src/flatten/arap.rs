//! As-rigid-as-possible refinement of a flattened chart: the local/global
//! method of Liu, Zhang, Xu, Gotsman and Gortler, "A Local/Global Approach
//! to Mesh Parameterization" (SGP 2008), started from the LSCM solution.
//!
//! LSCM (thesis 3.1) keeps angles, not lengths: where a chart curves in two
//! directions its length scale drifts across it (fandisk's side strokes are
//! 16–32 % long). ARAP asks every triangle's map to be a rotation instead
//! of a similarity, so lengths — and with them areas — are kept as well as
//! the surface allows; angles stay close (a map near a rotation is near
//! conformal).
//!
//! Design:
//! * **Energy.** With x the corners of each triangle laid isometrically in
//!   its own plane, E(u, R) = ½ Σ_T Σ_edges cot θ · |(u_a − u_b) − R_T (x_a − x_b)|²
//!   over the three edges (a, b) of T, θ the angle opposite the edge (Liu
//!   et al. eq. 3). The cotangents are exactly the real part of LSCM's C
//!   (−Re C_ab per triangle, see [`lscm`](super::lscm)), computed with the
//!   same degenerate clamp, so the energy the global step minimises is the
//!   one reported.
//! * **Local step.** Per triangle, the rotation R maximising tr(Rᵀ S) with
//!   the cot-weighted cross-covariance S = Σ cot θ (u_a − u_b)(x_a − x_b)ᵀ.
//!   For 2×2 this is closed form: R = rot(φ) with φ = atan2(S₁₀ − S₀₁,
//!   S₀₀ + S₁₁). That is the SVD/polar solution U·diag(1, det UVᵀ)·Vᵀ of
//!   Liu et al., reflection handled: when det S < 0 the SVD's closest
//!   orthogonal matrix is a mirror, and the formula gives the closest
//!   *rotation* (the sign flip on the smaller singular value) without an
//!   SVD, so a triangle can never be asked to fold.
//! * **Global step.** ∂E/∂u = 0 is L u = b with L the cotangent Laplacian —
//!   the same matrix every iteration — and b = Σ cot θ R_T (x_a − x_b) per
//!   directed edge. One vertex is pinned (the first LSCM pin, at its LSCM
//!   position): the energy is invariant only to translation (the local
//!   rotations fix the orientation), so one pin is the whole gauge and it
//!   does not constrain the shape. L is factored once by the LSCM's own
//!   symbolic analysis ([`LscmSymbolic::factorize_real`]) and each
//!   iteration is two sweeps with the u and v columns together.
//! * **Monotone.** Local and global steps each minimise E over their block
//!   exactly, so E(u_k) = min_R E(u_k, R) never increases (block coordinate
//!   descent); the tests check it.
//! * **Stopping.** When an iteration lowers E by less than
//!   [`RELATIVE_TOLERANCE`] of its value, or after [`MAX_ITERATIONS`]. The
//!   relative energy change is what the method itself controls and it is
//!   scale-free (a gradient or step norm would need a length scale per
//!   chart); the cap bounds the time on a chart that converges slowly (the
//!   local/global method converges linearly: most of the gain comes in the
//!   first iterations — on the Gaussian bump of the tests the first
//!   iteration halves E and the mean edge-length error does not change in
//!   the fourth digit after it). A capped result is still used: every
//!   iteration lowered E.
//! * **Normalisation.** Afterwards the chart is turned so that its pins lie
//!   on the +u axis again and normalised as every flattening is (area
//!   scale, centroid at the origin: [`normalise`](super::normalise)): the
//!   UV area = 3D area contract holds for both methods. ARAP's own UV area
//!   is close to the 3D area (0.3 % under it on the Gaussian bump of the
//!   tests, whose curvature is stronger than the shared meshes' charts), so
//!   the rescale is a small, uniform correction of lengths.

use robodraw_mesh::mesh::{cross, dot, norm, sub};

use super::FlattenError;
use super::chart_mesh::ChartMesh;
use super::lscm::LscmSymbolic;

/// Most local/global iterations: the cap keeps a slowly converging chart
/// within the stage's time budget (see the module docs).
pub const MAX_ITERATIONS: u32 = 60;

/// Stop when an iteration lowers the energy by less than this fraction.
pub const RELATIVE_TOLERANCE: f64 = 1e-3;

/// Energies below this (per square metre of chart) are an isometry up to
/// rounding: the chart is developable and LSCM already found it.
const ISOMETRIC_ENERGY: f64 = 1e-20;

/// When to stop iterating.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct ArapStop {
    /// See [`MAX_ITERATIONS`].
    pub max_iterations: u32,
    /// See [`RELATIVE_TOLERANCE`].
    pub relative_tolerance: f64,
}

impl Default for ArapStop {
    fn default() -> Self {
        ArapStop {
            max_iterations: MAX_ITERATIONS,
            relative_tolerance: RELATIVE_TOLERANCE,
        }
    }
}

/// The result of [`refine`].
#[derive(Clone, Debug)]
pub struct Refined {
    /// UV of every local vertex, not yet normalised.
    pub uv: Vec<[f64; 2]>,
    /// E(u_k)/area after each iteration, the start first (k = 0 is the
    /// LSCM): dimensionless, the area-weighted mean of |J − R|²_F/2-like
    /// terms, so charts of any size compare.
    pub energies: Vec<f64>,
    /// Whether the relative change fell below the tolerance (else the cap
    /// stopped it).
    pub converged: bool,
}

/// One triangle's data for the local step: the three edges (t[k] → t[k+1])
/// in the triangle's own plane and their cotangent weights.
#[derive(Clone, Copy)]
struct Frame {
    edge: [[f64; 2]; 3],
    cot: [f64; 3],
}

/// Refines `uv0` (the LSCM of `chart`) by local/global ARAP. `symbolic` is
/// the LSCM's analysis of the chart, `clamp` its degenerate clamp and
/// `gauge` the vertex kept where it is.
pub fn refine(
    chart: &ChartMesh,
    symbolic: &LscmSymbolic,
    clamp: f64,
    uv0: &[[f64; 2]],
    gauge: u32,
    stop: ArapStop,
) -> Result<Refined, FlattenError> {
    let n = chart.vertex_count();
    let frames = frames(chart, clamp);
    let area: f64 = chart.twice_area.iter().map(|a| 0.5 * a).sum();
    let per_area = if area > 0.0 { 1.0 / area } else { 1.0 };
    let (matrix, coupling) = pinned_laplacian(chart, &frames, gauge);
    let factor = symbolic.factorize_real(chart, &matrix)?;
    let fixed = uv0[gauge as usize];

    let mut uv = uv0.to_vec();
    let mut rot = vec![[1.0, 0.0]; chart.triangles.len()];
    let mut energies = vec![local_step(chart, &frames, &uv, &mut rot) * per_area];
    let mut converged = energies[0] <= ISOMETRIC_ENERGY;
    let mut rhs = vec![0.0; 2 * n];
    let mut iteration = 0;
    while !converged && iteration < stop.max_iterations {
        global_rhs(chart, &frames, &rot, &mut rhs);
        for &(v, w) in &coupling {
            rhs[v as usize] -= w * fixed[0];
            rhs[n + v as usize] -= w * fixed[1];
        }
        rhs[gauge as usize] = fixed[0];
        rhs[n + gauge as usize] = fixed[1];
        factor.solve_in_place(chart, &mut rhs, 2)?;
        if rhs.iter().any(|x| !x.is_finite()) {
            return Err(FlattenError::Singular {
                faces: chart.faces.len(),
                first_face: chart.faces[0],
                detail: "the ARAP global step gave a non-finite solution".into(),
            });
        }
        for (v, p) in uv.iter_mut().enumerate() {
            *p = [rhs[v], rhs[n + v]];
        }
        let e = local_step(chart, &frames, &uv, &mut rot) * per_area;
        let previous = *energies.last().expect("the start is recorded");
        energies.push(e);
        iteration += 1;
        converged = e <= ISOMETRIC_ENERGY || previous - e <= stop.relative_tolerance * previous;
    }
    Ok(Refined {
        uv,
        energies,
        converged,
    })
}

/// Turns `uv` about the origin so that pin `pins[1]` lies on the +u axis
/// seen from `pins[0]`, as the LSCM's pins do (the chart's rotation is
/// fixed by its pins; `placement.up` and pictures rely on nothing else).
pub fn align_to_pins(uv: &mut [[f64; 2]], pins: [u32; 2]) {
    let [p, q] = pins.map(|v| uv[v as usize]);
    let d = [q[0] - p[0], q[1] - p[1]];
    let len = d[0].hypot(d[1]);
    if len == 0.0 {
        return;
    }
    let (c, s) = (d[0] / len, d[1] / len);
    for x in uv.iter_mut() {
        *x = [c * x[0] + s * x[1], -s * x[0] + c * x[1]];
    }
}

/// Local frames and cotangent weights of every triangle. The weight of edge
/// (t[k], t[k+1]) is −Re C of that edge in [`lscm::assemble`](super::lscm::assemble),
/// with the same clamp, so the matrix below is Re C.
fn frames(chart: &ChartMesh, clamp: f64) -> Vec<Frame> {
    chart
        .triangles
        .iter()
        .zip(&chart.twice_area)
        .map(|(tri, &d)| {
            let p = tri.map(|v| chart.positions[v as usize]);
            let w = [sub(p[2], p[1]), sub(p[0], p[2]), sub(p[1], p[0])];
            let s = dot(w[0], w[0]) + dot(w[1], w[1]) + dot(w[2], w[2]);
            if s == 0.0 {
                return Frame {
                    edge: [[0.0; 2]; 3],
                    cot: [0.0; 3],
                };
            }
            let inv = 1.0 / d.max(clamp * s);
            let cot = [0, 1, 2].map(|k| -dot(w[k], w[(k + 1) % 3]) * inv);
            Frame {
                edge: planar_edges(p),
                cot,
            }
        })
        .collect()
}

/// Edges x_k − x_{k+1} of the triangle laid isometrically in the plane,
/// on its longest edge (which is never of zero length when the triangle
/// has any extent).
fn planar_edges(p: [[f64; 3]; 3]) -> [[f64; 2]; 3] {
    let len = [0, 1, 2].map(|k| norm(sub(p[(k + 1) % 3], p[k])));
    let k = (0..3).fold(0, |b, k| if len[k] > len[b] { k } else { b });
    let (i, j, l) = (k, (k + 1) % 3, (k + 2) % 3);
    let mut x = [[0.0; 2]; 3];
    let base = sub(p[j], p[i]);
    let a = len[k];
    x[j] = [a, 0.0];
    let e = sub(p[l], p[i]);
    x[l] = [dot(e, base) / a, norm(cross(base, e)) / a];
    [0, 1, 2].map(|k| {
        let (s, t) = (x[k], x[(k + 1) % 3]);
        [s[0] - t[0], s[1] - t[1]]
    })
}

/// The cotangent Laplacian in the chart's slot order with `gauge` turned
/// into an identity row, and the couplings L_{v,gauge} it had (moved to
/// the right-hand side every iteration).
fn pinned_laplacian(
    chart: &ChartMesh,
    frames: &[Frame],
    gauge: u32,
) -> (Vec<f64>, Vec<(u32, f64)>) {
    let mut val = vec![0.0; chart.row_idx.len()];
    for ((tri, f), slots) in chart.triangles.iter().zip(frames).zip(&chart.edge_slot) {
        for k in 0..3 {
            let (a, b) = (tri[k], tri[(k + 1) % 3]);
            let w = f.cot[k];
            val[chart.col_ptr[a as usize] as usize] += w;
            val[chart.col_ptr[b as usize] as usize] += w;
            val[slots[k] as usize] -= w;
        }
    }
    let mut coupling = Vec::new();
    for col in 0..chart.vertex_count() {
        for s in chart.col_range(col).skip(1) {
            let row = chart.row_idx[s];
            if col as u32 == gauge {
                coupling.push((row, val[s]));
                val[s] = 0.0;
            } else if row == gauge {
                coupling.push((col as u32, val[s]));
                val[s] = 0.0;
            }
        }
    }
    val[chart.col_ptr[gauge as usize] as usize] = 1.0;
    (val, coupling)
}

/// The local step: the best rotation of every triangle for `uv`, into
/// `rot` as (cos φ, sin φ); returns E(uv, R) with those rotations.
fn local_step(chart: &ChartMesh, frames: &[Frame], uv: &[[f64; 2]], rot: &mut [[f64; 2]]) -> f64 {
    let mut energy = 0.0;
    for ((tri, f), r) in chart.triangles.iter().zip(frames).zip(rot.iter_mut()) {
        let eu = [0, 1, 2].map(|k| {
            let (a, b) = (uv[tri[k] as usize], uv[tri[(k + 1) % 3] as usize]);
            [a[0] - b[0], a[1] - b[1]]
        });
        // S = Σ cot·eu·exᵀ; only S₀₀ + S₁₁ and S₁₀ − S₀₁ matter.
        let (mut tr, mut skew) = (0.0, 0.0);
        for ((u, x), w) in eu.iter().zip(&f.edge).zip(&f.cot) {
            tr += w * (u[0] * x[0] + u[1] * x[1]);
            skew += w * (u[1] * x[0] - u[0] * x[1]);
        }
        let len = tr.hypot(skew);
        *r = if len > 0.0 {
            [tr / len, skew / len]
        } else {
            [1.0, 0.0]
        };
        let [c, s] = *r;
        for ((u, x), w) in eu.iter().zip(&f.edge).zip(&f.cot) {
            let d = [u[0] - (c * x[0] - s * x[1]), u[1] - (s * x[0] + c * x[1])];
            energy += 0.5 * w * (d[0] * d[0] + d[1] * d[1]);
        }
    }
    energy
}

/// b = Σ cot·R_T·(x_a − x_b) on a, minus the same on b, u column then v.
fn global_rhs(chart: &ChartMesh, frames: &[Frame], rot: &[[f64; 2]], rhs: &mut [f64]) {
    let n = chart.vertex_count();
    rhs.fill(0.0);
    for ((tri, f), &[c, s]) in chart.triangles.iter().zip(frames).zip(rot) {
        for k in 0..3 {
            let (a, b) = (tri[k] as usize, tri[(k + 1) % 3] as usize);
            let x = f.edge[k];
            let w = f.cot[k];
            let g = [w * (c * x[0] - s * x[1]), w * (s * x[0] + c * x[1])];
            rhs[a] += g[0];
            rhs[n + a] += g[1];
            rhs[b] -= g[0];
            rhs[n + b] -= g[1];
        }
    }
}
