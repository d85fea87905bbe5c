//! The nearest face of a mesh to a point, exactly, from a flat uniform grid
//! of face bounding boxes: what [`crate::clearance`] answers its queries
//! with.
//!
//! Design: the grid is built in O(F) without sorting: one pass takes each
//! face's box (and keeps the face if the box meets the grid's *reach*), a
//! counting pass and a prefix sum size the cells, a filling pass lists in
//! each cell, in increasing face index, the faces whose box overlaps it. A
//! query walks rings of cells outward from the point's cell (each ring the
//! cells at Chebyshev index distance `k`), skips cells and faces whose box
//! is farther than the best face so far, and stops when everything it has
//! not looked at is provably farther than that face.
//!
//! **What a query answers.** For a point `x` and a face `g`, let `π_g(x)`
//! be parry's projection of `x` onto the triangle `g`
//! (`Triangle::project_local_point_and_get_location`, the function parry's
//! own `TriMesh` query uses) and `c_g = |π_g(x) − x|` its cost. `g` is a
//! *candidate* if `c_g` is finite and `π_g(x)` lies within `δ(x)` of `g`'s
//! box in every coordinate, where `δ(x) = 10⁻⁹ (1 + s + |x|∞)` and `s` is the largest
//! coordinate magnitude of the mesh (parry's projection is a convex
//! combination of the corners up to rounding, ~10⁻¹⁶ of `s + |x|∞`, so only
//! a projection spoilt by cancellation on a needle of a face fails this).
//! The answer is the candidate with the smallest `(c_g, g)`: the smallest
//! cost, and of equal costs the lowest face index. It depends on `x` and the
//! whole mesh only.
//!
//! **Why the grid finds it.** Write `β_g` for the distance from `x` to
//! `g`'s box. A candidate has `c_g ≥ β_g − 2δ` (its projection is within
//! `√3 δ` of the box, and rounding is far below `δ`). So a face with
//! `β_g > best + 2δ`, where `best` is the smallest cost seen so far, cannot
//! be the answer nor tie with it, and is skipped; a cell farther than
//! `best + 3δ` holds only such faces or faces also listed in a nearer
//! cell. The cell index `⌊(t − o) / h⌋` (clamped) is computed with monotone
//! floating-point operations, so the cells a face is listed in include the
//! cell of every point of its box. After ring `k`, a face listed in none of
//! the searched cells (the block within index distance `k`) has its box
//! outside the block, so `β_g ≥ U_k`, the distance from `x` to the block's
//! nearest side that is not on the grid's edge (beyond the grid's edges
//! there is no face inside the reach: the grid spans the union of the held
//! faces' boxes, cut to the reach). Once `best + 3δ < U_k`, such a face has
//! `c_g > best`; with the skipping rules, every face that could be the
//! answer or tie with it has been looked at, and as `(c_g, g)` is a total
//! order, the best face seen is the answer, whatever the visiting order.
//!
//! **Reach.** A grid may hold only the faces whose box meets a box `R`
//! (the reach): then the faces it lacks lie outside `R`, at least
//! `d_R(x)` (the distance from `x` to the outside of `R`; 0 if `x` is
//! outside) from `x`, and the query answers only when `best + 3δ < d_R(x)`
//! as well; otherwise it says `Beyond` and the caller asks a grid
//! of the whole mesh. Since the answer is defined by the whole mesh, a grid
//! with a reach gives the same answer as one without, or none.

use parry3d_f64::math::Vector;
use parry3d_f64::query::PointQueryWithLocation;
use parry3d_f64::shape::{Triangle, TrianglePointLocation};
use robodraw_mesh::Mesh;

use crate::PathError;

/// An axis-aligned box `lo ≤ p ≤ hi`.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Aabb {
    /// Lower corner.
    pub lo: [f64; 3],
    /// Upper corner.
    pub hi: [f64; 3],
}

impl Aabb {
    /// The box of a triangle.
    pub(crate) fn of(t: &[[f64; 3]; 3]) -> Self {
        let lo = std::array::from_fn(|k| t[0][k].min(t[1][k]).min(t[2][k]));
        let hi = std::array::from_fn(|k| t[0][k].max(t[1][k]).max(t[2][k]));
        Self { lo, hi }
    }

