//! The object's surface for the pen: triangles in a uniform grid, and the
//! one query the pen needs — the first surface point along a short segment
//! of the pen axis.
//!
//! Design: a dense grid over the mesh's bounding box (cells of at least
//! 4 mm, at most 64 per side), triangles listed in every cell their
//! bounding box overlaps (compressed rows), and a 3D DDA (Amanatides & Woo
//! 1987) along the segment that stops as soon as the nearest hit lies before
//! the next cell. Only faces the segment enters from outside count (their
//! normal against the direction); an exit face first means the segment
//! starts inside the object.

use nalgebra::Vector3;

/// A hit along the segment.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Hit {
    /// Distance from the segment's start, m.
    pub t: f64,
    /// Outward unit normal of the face hit.
    pub normal: Vector3<f64>,
}

/// What a segment finds.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum Cast {
    /// Nothing within the segment.
    Miss,
    /// The first entry into the object.
    Enter(Hit),
    /// The segment starts inside the object (an exit face comes first).
    Inside,
}

/// Triangles in a grid.
#[derive(Clone, Debug)]
pub struct Surface {
    tris: Vec<[Vector3<f64>; 3]>,
    normals: Vec<Vector3<f64>>,
    origin: Vector3<f64>,
    cell: f64,
    dims: [usize; 3],
    start: Vec<u32>,
    items: Vec<u32>,
}

impl Surface {
    /// Builds the grid over `tris` (base frame, m; counter-clockwise seen
    /// from outside).
    pub fn new(tris: Vec<[Vector3<f64>; 3]>) -> Self {
        let (mut lo, mut hi) = (Vector3::repeat(f64::MAX), Vector3::repeat(f64::MIN));
        for t in &tris {
            for v in t {
                lo = lo.inf(v);
                hi = hi.sup(v);
            }
        }
        if tris.is_empty() {
            lo = Vector3::zeros();
            hi = Vector3::zeros();
        }
        let extent = (hi - lo).max();
        let cell = (extent / 64.0).max(0.004);
        let dims = [0, 1, 2].map(|k| (((hi[k] - lo[k]) / cell).floor() as usize + 1).max(1));
        let normals = tris
            .iter()
            .map(|t| {
                (t[1] - t[0])
                    .cross(&(t[2] - t[0]))
                    .try_normalize(0.0)
                    .unwrap_or_else(Vector3::zeros)
            })
            .collect();
        let mut s = Surface {
            tris,
            normals,
            origin: lo,
            cell,
            dims,
            start: Vec::new(),
            items: Vec::new(),
        };
        s.fill();
        s
    }

    fn cell_of(&self, p: &Vector3<f64>) -> [usize; 3] {
        [0, 1, 2].map(|k| {
            (((p[k] - self.origin[k]) / self.cell).floor().max(0.0) as usize).min(self.dims[k] - 1)
        })
    }

    fn index(&self, c: [usize; 3]) -> usize {
        (c[2] * self.dims[1] + c[1]) * self.dims[0] + c[0]
    }

    /// Two passes (count, then place) so the lists are compact and in
    /// triangle order.
    fn fill(&mut self) {
        let n = self.dims[0] * self.dims[1] * self.dims[2];
        let mut count = vec![0u32; n + 1];
        let ranges: Vec<([usize; 3], [usize; 3])> = self
            .tris
            .iter()
            .map(|t| {
                let lo = t[0].inf(&t[1]).inf(&t[2]);
                let hi = t[0].sup(&t[1]).sup(&t[2]);
                (self.cell_of(&lo), self.cell_of(&hi))
            })
            .collect();
        for (lo, hi) in &ranges {
            for_cells(*lo, *hi, |c| count[self.index(c) + 1] += 1);
        }
        for i in 0..n {
            count[i + 1] += count[i];
        }
        let mut fill = count.clone();
        let mut items = vec![0u32; count[n] as usize];
        for (ti, (lo, hi)) in ranges.iter().enumerate() {
            for_cells(*lo, *hi, |c| {
                let k = self.index(c);
                items[fill[k] as usize] = ti as u32;
                fill[k] += 1;
            });
        }
        self.start = count;
        self.items = items;
    }

    /// The first surface entry on the segment `from + dir·t`, `0 ≤ t ≤ len`
    /// (`dir` unit).
    pub fn cast(&self, from: &Vector3<f64>, dir: &Vector3<f64>, len: f64) -> Cast {
        if self.tris.is_empty() {
            return Cast::Miss;
        }
        // clip the segment to the grid's box, so that the walk starts inside it
        let (mut t0, mut t1) = (0.0f64, len);
        for k in 0..3 {
            let lo = self.origin[k];
            let hi = lo + self.dims[k] as f64 * self.cell;
            if dir[k].abs() < 1e-15 {
                if from[k] < lo || from[k] > hi {
                    return Cast::Miss;
                }
            } else {
                let (a, b) = ((lo - from[k]) / dir[k], (hi - from[k]) / dir[k]);
                t0 = t0.max(a.min(b));
                t1 = t1.min(a.max(b));
            }
        }
        if t0 > t1 {
            return Cast::Miss;
        }
        let entry = from + dir * t0;
        let mut best: Option<(f64, bool, usize)> = None;
        let mut cell = self.cell_of(&entry);
        let step = [0, 1, 2].map(|k| if dir[k] >= 0.0 { 1i64 } else { -1 });
        let mut t_max = [0.0f64; 3];
        let mut t_delta = [f64::INFINITY; 3];
        for k in 0..3 {
            if dir[k].abs() > 1e-15 {
                let edge = self.origin[k]
                    + (cell[k] as f64 + if step[k] > 0 { 1.0 } else { 0.0 }) * self.cell;
                t_max[k] = ((edge - from[k]) / dir[k]).max(t0);
                t_delta[k] = self.cell / dir[k].abs();
            } else {
                t_max[k] = f64::INFINITY;
            }
        }
        loop {
            let k = self.index(cell);
            for &ti in &self.items[self.start[k] as usize..self.start[k + 1] as usize] {
                let ti = ti as usize;
                if let Some(t) = intersect(&self.tris[ti], from, dir)
                    && t <= len
                    && best.is_none_or(|b| t < b.0)
                {
                    best = Some((t, self.normals[ti].dot(dir) < 0.0, ti));
                }
            }
            let axis = if t_max[0] <= t_max[1] && t_max[0] <= t_max[2] {
                0
            } else if t_max[1] <= t_max[2] {
                1
            } else {
                2
            };
            let next = t_max[axis];
            if next > len || best.is_some_and(|b| b.0 <= next) {
                break;
            }
            let c = cell[axis] as i64 + step[axis];
            if c < 0 || c >= self.dims[axis] as i64 {
                break;
            }
            cell[axis] = c as usize;
            t_max[axis] += t_delta[axis];
        }
        match best {
            None => Cast::Miss,
            Some((t, true, ti)) => Cast::Enter(Hit {
                t,
                normal: self.normals[ti],
            }),
            Some((_, false, _)) => Cast::Inside,
        }
    }
}

