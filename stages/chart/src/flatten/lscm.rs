//! Least-squares conformal map of one chart (thesis 3.1, eqs. 3.8–3.18),
//! solved as the complex Hermitian n×n system C U = 0 with two pins.
//!
//! Design:
//! * **Matrix.** C = N*N (3.15) with N_Tj = W_j/sqrt(d_T) (3.16). Its
//!   entries need no local frame: for corners i, j of triangle T,
//!   conj(W_i)·W_j = (W_i·W_j) + i·(W_i × W_j), where the W are the edge
//!   vectors opposite the corners (3.11) — their dot product is
//!   frame-independent, and their 2D cross product is +d_T for consecutive
//!   corners (i, i+1) of a counter-clockwise triangle. So C is the cotangent
//!   Laplacian (real part, −cot θ per triangle) plus ±i on every directed
//!   edge, which cancels across interior edges of a consistently oriented
//!   chart and survives on the boundary: the free-boundary LSCM energy.
//! * **Degenerate triangles.** d_T is clamped from below at
//!   `clamp · Σ|W|²` (see [`DEGENERATE_CLAMP`]); the clamped weight is still
//!   a row of the form W/sqrt(d), so C stays positive semi-definite and no
//!   division by zero or NaN can occur. It only changes triangles with an
//!   angle below ~`clamp` radians.
//! * **Pins.** Two pinned vertices are kept in the matrix as identity rows
//!   (their couplings moved to the right-hand side), so the sparsity pattern
//!   — and hence the symbolic analysis — depends only on the chart's
//!   connectivity and is reused for any choice of pins.
//! * **Solve.** Supernodal (or, for small charts, simplicial) LLᴴ in c64 with
//!   faer's low-level API and its AMD ordering. A geometric nested
//!   dissection (median plane cuts along the principal axis, one-sided
//!   vertex separators, AMD on the leaves) was measured on the bunny and
//!   lost: nnz(L) 2.24–2.37 M against AMD's 1.79 M, so it was dropped.
//!   The complex form has 3.5× less fill than the real 2n×2n form (3.19)
//!   (notes/mesh.md §1.9) and gives the same minimiser.

use faer::c64;
use faer::dyn_stack::{MemBuffer, MemStack, StackReq};
use faer::linalg::cholesky::llt::factor::LltParams;
use faer::sparse::SparseColMatRef;
use faer::sparse::SymbolicSparseColMatRef;
use faer::sparse::linalg::cholesky::{
    CholeskySymbolicParams, LltRef, SymbolicCholesky, SymbolicCholeskyRaw, SymmetricOrdering,
    factorize_symbolic_cholesky,
};
use faer::{Conj, MatMut, Par, Side, Spec};
use robodraw_mesh::mesh::{cross, dot, norm, sub};

use super::FlattenError;
use super::chart_mesh::ChartMesh;

/// Default relative clamp of d_T (twice the triangle area) against the sum
/// of squared edge lengths. An equilateral triangle has d_T/Σ|W|² ≈ 0.29;
/// 1e-10 only touches triangles with an angle under about 1e-10 rad, whose
/// cotangent weight would otherwise exceed 1e10 and spoil the conditioning.
pub const DEGENERATE_CLAMP: f64 = 1e-10;

/// Values of the lower triangle of C (3.14), in the slot order of `chart`.
pub fn assemble(chart: &ChartMesh, clamp: f64) -> Vec<c64> {
    let mut val = vec![c64::new(0.0, 0.0); chart.row_idx.len()];
    for (t, tri) in chart.triangles.iter().enumerate() {
        let p = tri.map(|v| chart.positions[v as usize]);
        // (3.11): W_k is the edge opposite corner k, in cyclic order.
        let w = [sub(p[2], p[1]), sub(p[0], p[2]), sub(p[1], p[0])];
        let d = norm(cross(sub(p[1], p[0]), sub(p[2], p[0])));
        let ww = [dot(w[0], w[0]), dot(w[1], w[1]), dot(w[2], w[2])];
        let s = ww[0] + ww[1] + ww[2];
        if s == 0.0 {
            // All corners coincide: the triangle constrains nothing.
            continue;
        }
        let inv = 1.0 / d.max(clamp * s);
        let im = d * inv;
        for k in 0..3 {
            val[chart.col_ptr[tri[k] as usize] as usize].re += ww[k] * inv;
            let (a, b) = (tri[k], tri[(k + 1) % 3]);
            let re = dot(w[k], w[(k + 1) % 3]) * inv;
            // C_ab = re + i·im for the directed edge a → b; storage holds
            // C_{max,min}, so the edge stored from the other end is conj.
            let slot = &mut val[chart.edge_slot[t][k] as usize];
            slot.re += re;
            slot.im += if a > b { im } else { -im };
        }
    }
    val
}