    /// The box of `points` grown by `margin` on every side; `None` without
    /// points.
    pub fn around(points: impl IntoIterator<Item = [f64; 3]>, margin: f64) -> Option<Self> {
        let mut it = points.into_iter();
        let first = it.next()?;
        let (mut lo, mut hi) = (first, first);
        for p in it {
            for k in 0..3 {
                lo[k] = lo[k].min(p[k]);
                hi[k] = hi[k].max(p[k]);
            }
        }
        Some(Self {
            lo: lo.map(|c| c - margin),
            hi: hi.map(|c| c + margin),
        })
    }

    /// Whether the two (closed) boxes share a point.
    fn meets(&self, o: &Aabb) -> bool {
        (0..3).all(|k| self.lo[k] <= o.hi[k] && self.hi[k] >= o.lo[k])
    }

    /// Whether `p` lies in the (closed) box.
    pub fn contains(&self, p: [f64; 3]) -> bool {
        (0..3).all(|k| self.lo[k] <= p[k] && p[k] <= self.hi[k])
    }

    /// The smallest box holding both.
    fn union(&self, o: &Aabb) -> Self {
        Self {
            lo: std::array::from_fn(|k| self.lo[k].min(o.lo[k])),
            hi: std::array::from_fn(|k| self.hi[k].max(o.hi[k])),
        }
    }

    /// The common part (may be empty: `lo > hi` somewhere).
    fn intersection(&self, o: &Aabb) -> Self {
        Self {
            lo: std::array::from_fn(|k| self.lo[k].max(o.lo[k])),
            hi: std::array::from_fn(|k| self.hi[k].min(o.hi[k])),
        }
    }

    /// Squared distance from `p` to the box (0 inside).
    fn distance_squared(&self, p: [f64; 3]) -> f64 {
        (0..3)
            .map(|k| {
                let d = (self.lo[k] - p[k]).max(p[k] - self.hi[k]).max(0.0);
                d * d
            })
            .sum()
    }

    /// Distance from `p` (inside) to the outside of the box; 0 or less if
    /// `p` is not inside.
    fn depth(&self, p: [f64; 3]) -> f64 {
        (0..3)
            .map(|k| (p[k] - self.lo[k]).min(self.hi[k] - p[k]))
            .fold(f64::INFINITY, f64::min)
    }
}

/// A face's projection as parry computes it.
#[derive(Clone, Copy, Debug)]
pub(crate) struct Projection {
    /// Face index in the mesh.
    pub face: u32,
    /// The closest point of the face.
    pub point: Vector,
    /// Which feature of the face it lies on.
    pub location: TrianglePointLocation,
    /// `|point − x|`.
    pub cost: f64,
}

/// What a grid says about a point.
#[derive(Clone, Copy, Debug)]
pub(crate) enum Lookup {
    /// The answer (see the module documentation).
    Nearest(Projection),
    /// The mesh has no candidate face for this point.
    NoCandidate,
    /// The answer may be a face this grid does not hold.
    Beyond,
}

/// Slack `δ(x)` of the module documentation.
pub(crate) fn slack(scale: f64, x: [f64; 3]) -> f64 {
    let xmax = x.iter().fold(0.0f64, |m, c| m.max(c.abs()));
    1e-9 * (1.0 + scale + xmax)
}

/// The corners of face `f` as parry's triangle; `BadFace` for an index out
/// of range.
pub(crate) fn triangle(mesh: &Mesh, f: usize) -> Result<[[f64; 3]; 3], PathError> {
    let face = mesh.faces[f];
    let mut t = [[0.0; 3]; 3];
    for (k, &v) in face.iter().enumerate() {
        t[k] = *mesh.positions.get(v as usize).ok_or(PathError::BadFace {
            face: f,
            vertex: v,
            vertices: mesh.positions.len(),
        })?;
    }
    Ok(t)
}

/// parry's triangle from corners.
pub(crate) fn parry_triangle(t: &[[f64; 3]; 3]) -> Triangle {
    let v = |p: [f64; 3]| Vector::new(p[0], p[1], p[2]);
    Triangle::new(v(t[0]), v(t[1]), v(t[2]))
}

