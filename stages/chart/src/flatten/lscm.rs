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
//!   (In floating point the ±i is d·(1/d) = 1 ± ε, so an interior edge
//!   keeps a residue of at most 2ε; see [`IMAG_RESIDUE`].)
//! * **Degenerate triangles.** d_T is clamped from below at
//!   `clamp · Σ|W|²` (see [`DEGENERATE_CLAMP`]); the clamped weight is still
//!   a row of the form W/sqrt(d), so C stays positive semi-definite and no
//!   division by zero or NaN can occur. It only changes triangles with an
//!   angle below ~`clamp` radians (their ±i is d/(clamp·Σ|W|²) < 1 and does
//!   not cancel: their vertices become coupled, see below).
//! * **Pins.** Two pinned vertices are kept in the matrix as identity rows
//!   (their couplings moved to the right-hand side), so the sparsity pattern
//!   — and hence the symbolic analysis — depends only on the chart's
//!   connectivity and on which entries are complex, not on the pins.
//! * **Real–complex split.** Call the vertices that touch an entry with an
//!   imaginary part above [`IMAG_RESIDUE`] *coupled* (K: the boundary, plus
//!   vertices of clamped, non-manifold or inconsistently oriented
//!   triangles), the rest interior (I); the residues below it are dropped,
//!   which is within the rounding of the assembly itself. With K ordered last, C = [R_II R_IK; R_KI R_KK + iB_KK]
//!   where R = Re C is the (pinned) cotangent Laplacian, symmetric positive
//!   definite because C is Hermitian positive definite. Then the real
//!   LLᵀ = R gives everything but the K block: the Schur complement of C on
//!   K is S = L_KK L_KKᵀ + iB_KK (dense k×k, factored by dense complex
//!   LLᴴ), and C U = b is solved by one forward sweep z = L⁻¹b, the dense
//!   solve S U_K = L_KK z_K, z_K ← L_KKᵀ U_K and one backward sweep
//!   U = L⁻ᵀz. That is block Gaussian elimination of C itself, so the
//!   minimiser is the same up to rounding; but the sparse factor is real
//!   (a quarter of the multiply-adds and half the memory of c64). It pays
//!   when K is small against the factor: the bunny as one chart (5 small
//!   holes) has k = 221 of 34,834 vertices. A disk-like chart has
//!   k ≈ 3.5·√n, whose dense Schur complement costs more than the whole
//!   complex factor, so [`LscmSymbolic::analyse`] keeps such charts on the
//!   complex path (rule: k³ ≤ the complex factor's multiply-adds, k ≤
//!   [`SPLIT_MAX_COUPLED`], n ≥ [`SPLIT_MIN_VERTICES`]).
//! * **Solve.** Supernodal (or, for small charts, simplicial) LLᴴ in c64
//!   with faer's low-level API and its AMD ordering; on the split path a
//!   supernodal real LLᵀ on the same AMD order with K moved to the end
//!   (stable partition; AMD on the interior graph alone gave the same fill
//!   within 2 %), with forward and backward sweeps written here for a real
//!   factor and a complex right-hand side.
//! * **Orderings tried and rejected** (bunny, 34,834 vertices; nnz(L) and
//!   multiply-adds Σc² of the complex factor):
//!   - A geometric nested dissection (median plane cuts along the principal
//!     axis, one-sided vertex separators, AMD on the leaves): nnz(L)
//!     2.24–2.37 M against AMD's 1.79 M.
//!   - METIS 5.2 `METIS_NodeND` (crate `metis-sys`, vendored C): nnz(L)
//!     1.26 M, Σc² 97 M against AMD's 203 M, but the ordering alone took
//!     150–280 ms on the 2-core bench machine (AMD + symbolic: 22 ms), and
//!     faer's numeric LLᴴ did not get faster (20,212 supernodes against
//!     9,339: per-update overhead ate the halved flops). Options tried:
//!     nseps 2, ccorder, no compression, niter 1, other seeds — all ≥ 188 ms.
//!   - Looser supernode relaxation (faer's `relax` up to (16, 1.0)): more
//!     fill, no faster numeric, for AMD and METIS alike; none at all makes
//!     the real numeric 60–65 ms instead of ≈ 35.
//!   - AMD on a matching-coarsened graph (greedy pairs, 17 k nodes, each
//!     pair expanded in place): ordering ≈ 4 ms faster but nnz(L) 2.49 M
//!     (+21 %) and `solve_chart` no faster in interleaved runs (79–85 ms
//!     against 73–83 ms).
//!   - AMD without aggressive absorption: nnz(L) 1.97 M (−4 %), timing
//!     within the noise of the shared machine.
//!   - For the split path, AMD on the interior graph alone instead of the
//!     stable partition: nnz(L) 2.02 M against 2.05 M, same time.
//! * **Complex, not real 2n×2n.** The complex form has 3.5× less fill than
//!   the real 2n×2n form (3.19) (notes/mesh.md §1.9) and gives the same
//!   minimiser; the split above keeps that advantage and makes the sparse
//!   part real.