/// Turns the two pins into identity rows with prescribed values `target`:
/// their couplings move into the returned right-hand side, the pattern is
/// unchanged.
pub fn pin(chart: &ChartMesh, val: &mut [c64], pins: [u32; 2], target: [c64; 2]) -> Vec<c64> {
    let n = chart.vertex_count();
    let mut rhs = vec![c64::new(0.0, 0.0); n];
    let which = |v: u32| pins.iter().position(|&p| p == v);
    let is_pinned = |v: u32| v == pins[0] || v == pins[1];
    for &p in &pins {
        // Column p (rows > p): entries C_{row,p}.
        for s in chart.col_range(p as usize).skip(1) {
            let row = chart.row_idx[s] as usize;
            if !is_pinned(row as u32) {
                rhs[row] -= val[s] * target[which(p).expect("pin")];
            }
            val[s] = c64::new(0.0, 0.0);
        }
    }
    // Row p (columns < p): entries C_{p,col}; the equation of `col` sees
    // C_{col,p} = conj(C_{p,col}).
    for (col, r) in rhs.iter_mut().enumerate() {
        if is_pinned(col as u32) {
            continue;
        }
        for s in chart.col_range(col).skip(1) {
            if let Some(k) = which(chart.row_idx[s]) {
                *r -= val[s].conj() * target[k];
                val[s] = c64::new(0.0, 0.0);
            }
        }
    }
    for (k, &p) in pins.iter().enumerate() {
        val[chart.col_ptr[p as usize] as usize] = c64::new(1.0, 0.0);
        rhs[p as usize] = target[k];
    }
    rhs
}

/// Symbolic Cholesky analysis of a chart's pattern: ordering, elimination
/// tree, supernodes. Reusable for every solve on the same connectivity.
pub struct LscmSymbolic {
    inner: SymbolicCholesky<u32>,
}

impl LscmSymbolic {
    /// Orders and analyses the pattern of `chart`.
    pub fn analyse(chart: &ChartMesh) -> Result<LscmSymbolic, FlattenError> {
        let n = chart.vertex_count();
        let pattern =
            SymbolicSparseColMatRef::new_checked(n, n, &chart.col_ptr, None, &chart.row_idx);
        let ord = SymmetricOrdering::Amd;
        let inner = factorize_symbolic_cholesky(
            pattern,
            Side::Lower,
            ord,
            CholeskySymbolicParams::default(),
        )
        .map_err(|e| FlattenError::Solver {
            faces: chart.faces.len(),
            detail: format!("{e:?}"),
        })?;
        Ok(LscmSymbolic { inner })
    }

    /// Stored entries of the factor L.
    pub fn factor_nnz(&self) -> usize {
        self.inner.len_val()
    }

    /// Whether faer chose the supernodal (blocked) factorisation.
    pub fn is_supernodal(&self) -> bool {
        matches!(self.inner.raw(), SymbolicCholeskyRaw::Supernodal(_))
    }