/// Projects `x` onto face `f` and says whether the face is a candidate.
pub(crate) fn project(
    mesh: &Mesh,
    f: u32,
    bx: &Aabb,
    x: [f64; 3],
    slack: f64,
) -> Option<Projection> {
    let t = mesh.corners(f as usize);
    let q = Vector::new(x[0], x[1], x[2]);
    let (proj, location) = parry_triangle(&t).project_local_point_and_get_location(q, false);
    let cost = (proj.point - q).length();
    let p = [proj.point.x, proj.point.y, proj.point.z];
    let near_box = (0..3).all(|k| p[k] >= bx.lo[k] - slack && p[k] <= bx.hi[k] + slack);
    (cost.is_finite() && near_box).then_some(Projection {
        face: f,
        point: proj.point,
        location,
        cost,
    })
}

/// Whether `a` is a better answer than `b`: smaller cost, or equal cost
/// and a lower face index.
pub(crate) fn better(a: &Projection, b: Option<&Projection>) -> bool {
    b.is_none_or(|b| a.cost < b.cost || (a.cost == b.cost && a.face < b.face))
}

/// A flat uniform grid of face boxes (see the module documentation).
pub(crate) struct FaceGrid {
    /// Faces whose box meets this are held; `None`: all faces.
    reach: Option<Aabb>,
    /// Lower corner of cell `(0, 0, 0)`.
    origin: [f64; 3],
    /// Cell side, m.
    cell: f64,
    /// Cells along each axis.
    dims: [usize; 3],
    /// `entries[start[c]..start[c + 1]]` lists the faces overlapping cell
    /// `c` as indices into `faces`, increasing.
    start: Vec<u32>,
    entries: Vec<u32>,
    /// The held faces' mesh indices, increasing, and their boxes.
    faces: Vec<u32>,
    boxes: Vec<Aabb>,
}

/// Cells per held face (at least [`MIN_CELLS`]): cells a few times the
/// size of a face, so a face overlaps a handful of cells and a cell holds
/// a handful of faces.
const CELLS_PER_FACE: usize = 2;
const MIN_CELLS: usize = 64;

impl FaceGrid {
    /// Builds the grid over the faces whose box meets `reach` (all faces
    /// if `None`). A reach that every face meets is the same as `None`.
    pub fn new(mesh: &Mesh, reach: Option<Aabb>) -> Result<Self, PathError> {
        let mut faces = Vec::with_capacity(mesh.faces.len());
        let mut boxes = Vec::with_capacity(mesh.faces.len());
        for f in 0..mesh.faces.len() {
            let bx = Aabb::of(&triangle(mesh, f)?);
            if reach.is_none_or(|r| bx.meets(&r)) {
                faces.push(f as u32);
                boxes.push(bx);
            }
        }
        let reach = reach.filter(|_| faces.len() < mesh.faces.len());
        let Some(domain) = boxes.iter().copied().reduce(|a, b| a.union(&b)) else {
            return Ok(Self::empty(reach));
        };
        // Faces' material inside the reach lies in the domain: a face box
        // sticking out of the reach needs no cells outside it.
        let domain = reach.map_or(domain, |r| domain.intersection(&r));
        let mut grid = Self {
            reach,
            origin: domain.lo,
            cell: 1.0,
            dims: [1; 3],
            start: Vec::new(),
            entries: Vec::new(),
            faces,
            boxes,
        };
        grid.size_cells(&domain);
        grid.fill();
        Ok(grid)
    }

    fn empty(reach: Option<Aabb>) -> Self {
        Self {
            reach,
            origin: [0.0; 3],
            cell: 1.0,
            dims: [1; 3],
            start: vec![0, 0],
            entries: Vec::new(),
            faces: Vec::new(),
            boxes: Vec::new(),
        }
    }