use faer::c64;
use faer::dyn_stack::{MemBuffer, MemStack, StackReq};
use faer::linalg::cholesky::llt::factor::{
    LltParams, cholesky_in_place, cholesky_in_place_scratch,
};
use faer::linalg::matmul::matmul;
use faer::linalg::triangular_solve::{
    solve_lower_triangular_in_place, solve_upper_triangular_in_place,
};
use faer::perm::PermRef;
use faer::sparse::SparseColMatRef;
use faer::sparse::SymbolicSparseColMatRef;
use faer::sparse::linalg::SupernodalThreshold;
use faer::sparse::linalg::amd;
use faer::sparse::linalg::cholesky::supernodal::SymbolicSupernodalCholesky;
use faer::sparse::linalg::cholesky::{
    CholeskySymbolicParams, LltRef, SymbolicCholesky, SymbolicCholeskyRaw, SymmetricOrdering,
    factorize_symbolic_cholesky,
};
use faer::{Accum, Conj, Mat, MatMut, Par, Side, Spec};
use robodraw_mesh::mesh::{dot, sub};

use super::FlattenError;
use super::chart_mesh::ChartMesh;

/// Default relative clamp of d_T (twice the triangle area) against the sum
/// of squared edge lengths. An equilateral triangle has d_T/Σ|W|² ≈ 0.29;
/// 1e-10 only touches triangles with an angle under about 1e-10 rad, whose
/// cotangent weight would otherwise exceed 1e10 and spoil the conditioning.
pub const DEGENERATE_CLAMP: f64 = 1e-10;

/// Imaginary parts up to this are rounding residues, not couplings: an
/// interior edge gets 1 ± ε from each of its two triangles (d·(1/d)), so at
/// most 2ε; every entry of C is O(1) and carries assembly rounding of that
/// order already. The split path treats them as zero.
pub const IMAG_RESIDUE: f64 = 8.0 * f64::EPSILON;

/// Most coupled vertices for the real–complex split: the dense Schur
/// complement is k×k c64 (1024² · 16 B = 16 MiB).
pub const SPLIT_MAX_COUPLED: usize = 1024;

/// Smallest chart for the real–complex split: below, the complex factor
/// takes well under a millisecond and one code path is simpler to trust.
pub const SPLIT_MIN_VERTICES: usize = 1000;