    /// Numeric LLᴴ factorisation of the pinned matrix `val` (from
    /// [`assemble`] and [`pin`] on the chart this was analysed for).
    pub fn factorize(
        &self,
        chart: &ChartMesh,
        val: &[c64],
    ) -> Result<LscmFactor<'_>, FlattenError> {
        let n = chart.vertex_count();
        let a = SparseColMatRef::new(
            SymbolicSparseColMatRef::new_checked(n, n, &chart.col_ptr, None, &chart.row_idx),
            val,
        );
        let params = Spec::<LltParams, c64>::default();
        let mut mem = scratch(
            self.inner
                .factorize_numeric_llt_scratch::<c64>(Par::Seq, params),
            chart,
        )?;
        let mut l_val = vec![c64::new(0.0, 0.0); self.inner.len_val()];
        self.inner
            .factorize_numeric_llt(
                &mut l_val,
                a,
                Side::Lower,
                Default::default(),
                Par::Seq,
                MemStack::new(&mut mem),
                params,
            )
            .map_err(|e| FlattenError::Singular {
                faces: chart.faces.len(),
                first_face: chart.faces[0],
                detail: format!("{e:?}"),
            })?;
        Ok(LscmFactor {
            symbolic: self,
            l_val,
        })
    }
}

/// The numeric factor L of one pinned LSCM matrix.
pub struct LscmFactor<'a> {
    symbolic: &'a LscmSymbolic,
    l_val: Vec<c64>,
}

impl LscmFactor<'_> {
    /// Solves C U = rhs (forward and back substitution).
    pub fn solve(&self, chart: &ChartMesh, rhs: Vec<c64>) -> Result<Vec<c64>, FlattenError> {
        let n = chart.vertex_count();
        let inner = &self.symbolic.inner;
        let mut mem = scratch(inner.solve_in_place_scratch::<c64>(1, Par::Seq), chart)?;
        let llt = LltRef::new(inner, &self.l_val);
        let mut x = rhs;
        llt.solve_in_place_with_conj(
            Conj::No,
            MatMut::from_column_major_slice_mut(&mut x, n, 1),
            Par::Seq,
            MemStack::new(&mut mem),
        );
        Ok(x)
    }
}

fn scratch(req: StackReq, chart: &ChartMesh) -> Result<MemBuffer, FlattenError> {
    MemBuffer::try_new(req).map_err(|_| FlattenError::Solver {
        faces: chart.faces.len(),
        detail: "out of memory for the factorisation workspace".into(),
    })
}

#[cfg(test)]
mod tests {
    use super::*;
    use robodraw_mesh::Mesh;

    /// The assembled C equals N*N built densely from (3.11)/(3.16) in an
    /// explicit local frame per triangle.
    #[test]
    fn assembled_matrix_matches_dense_n_star_n() {
        let mesh = Mesh {
            positions: vec![
                [0.0, 0.0, 0.0],
                [1.0, 0.1, 0.2],
                [0.2, 1.1, -0.1],
                [1.3, 1.2, 0.4],
                [0.6, -0.8, 0.3],
            ],
            faces: vec![[0, 1, 2], [1, 3, 2], [0, 4, 1]],
        };
        let chart = ChartMesh::new(&mesh, &[0, 1, 2]);
        let val = assemble(&chart, DEGENERATE_CLAMP);
        let n = chart.vertex_count();
        let mut dense = vec![vec![c64::new(0.0, 0.0); n]; n];
        for tri in &chart.triangles {
            let p = tri.map(|v| chart.positions[v as usize]);
            let e1 = sub(p[1], p[0]);
            let e2 = sub(p[2], p[0]);
            let x = robodraw_mesh::mesh::normalize(e1);
            let nrm = robodraw_mesh::mesh::normalize(cross(e1, e2));
            let y = cross(nrm, x);
            let z = [
                c64::new(0.0, 0.0),
                c64::new(dot(e1, x), 0.0),
                c64::new(dot(e2, x), dot(e2, y)),
            ];
            let d = z[1].re * z[2].im;
            let w = [z[2] - z[1], z[0] - z[2], z[1] - z[0]];
            for i in 0..3 {
                for j in 0..3 {
                    dense[tri[i] as usize][tri[j] as usize] += w[i].conj() * w[j] / d;
                }
            }
        }
        let slots =
            (0..chart.vertex_count()).flat_map(|col| chart.col_range(col).map(move |s| (col, s)));
        for (col, s) in slots {
            let row = chart.row_idx[s] as usize;
            let diff = (val[s] - dense[row][col]).norm();
            assert!(
                diff < 1e-12,
                "C[{row},{col}] = {} vs {}",
                val[s],
                dense[row][col]
            );
        }
    }
}