    /// Picks the cell side so the grid has about `CELLS_PER_FACE` cells
    /// per face, also when the domain is flat or a line.
    fn size_cells(&mut self, domain: &Aabb) {
        let budget = (CELLS_PER_FACE * self.faces.len()).max(MIN_CELLS) as f64;
        let mut e: [f64; 3] = std::array::from_fn(|k| (domain.hi[k] - domain.lo[k]).max(0.0));
        e.sort_by(f64::total_cmp);
        let side = [
            (e[0] * e[1] * e[2] / budget).cbrt(),
            (e[1] * e[2] / budget).sqrt(),
            e[2] / budget,
        ]
        .into_iter()
        .fold(0.0, f64::max);
        self.cell = if side > 0.0 && side.is_finite() {
            side
        } else {
            1.0
        };
        self.dims = std::array::from_fn(|k| {
            let n = ((domain.hi[k] - domain.lo[k]).max(0.0) / self.cell).floor();
            (n as usize).saturating_add(1)
        });
    }

    /// Cell index of coordinate `t` along axis `k`, clamped to the grid
    /// (monotone in `t`).
    fn index(&self, k: usize, t: f64) -> usize {
        let i = (t - self.origin[k]) / self.cell;
        // For i ≥ 0 the cast truncates, which is the floor; below 0 the
        // index clamps to 0 anyway (and a NaN casts to 0).
        if i <= 0.0 {
            0
        } else {
            (i as usize).min(self.dims[k] - 1)
        }
    }

    fn range(&self, bx: &Aabb) -> [[usize; 2]; 3] {
        std::array::from_fn(|k| [self.index(k, bx.lo[k]), self.index(k, bx.hi[k])])
    }

    fn cell_id(&self, i: usize, j: usize, l: usize) -> usize {
        (l * self.dims[1] + j) * self.dims[0] + i
    }

    /// Counting sort of the faces into the cells.
    fn fill(&mut self) {
        let cells = self.dims.iter().product::<usize>();
        let mut count = vec![0u32; cells + 1];
        let ranges: Vec<_> = self.boxes.iter().map(|b| self.range(b)).collect();
        for r in &ranges {
            self.for_cells(r, |c| count[c + 1] += 1);
        }
        for c in 0..cells {
            count[c + 1] += count[c];
        }
        let mut cursor = count.clone();
        let mut entries = vec![0u32; count[cells] as usize];
        for (local, r) in ranges.iter().enumerate() {
            self.for_cells(r, |c| {
                entries[cursor[c] as usize] = local as u32;
                cursor[c] += 1;
            });
        }
        self.start = count;
        self.entries = entries;
    }

    fn for_cells(&self, r: &[[usize; 2]; 3], mut f: impl FnMut(usize)) {
        for l in r[2][0]..=r[2][1] {
            for j in r[1][0]..=r[1][1] {
                for i in r[0][0]..=r[0][1] {
                    f(self.cell_id(i, j, l));
                }
            }
        }
    }

    /// Whether all faces around a vertex at `p` are listed in the cell of
    /// `p` (see [`FaceGrid::faces_at`]).
    pub fn covers(&self, p: [f64; 3]) -> bool {
        self.reach.is_none_or(|r| r.contains(p))
    }