/// Values of the lower triangle of C (3.14), in the slot order of `chart`.
pub fn assemble(chart: &ChartMesh, clamp: f64) -> Vec<c64> {
    let mut val = vec![c64::new(0.0, 0.0); chart.row_idx.len()];
    for (t, tri) in chart.triangles.iter().enumerate() {
        let p = tri.map(|v| chart.positions[v as usize]);
        // (3.11): W_k is the edge opposite corner k, in cyclic order.
        let w = [sub(p[2], p[1]), sub(p[0], p[2]), sub(p[1], p[0])];
        let d = chart.twice_area[t];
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
/// tree, supernodes, and the choice between the complex factor and the
/// real–complex split. Reusable for every solve on the same chart values
/// with any pins.
pub struct LscmSymbolic {
    inner: SymbolicCholesky<u32>,
    /// `Some(k)`: the split, with the k coupled vertices as the last k
    /// columns of the real factor `inner`.
    coupled: Option<usize>,
}

/// Which factorisation [`LscmSymbolic::analyse_with`] prepares.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum SolvePath {
    /// The real–complex split when it pays (see the module docs), else the
    /// complex factor.
    Auto,
    /// Always the complex LLᴴ of C.
    Complex,
    /// Always the real–complex split (for tests and benchmarks).
    Split,
}

impl LscmSymbolic {
    /// Orders and analyses the pattern of `chart` on [`SolvePath::Auto`];
    /// `val` are the unpinned values from [`assemble`], which tell the
    /// coupled vertices.
    pub fn analyse(chart: &ChartMesh, val: &[c64]) -> Result<LscmSymbolic, FlattenError> {
        LscmSymbolic::analyse_with(chart, val, SolvePath::Auto)
    }

    /// [`LscmSymbolic::analyse`] on a chosen path.
    pub fn analyse_with(
        chart: &ChartMesh,
        val: &[c64],
        path: SolvePath,
    ) -> Result<LscmSymbolic, FlattenError> {
        let n = chart.vertex_count();
        let pattern =
            SymbolicSparseColMatRef::new_checked(n, n, &chart.col_ptr, None, &chart.row_idx);
        let (mut fwd, mut inv, flops) = amd_order(chart, pattern)?;
        let coupled = coupled_vertices(chart, val);
        let k = coupled.iter().filter(|&&c| c).count();
        let split = match path {
            SolvePath::Complex => false,
            SolvePath::Split => true,
            SolvePath::Auto => split_pays(n, k, flops.n_mult_subs_ldl),
        };
        let mut params = CholeskySymbolicParams::default();
        if split {
            // Stable partition of the AMD order: interior first, K last.
            let order: Vec<u32> = (fwd.iter().copied().filter(|&v| !coupled[v as usize]))
                .chain(fwd.iter().copied().filter(|&v| coupled[v as usize]))
                .collect();
            fwd = order;
            for (i, &v) in fwd.iter().enumerate() {
                inv[v as usize] = i as u32;
            }
            // The sweeps below are written for the supernodal layout.
            params.supernodal_flop_ratio_threshold = SupernodalThreshold::FORCE_SUPERNODAL;
        }
        let inner = factorize_symbolic_cholesky(
            pattern,
            Side::Lower,
            SymmetricOrdering::Custom(PermRef::new_checked(&fwd, &inv, n)),
            params,
        )
        .map_err(|e| solver_error(chart, e))?;
        Ok(LscmSymbolic {
            inner,
            coupled: split.then_some(k),
        })
    }

    /// Stored entries of the factor L.
    pub fn factor_nnz(&self) -> usize {
        self.inner.len_val()
    }

    /// Whether faer chose the supernodal (blocked) factorisation.
    pub fn is_supernodal(&self) -> bool {
        matches!(self.inner.raw(), SymbolicCholeskyRaw::Supernodal(_))
    }

    /// Number of coupled vertices if the chart takes the real–complex split
    /// (see the module docs), `None` on the complex path.
    pub fn coupled_count(&self) -> Option<usize> {
        self.coupled
    }

    /// Numeric factorisation of the pinned matrix `val` (from [`assemble`]
    /// and [`pin`] on the chart this was analysed for): LLᴴ of C, or on the
    /// split path LLᵀ of Re C and the dense LLᴴ of the Schur complement.
    pub fn factorize(
        &self,
        chart: &ChartMesh,
        val: &[c64],
    ) -> Result<LscmFactor<'_>, FlattenError> {
        let numeric = match self.coupled {
            None => {
                let mut l_val = vec![c64::new(0.0, 0.0); self.inner.len_val()];
                self.numeric_llt(chart, val, &mut l_val)?;
                Numeric::Complex(l_val)
            }
            Some(k) => {
                let re: Vec<f64> = val.iter().map(|z| z.re).collect();
                // `vec![0.0; _]` is calloc: no pass over 16 MB before faer's.
                let mut l_val = vec![0.0; self.inner.len_val()];
                self.numeric_llt(chart, &re, &mut l_val)?;
                let l_kk = self.trailing_block(&l_val, k);
                let schur = self.schur(chart, val, &l_kk)?;
                Numeric::Split { l_val, l_kk, schur }
            }
        };
        Ok(LscmFactor {
            symbolic: self,
            numeric,
        })
    }

    /// faer's numeric LLᴴ of `val` (c64 or f64) on this pattern, into
    /// `l_val` (`len_val` entries).
    fn numeric_llt<T: faer::traits::ComplexField>(
        &self,
        chart: &ChartMesh,
        val: &[T],
        l_val: &mut [T],
    ) -> Result<(), FlattenError> {
        let n = chart.vertex_count();
        let a = SparseColMatRef::new(
            SymbolicSparseColMatRef::new_checked(n, n, &chart.col_ptr, None, &chart.row_idx),
            val,
        );
        let params = Spec::<LltParams, T>::default();
        let mut mem = scratch(
            self.inner
                .factorize_numeric_llt_scratch::<T>(Par::Seq, params),
            chart,
        )?;
        self.inner
            .factorize_numeric_llt(
                l_val,
                a,
                Side::Lower,
                Default::default(),
                Par::Seq,
                MemStack::new(&mut mem),
                params,
            )
            .map_err(|e| singular_error(chart, format!("{e:?}")))?;
        Ok(())
    }

    /// Numeric LLᵀ of a real symmetric positive definite matrix on this
    /// pattern (lower triangle in the chart's slot order): the ARAP
    /// refinement's pinned cotangent Laplacian, which is Re C with other
    /// pins, so the ordering and symbolic analysis of the LSCM are reused.
    pub fn factorize_real(
        &self,
        chart: &ChartMesh,
        val: &[f64],
    ) -> Result<RealFactor<'_>, FlattenError> {
        let mut l_val = vec![0.0; self.inner.len_val()];
        self.numeric_llt(chart, val, &mut l_val)?;
        Ok(RealFactor {
            symbolic: self,
            l_val,
        })
    }

    fn supernodal(&self) -> &SymbolicSupernodalCholesky<u32> {
        match self.inner.raw() {
            SymbolicCholeskyRaw::Supernodal(s) => s,
            SymbolicCholeskyRaw::Simplicial(_) => {
                unreachable!("the split path forces the supernodal factorisation")
            }
        }
    }

    /// The last `k` rows and columns of the real factor, dense: the
    /// Cholesky factor of the real part of the Schur complement on K.
    fn trailing_block(&self, l_val: &[f64], k: usize) -> Mat<f64> {
        let sym = self.supernodal();
        let k0 = sym.nrows() - k;
        let mut l_kk = Mat::<f64>::zeros(k, k);
        for_each_supernode(sym, l_val, |c0, w, pattern, block| {
            let rows = w + pattern.len();
            for j in k0.max(c0)..c0 + w {
                let col = &block[(j - c0) * rows..][..rows];
                // Rows of a column are ≥ the column, so all of them are in K.
                for i in j..c0 + w {
                    l_kk[(i - k0, j - k0)] = col[i - c0];
                }
                for (&r, &x) in pattern.iter().zip(&col[w..]) {
                    l_kk[(r as usize - k0, j - k0)] = x;
                }
            }
        });
        l_kk
    }

    /// Dense LLᴴ of S = L_KK L_KKᵀ + i·Im C_KK: the factor in the lower
    /// triangle (single thread, like the sparse factor).
    fn schur(
        &self,
        chart: &ChartMesh,
        val: &[c64],
        l_kk: &Mat<f64>,
    ) -> Result<Mat<c64>, FlattenError> {
        let k = l_kk.nrows();
        let n = chart.vertex_count();
        let k0 = n - k;
        let mut real = Mat::<f64>::zeros(k, k);
        matmul(
            real.as_mut(),
            Accum::Replace,
            l_kk.as_ref(),
            l_kk.transpose(),
            1.0,
            Par::Seq,
        );
        let mut s = Mat::<c64>::from_fn(k, k, |i, j| c64::new(real[(i, j)], 0.0));
        self.add_imaginary_part(chart, val, k0, &mut s)?;
        let params = Spec::<LltParams, c64>::default();
        let mut mem = scratch(cholesky_in_place_scratch::<c64>(k, Par::Seq, params), chart)?;
        cholesky_in_place(
            s.as_mut(),
            Default::default(),
            Par::Seq,
            MemStack::new(&mut mem),
            params,
        )
        .map_err(|e| {
            singular_error(
                chart,
                format!("Schur complement on the coupled vertices: {e:?}"),
            )
        })?;
        Ok(s)
    }

    /// Adds i·Im C_KK to `s` (K = permuted columns from `k0` on), and
    /// refuses values that are complex outside K.
    fn add_imaginary_part(
        &self,
        chart: &ChartMesh,
        val: &[c64],
        k0: usize,
        s: &mut Mat<c64>,
    ) -> Result<(), FlattenError> {
        let inv = self.inner.perm().expect("custom ordering").arrays().1;
        for col in 0..chart.vertex_count() {
            for slot in chart.col_range(col).skip(1) {
                let im = val[slot].im;
                if im.abs() <= IMAG_RESIDUE {
                    continue;
                }
                let row = chart.row_idx[slot] as usize;
                let (pr, pc) = (inv[row] as usize, inv[col] as usize);
                if pr < k0 || pc < k0 {
                    return Err(FlattenError::Solver {
                        faces: chart.faces.len(),
                        detail: format!(
                            "entry ({row}, {col}) is complex but was not complex when the chart was analysed"
                        ),
                    });
                }
                // C_{row,col} = re + i·im and C_{col,row} = re − i·im.
                s[(pr - k0, pc - k0)].im += im;
                s[(pc - k0, pr - k0)].im -= im;
            }
        }
        Ok(())
    }
}

