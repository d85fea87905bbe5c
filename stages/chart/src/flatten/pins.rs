//! The two pinned vertices of LSCM (thesis 3.1: "the two vertices with
//! maximum distance from each other are chosen to be pre-fixed").
//!
//! We take the farthest pair among the chart's *boundary* vertices, not all
//! vertices: interior pins fold the chart (notes/mesh.md §1.8 — camelhead:
//! 1337 flipped triangles with bounding-box pins, 0 with boundary pins).
//! The pair is exact (all pairs) up to [`EXACT_LIMIT`] boundary vertices;
//! above that, a double sweep from the extremes along x, y and z gives an
//! approximate diameter (what xatlas does), which is within a few percent of
//! the true one and costs O(b).

/// Boundary vertex count up to which the farthest pair is found exactly
/// (O(b²): 8 M distance evaluations at the limit, a few milliseconds).
pub const EXACT_LIMIT: usize = 4096;

/// Farthest pair `(i, j)`, `i < j`, among `candidates` (local vertex
/// indices) by 3D distance, or `None` when fewer than two candidates are
/// apart. Ties go to the first pair in candidate order, so the choice is
/// reproducible.
pub fn farthest_pair(positions: &[[f64; 3]], candidates: &[u32]) -> Option<[u32; 2]> {
    if candidates.len() < 2 {
        return None;
    }
    let (a, b) = if candidates.len() <= EXACT_LIMIT {
        exact(positions, candidates)
    } else {
        double_sweep(positions, candidates)
    };
    let (a, b) = (a.min(b), a.max(b));
    (dist2(positions, a, b) > 0.0).then_some([a, b])
}

fn exact(positions: &[[f64; 3]], cand: &[u32]) -> (u32, u32) {
    let mut best = (-1.0, cand[0], cand[1]);
    for (i, &a) in cand.iter().enumerate() {
        let pa = positions[a as usize];
        for &b in &cand[i + 1..] {
            let d = d2(pa, positions[b as usize]);
            if d > best.0 {
                best = (d, a, b);
            }
        }
    }
    (best.1, best.2)
}

/// Approximate diameter: from each axis extreme, sweep to the farthest
/// candidate and back; keep the longest pair found.
fn double_sweep(positions: &[[f64; 3]], cand: &[u32]) -> (u32, u32) {
    let mut best = (-1.0, cand[0], cand[1]);
    for axis in 0..3 {
        for sign in [-1.0, 1.0] {
            let start = *cand
                .iter()
                .max_by(|&&a, &&b| {
                    (sign * positions[a as usize][axis])
                        .total_cmp(&(sign * positions[b as usize][axis]))
                        .then(b.cmp(&a))
                })
                .expect("non-empty");
            let far = farthest_from(positions, cand, start);
            let back = farthest_from(positions, cand, far);
            let d = dist2(positions, far, back);
            if d > best.0 {
                best = (d, far, back);
            }
        }
    }
    (best.1, best.2)
}

fn farthest_from(positions: &[[f64; 3]], cand: &[u32], from: u32) -> u32 {
    let p = positions[from as usize];
    let mut best = (-1.0, from);
    for &c in cand {
        let d = d2(p, positions[c as usize]);
        if d > best.0 {
            best = (d, c);
        }
    }
    best.1
}

fn dist2(positions: &[[f64; 3]], a: u32, b: u32) -> f64 {
    d2(positions[a as usize], positions[b as usize])
}

#[inline]
fn d2(a: [f64; 3], b: [f64; 3]) -> f64 {
    (a[0] - b[0]).powi(2) + (a[1] - b[1]).powi(2) + (a[2] - b[2]).powi(2)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn picks_the_diagonal_of_a_rectangle() {
        let p = [
            [0.0, 0.0, 0.0],
            [2.0, 0.0, 0.0],
            [2.0, 1.0, 0.0],
            [0.0, 1.0, 0.0],
            [1.0, 0.5, 0.0],
        ];
        assert_eq!(farthest_pair(&p, &[0, 1, 2, 3]), Some([0, 2]));
        // The interior centre is not a candidate, and ties go to the smaller pair.
        assert_eq!(farthest_pair(&p, &[3, 1, 4]), Some([1, 3]));
    }

    #[test]
    fn coincident_candidates_have_no_pair() {
        let p = [[1.0, 1.0, 1.0], [1.0, 1.0, 1.0]];
        assert_eq!(farthest_pair(&p, &[0, 1]), None);
        assert_eq!(farthest_pair(&p, &[0]), None);
    }

    #[test]
    fn double_sweep_finds_the_diameter_of_a_circle() {
        let n = EXACT_LIMIT + 100;
        let p: Vec<[f64; 3]> = (0..n)
            .map(|i| {
                let t = i as f64 / n as f64 * std::f64::consts::TAU;
                [2.0 * t.cos(), t.sin(), 0.0]
            })
            .collect();
        let cand: Vec<u32> = (0..n as u32).collect();
        let [a, b] = farthest_pair(&p, &cand).unwrap();
        assert!((dist2(&p, a, b).sqrt() - 4.0).abs() < 1e-6);
    }
}