    /// The held faces (mesh indices, increasing) listed in the cell of `p`.
    /// If [`FaceGrid::covers`]`(p)`, these include every face with a corner
    /// at `p`: its box contains `p`, so it meets the reach and is listed in
    /// the (clamped) cell of each point of its box.
    pub fn faces_at(&self, p: [f64; 3]) -> impl Iterator<Item = u32> + '_ {
        let c = self.cell_id(
            self.index(0, p[0]),
            self.index(1, p[1]),
            self.index(2, p[2]),
        );
        let (a, b) = (self.start[c] as usize, self.start[c + 1] as usize);
        self.entries[a..b]
            .iter()
            .map(|&local| self.faces[local as usize])
    }

    /// The answer for `x` (finite), or `Beyond` (module documentation).
    pub fn nearest(&self, mesh: &Mesh, x: [f64; 3], slack: f64) -> Lookup {
        let reach_depth = self.reach.map_or(f64::INFINITY, |r| r.depth(x));
        if reach_depth <= 0.0 {
            return Lookup::Beyond;
        }
        let centre: [isize; 3] = std::array::from_fn(|k| self.index(k, x[k]) as isize);
        let mut best: Option<Projection> = None;
        for k in 0.. {
            self.ring(mesh, x, slack, centre, k, &mut best);
            let searched = self.searched_depth(x, centre, k);
            let limit = best.map_or(f64::INFINITY, |b| b.cost + 3.0 * slack);
            if limit < searched.min(reach_depth) {
                return Lookup::Nearest(best.expect("a finite limit comes from a face"));
            }
            if searched >= reach_depth {
                // Everything the grid holds that could matter is seen, and
                // the faces it lacks may be nearer than `best`.
                return match (self.reach, best) {
                    (None, Some(b)) => Lookup::Nearest(b),
                    (None, None) => Lookup::NoCandidate,
                    (Some(_), _) => Lookup::Beyond,
                };
            }
        }
        unreachable!("the ring loop returns once it covers the grid")
    }

    /// Distance from `x` to the nearest side of the block of cells within
    /// Chebyshev distance `k` of `centre` that has unsearched cells beyond
    /// it (∞ once the block covers the grid).
    fn searched_depth(&self, x: [f64; 3], centre: [isize; 3], k: isize) -> f64 {
        let mut depth = f64::INFINITY;
        for a in 0..3 {
            let (lo, hi) = (centre[a] - k, centre[a] + k);
            if lo > 0 {
                depth = depth.min(x[a] - (self.origin[a] + lo as f64 * self.cell));
            }
            if hi < self.dims[a] as isize - 1 {
                depth = depth.min(self.origin[a] + (hi + 1) as f64 * self.cell - x[a]);
            }
        }
        depth
    }

    /// Visits the cells at Chebyshev index distance exactly `k` from
    /// `centre`, updating `best`.
    fn ring(
        &self,
        mesh: &Mesh,
        x: [f64; 3],
        slack: f64,
        centre: [isize; 3],
        k: isize,
        best: &mut Option<Projection>,
    ) {
        let span = |a: usize| {
            let lo = (centre[a] - k).max(0);
            let hi = (centre[a] + k).min(self.dims[a] as isize - 1);
            (lo, hi)
        };
        let inner = |a: usize, i: isize| i > centre[a] - k && i < centre[a] + k;
        let ((i0, i1), (j0, j1), (l0, l1)) = (span(0), span(1), span(2));
        for l in l0..=l1 {
            for j in j0..=j1 {
                if inner(1, j) && inner(2, l) {
                    for i in [centre[0] - k, centre[0] + k] {
                        if (i0..=i1).contains(&i) {
                            self.visit(mesh, x, slack, [i, j, l], best);
                        }
                    }
                } else {
                    for i in i0..=i1 {
                        self.visit(mesh, x, slack, [i, j, l], best);
                    }
                }
            }
        }
    }

    /// Looks at the faces of one cell unless the cell is too far.
    fn visit(
        &self,
        mesh: &Mesh,
        x: [f64; 3],
        slack: f64,
        cell: [isize; 3],
        best: &mut Option<Projection>,
    ) {
        let c = cell.map(|i| i as usize);
        if let Some(b) = best {
            let lo: [f64; 3] = std::array::from_fn(|k| self.origin[k] + c[k] as f64 * self.cell);
            let hi: [f64; 3] =
                std::array::from_fn(|k| self.origin[k] + (c[k] + 1) as f64 * self.cell);
            let limit = b.cost + 3.0 * slack;
            if (Aabb { lo, hi }).distance_squared(x) > limit * limit {
                return;
            }
        }
        let id = self.cell_id(c[0], c[1], c[2]);
        for &local in &self.entries[self.start[id] as usize..self.start[id + 1] as usize] {
            let bx = &self.boxes[local as usize];
            if let Some(b) = best {
                let limit = b.cost + 2.0 * slack;
                if bx.distance_squared(x) > limit * limit {
                    continue;
                }
            }
            let f = self.faces[local as usize];
            if let Some(p) = project(mesh, f, bx, x, slack)
                && better(&p, best.as_ref())
            {
                *best = Some(p);
            }
        }
    }
}