/// faer's AMD order of the chart's pattern (the same permutation faer's
/// own `SymmetricOrdering::Amd` computes) and its flop count.
fn amd_order(
    chart: &ChartMesh,
    pattern: SymbolicSparseColMatRef<'_, u32>,
) -> Result<(Vec<u32>, Vec<u32>, amd::FlopCount), FlattenError> {
    let n = chart.vertex_count();
    let mut fwd = vec![0u32; n];
    let mut inv = vec![0u32; n];
    let mut mem = scratch(amd::order_scratch::<u32>(n, chart.row_idx.len()), chart)?;
    let flops = amd::order(
        &mut fwd,
        &mut inv,
        pattern,
        amd::Control::default(),
        MemStack::new(&mut mem),
    )
    .map_err(|e| solver_error(chart, e))?;
    Ok((fwd, inv, flops))
}

/// Whether the real–complex split beats the complex factor. With F =
/// `complex_mult_adds` (AMD's count for the complex factor), that factor
/// costs 4F real multiply-adds (one complex multiply-add is four real
/// ones); the real factor on the K-last order about 1.5F (bunny: Σc² 304 M
/// against 203 M); the dense part, L_KK L_KKᵀ and the complex LLᴴ of the
/// k×k Schur complement, about (1/3 + 4/3)·k³. So the split saves about
/// 2.5F − 1.7k³, and it is taken when k³ ≤ F.
fn split_pays(n: usize, k: usize, complex_mult_adds: f64) -> bool {
    n >= SPLIT_MIN_VERTICES && k <= SPLIT_MAX_COUPLED && (k as f64).powi(3) <= complex_mult_adds
}