fn for_cells(lo: [usize; 3], hi: [usize; 3], mut f: impl FnMut([usize; 3])) {
    for z in lo[2]..=hi[2] {
        for y in lo[1]..=hi[1] {
            for x in lo[0]..=hi[0] {
                f([x, y, z]);
            }
        }
    }
}

/// Möller–Trumbore: the ray parameter of the hit, both sides counted.
#[inline]
fn intersect(t: &[Vector3<f64>; 3], o: &Vector3<f64>, d: &Vector3<f64>) -> Option<f64> {
    let e1 = t[1] - t[0];
    let e2 = t[2] - t[0];
    let p = d.cross(&e2);
    let det = e1.dot(&p);
    if det.abs() < 1e-18 {
        return None;
    }
    let inv = 1.0 / det;
    let s = o - t[0];
    let u = s.dot(&p) * inv;
    if !(0.0..=1.0).contains(&u) {
        return None;
    }
    let qv = s.cross(&e1);
    let v = d.dot(&qv) * inv;
    if v < 0.0 || u + v > 1.0 {
        return None;
    }
    let tt = e2.dot(&qv) * inv;
    (tt >= 0.0).then_some(tt)
}

#[cfg(test)]
mod tests {
    use super::*;

    /// A closed unit cube (m) from 12 triangles, outward.
    fn cube(size: f64) -> Vec<[Vector3<f64>; 3]> {
        let v = |x: f64, y: f64, z: f64| Vector3::new(x, y, z) * size;
        let c = [
            v(0., 0., 0.),
            v(1., 0., 0.),
            v(1., 1., 0.),
            v(0., 1., 0.),
            v(0., 0., 1.),
            v(1., 0., 1.),
            v(1., 1., 1.),
            v(0., 1., 1.),
        ];
        let quads = [
            [0, 3, 2, 1],
            [4, 5, 6, 7],
            [0, 1, 5, 4],
            [2, 3, 7, 6],
            [1, 2, 6, 5],
            [0, 4, 7, 3],
        ];
        quads
            .iter()
            .flat_map(|q| [[c[q[0]], c[q[1]], c[q[2]]], [c[q[0]], c[q[2]], c[q[3]]]])
            .collect()
    }

    #[test]
    fn finds_the_entry_the_exit_and_misses() {
        let s = Surface::new(cube(0.1));
        let down = Vector3::new(0.0, 0.0, -1.0);
        let from = Vector3::new(0.03, 0.07, 0.12);
        match s.cast(&from, &down, 0.05) {
            Cast::Enter(h) => {
                assert!((h.t - 0.02).abs() < 1e-12);
                assert!((h.normal - Vector3::z()).norm() < 1e-12);
            }
            c => panic!("{c:?}"),
        }
        assert_eq!(s.cast(&from, &down, 0.01), Cast::Miss);
        let inside = Vector3::new(0.05, 0.05, 0.05);
        assert_eq!(s.cast(&inside, &down, 0.2), Cast::Inside);
        let beside = Vector3::new(0.15, 0.05, 0.12);
        assert_eq!(s.cast(&beside, &down, 0.2), Cast::Miss);
    }

    /// The grid walk finds the same first hit as testing every triangle.
    #[test]
    fn grid_walk_equals_brute_force() {
        let s = Surface::new(cube(0.3));
        let mut r = crate::sim::rng::Rng::new(11);
        for _ in 0..2000 {
            let from =
                Vector3::new(r.uniform(), r.uniform(), r.uniform()) * 0.5 - Vector3::repeat(0.1);
            let dir = Vector3::new(r.normal(), r.normal(), r.normal()).normalize();
            let brute = s
                .tris
                .iter()
                .filter_map(|t| intersect(t, &from, &dir))
                .filter(|&t| t <= 0.2)
                .fold(f64::INFINITY, f64::min);
            let got = match s.cast(&from, &dir, 0.2) {
                Cast::Enter(h) => h.t,
                Cast::Inside => {
                    assert!(brute.is_finite());
                    brute
                }
                Cast::Miss => f64::INFINITY,
            };
            assert!(
                got == brute || (got - brute).abs() < 1e-12,
                "{got} vs {brute}"
            );
        }
    }
}