fn singular_error(chart: &ChartMesh, detail: String) -> FlattenError {
    FlattenError::Singular {
        faces: chart.faces.len(),
        first_face: chart.faces[0],
        detail,
    }
}

fn solver_error(chart: &ChartMesh, e: impl std::fmt::Debug) -> FlattenError {
    FlattenError::Solver {
        faces: chart.faces.len(),
        detail: format!("{e:?}"),
    }
}

/// Vertices that touch an entry of C whose imaginary part is more than a
/// rounding residue ([`IMAG_RESIDUE`]).
fn coupled_vertices(chart: &ChartMesh, val: &[c64]) -> Vec<bool> {
    let mut coupled = vec![false; chart.vertex_count()];
    for col in 0..chart.vertex_count() {
        for slot in chart.col_range(col).skip(1) {
            if val[slot].im.abs() > IMAG_RESIDUE {
                coupled[col] = true;
                coupled[chart.row_idx[slot] as usize] = true;
            }
        }
    }
    coupled
}

/// Calls `f(first column, width, off-diagonal row pattern, values)` for
/// every supernode in order; the values are column-major, `width +
/// pattern.len()` rows.
fn for_each_supernode<T>(
    sym: &SymbolicSupernodalCholesky<u32>,
    l_val: &[T],
    mut f: impl FnMut(usize, usize, &[u32], &[T]),
) {
    let begin = sym.supernode_begin();
    let end = sym.supernode_end();
    let val_ptr = sym.col_ptr_for_val();
    for s in 0..sym.n_supernodes() {
        let (c0, c1) = (begin[s] as usize, end[s] as usize);
        let pattern = sym.supernode(s).pattern();
        let block = &l_val[val_ptr[s] as usize..val_ptr[s + 1] as usize];
        f(c0, c1 - c0, pattern, block);
    }
}

enum Numeric {
    Complex(Vec<c64>),
    Split {
        l_val: Vec<f64>,
        l_kk: Mat<f64>,
        /// Dense LLᴴ factor of the Schur complement (lower triangle).
        schur: Mat<c64>,
    },
}

/// The numeric factorisation of one pinned LSCM matrix.
pub struct LscmFactor<'a> {
    symbolic: &'a LscmSymbolic,
    numeric: Numeric,
}

impl LscmFactor<'_> {
    /// Solves C U = rhs (forward and back substitution).
    pub fn solve(&self, chart: &ChartMesh, rhs: Vec<c64>) -> Result<Vec<c64>, FlattenError> {
        let n = chart.vertex_count();
        let inner = &self.symbolic.inner;
        match &self.numeric {
            Numeric::Complex(l_val) => {
                let mut mem = scratch(inner.solve_in_place_scratch::<c64>(1, Par::Seq), chart)?;
                let llt = LltRef::new(inner, l_val);
                let mut x = rhs;
                llt.solve_in_place_with_conj(
                    Conj::No,
                    MatMut::from_column_major_slice_mut(&mut x, n, 1),
                    Par::Seq,
                    MemStack::new(&mut mem),
                );
                Ok(x)
            }
            Numeric::Split { l_val, l_kk, schur } => {
                let (fwd, _) = inner.perm().expect("custom ordering").arrays();
                let sym = self.symbolic.supernodal();
                let mut z: Vec<c64> = fwd.iter().map(|&v| rhs[v as usize]).collect();
                forward_sweep(sym, l_val, &mut z);
                let k0 = n - l_kk.nrows();
                schur_solve(l_kk, schur, &mut z[k0..]);
                backward_sweep(sym, l_val, &mut z);
                let mut x = rhs;
                for (&v, &zi) in fwd.iter().zip(&z) {
                    x[v as usize] = zi;
                }
                Ok(x)
            }
        }
    }
}

/// The numeric LLᵀ of a real matrix on an LSCM chart's pattern
/// ([`LscmSymbolic::factorize_real`]).
pub struct RealFactor<'a> {
    symbolic: &'a LscmSymbolic,
    l_val: Vec<f64>,
}

impl RealFactor<'_> {
    /// Solves A X = B in place for the `cols` columns of `b` (column-major,
    /// one column of `n` values each), by faer's sweeps on the factor.
    pub fn solve_in_place(
        &self,
        chart: &ChartMesh,
        b: &mut [f64],
        cols: usize,
    ) -> Result<(), FlattenError> {
        let n = chart.vertex_count();
        let inner = &self.symbolic.inner;
        let mut mem = scratch(inner.solve_in_place_scratch::<f64>(cols, Par::Seq), chart)?;
        LltRef::new(inner, &self.l_val).solve_in_place_with_conj(
            Conj::No,
            MatMut::from_column_major_slice_mut(b, n, cols),
            Par::Seq,
            MemStack::new(&mut mem),
        );
        Ok(())
    }
}

/// z ← L⁻¹ z for the real supernodal factor. Per supernode: the dense
/// triangular solve on its own columns, then the update of the rows below
/// accumulated in `tmp` and scattered once (not once per column).
///
/// A supernode whose entries of z are all zero when it is reached changes
/// nothing (the factor is finite), so it is skipped: the pinned right-hand
/// side is nonzero only next to the pins, and only their elimination-tree
/// paths to the root are ever nonzero.
fn forward_sweep(sym: &SymbolicSupernodalCholesky<u32>, l_val: &[f64], z: &mut [c64]) {
    let zero = c64::new(0.0, 0.0);
    let mut tmp = Vec::new();
    for_each_supernode(sym, l_val, |c0, w, pattern, block| {
        if z[c0..c0 + w].iter().all(|&zi| zi == zero) {
            return;
        }
        let rows = w + pattern.len();
        tmp.clear();
        tmp.resize(pattern.len(), c64::new(0.0, 0.0));
        for j in 0..w {
            let col = &block[j * rows..][..rows];
            let zj = z[c0 + j] / col[j];
            z[c0 + j] = zj;
            for (zi, &l) in z[c0 + j + 1..c0 + w].iter_mut().zip(&col[j + 1..w]) {
                *zi -= zj * l;
            }
            for (t, &l) in tmp.iter_mut().zip(&col[w..]) {
                *t += zj * l;
            }
        }
        for (&r, &t) in pattern.iter().zip(&tmp) {
            z[r as usize] -= t;
        }
    });
}

/// z ← L⁻ᵀ z for the real supernodal factor, supernodes in reverse: the
/// rows below a supernode are gathered once into `tmp`.
fn backward_sweep(sym: &SymbolicSupernodalCholesky<u32>, l_val: &[f64], z: &mut [c64]) {
    let begin = sym.supernode_begin();
    let end = sym.supernode_end();
    let val_ptr = sym.col_ptr_for_val();
    let mut tmp = Vec::new();
    for s in (0..sym.n_supernodes()).rev() {
        let (c0, w) = (begin[s] as usize, (end[s] - begin[s]) as usize);
        let pattern = sym.supernode(s).pattern();
        let block = &l_val[val_ptr[s] as usize..val_ptr[s + 1] as usize];
        let rows = w + pattern.len();
        tmp.clear();
        tmp.extend(pattern.iter().map(|&r| z[r as usize]));
        for j in (0..w).rev() {
            let col = &block[j * rows..][..rows];
            let mut acc = z[c0 + j];
            for (&zi, &l) in z[c0 + j + 1..c0 + w].iter().zip(&col[j + 1..w]) {
                acc -= zi * l;
            }
            for (&t, &l) in tmp.iter().zip(&col[w..]) {
                acc -= t * l;
            }
            z[c0 + j] = acc / col[j];
        }
    }
}

/// Between the sweeps: U_K = S⁻¹ L_KK z_K, then z_K ← L_KKᵀ U_K, so that
/// the backward sweep returns U_K on K and the interior that goes with it.
fn schur_solve(l_kk: &Mat<f64>, schur: &Mat<c64>, z_k: &mut [c64]) {
    let k = z_k.len();
    let mut g = Mat::<c64>::zeros(k, 1);
    for (j, &zj) in z_k.iter().enumerate() {
        let col = l_kk
            .col(j)
            .try_as_col_major()
            .expect("contiguous")
            .as_slice();
        for i in j..k {
            g[(i, 0)] += zj * col[i];
        }
    }
    solve_lower_triangular_in_place(schur.as_ref(), g.as_mut(), Par::Seq);
    solve_upper_triangular_in_place(schur.adjoint(), g.as_mut(), Par::Seq);
    for (j, zj) in z_k.iter_mut().enumerate() {
        let col = l_kk
            .col(j)
            .try_as_col_major()
            .expect("contiguous")
            .as_slice();
        *zj = (j..k).map(|i| g[(i, 0)] * col[i]).sum();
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
    use crate::flatten::test_meshes::{disk, holed_sphere};
    use robodraw_mesh::Mesh;
    use robodraw_mesh::mesh::cross;

    /// Pinned system of `chart` (pins: first and last boundary vertex) and
    /// its solution on `path`.
    fn solve_on(chart: &ChartMesh, path: SolvePath) -> (Option<usize>, Vec<c64>) {
        let val0 = assemble(chart, DEGENERATE_CLAMP);
        let symbolic = LscmSymbolic::analyse_with(chart, &val0, path).unwrap();
        let boundary = chart.boundary_vertices();
        let pins = [boundary[0], *boundary.last().unwrap()];
        let mut val = val0;
        let rhs = pin(
            chart,
            &mut val,
            pins,
            [c64::new(0.0, 0.0), c64::new(1.0, 0.0)],
        );
        let x = symbolic
            .factorize(chart, &val)
            .unwrap()
            .solve(chart, rhs)
            .unwrap();
        (symbolic.coupled_count(), x)
    }

    /// The real–complex split solves the same system as the complex
    /// factor, on a sphere with small holes and one face turned the wrong
    /// way (so coupled vertices also sit inside the chart).
    #[test]
    fn split_and_complex_paths_agree() {
        let mut mesh = holed_sphere(5);
        mesh.faces[100].swap(1, 2);
        let faces: Vec<u32> = (0..mesh.faces.len() as u32).collect();
        let chart = ChartMesh::new(&mesh, &faces);
        let (coupled, split) = solve_on(&chart, SolvePath::Split);
        let (none, complex) = solve_on(&chart, SolvePath::Complex);
        assert_eq!(none, None);
        let k = coupled.unwrap();
        let boundary = chart.boundary_vertices().len();
        // The boundary (pins included: K is read before pinning) and the
        // three corners of the turned face, which is away from the holes.
        assert_eq!(k, boundary + 3);
        let scale = complex.iter().map(|z| z.norm()).fold(0.0, f64::max);
        let diff = split
            .iter()
            .zip(&complex)
            .map(|(a, b)| (a - b).norm())
            .fold(0.0, f64::max);
        assert!(diff <= 1e-10 * scale, "max |Δ| = {diff:e}, |U| ≤ {scale:e}");
    }

    /// Values that are complex where the analysis saw real ones are refused
    /// on the split path, not silently dropped.
    #[test]
    fn split_refuses_values_it_was_not_analysed_for() {
        let mesh = holed_sphere(4);
        let faces: Vec<u32> = (0..mesh.faces.len() as u32).collect();
        let chart = ChartMesh::new(&mesh, &faces);
        let mut val = assemble(&chart, DEGENERATE_CLAMP);
        let symbolic = LscmSymbolic::analyse_with(&chart, &val, SolvePath::Split).unwrap();
        // Pinned, so that the real factor succeeds and the check is reached.
        let boundary = chart.boundary_vertices();
        let pins = [boundary[0], *boundary.last().unwrap()];
        pin(
            &chart,
            &mut val,
            pins,
            [c64::new(0.0, 0.0), c64::new(1.0, 0.0)],
        );
        let interior = (0..chart.row_idx.len())
            .find(|&s| chart.slot_faces[s] == 2)
            .unwrap();
        val[interior].im = 0.5;
        match symbolic.factorize(&chart, &val) {
            Err(FlattenError::Solver { detail, .. }) => {
                assert!(
                    detail.contains("not complex when the chart was analysed"),
                    "{detail}"
                )
            }
            other => panic!("expected a solver error, got {:?}", other.err()),
        }
    }

    /// Auto takes the split for a closed surface with small holes and the
    /// complex factor for a disk, whose boundary is too long.
    #[test]
    fn auto_splits_only_charts_with_a_short_boundary() {
        let sphere = holed_sphere(5);
        let faces: Vec<u32> = (0..sphere.faces.len() as u32).collect();
        let chart = ChartMesh::new(&sphere, &faces);
        assert!(chart.vertex_count() >= SPLIT_MIN_VERTICES);
        assert!(solve_on(&chart, SolvePath::Auto).0.is_some());
        let flat = disk(24, |_, _| 0.0);
        let faces: Vec<u32> = (0..flat.faces.len() as u32).collect();
        let chart = ChartMesh::new(&flat, &faces);
        assert!(chart.vertex_count() >= SPLIT_MIN_VERTICES);
        assert_eq!(solve_on(&chart, SolvePath::Auto).0, None);
    }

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
