//! Stroke order: as given, or shortest travel the way pen-plotter tools do it
//! (vpype `linesort`, saxi `reorder`): greedy nearest neighbour with stroke
//! reversal, then 2-opt moves that reverse a run of strokes.
//!
//! The cost is the straight distance from one stroke's end to the next
//! stroke's start (object frame). The lift and descent along the normals are
//! the same for every order, so they do not enter. The path is open at both
//! ends: the robot reaches the first stroke by a joint-space move (5.2.1),
//! whose length this stage cannot know.

use crate::geom::dist;

/// One stroke in drawing order.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct Oriented {
    /// Index of the stroke in the input.
    pub stroke: usize,
    /// Drawn from its last point to its first.
    pub reversed: bool,
}

/// Upper bound on the 2-opt work (pair evaluations): keeps very large
/// patterns bounded in time; the greedy order is kept beyond it.
const TWO_OPT_BUDGET: usize = 50_000_000;

/// Entry and exit point of stroke `o` given the `(first, last)` points of
/// every stroke.
fn ends(o: Oriented, endpoints: &[([f64; 3], [f64; 3])]) -> ([f64; 3], [f64; 3]) {
    let (a, b) = endpoints[o.stroke];
    if o.reversed { (b, a) } else { (a, b) }
}

/// Total travel between consecutive strokes of `order`.
pub fn travel(order: &[Oriented], endpoints: &[([f64; 3], [f64; 3])]) -> f64 {
    order
        .windows(2)
        .map(|w| dist(ends(w[0], endpoints).1, ends(w[1], endpoints).0))
        .sum()
}

/// The given order, every stroke forward.
pub fn given(count: usize) -> Vec<Oriented> {
    (0..count)
        .map(|stroke| Oriented {
            stroke,
            reversed: false,
        })
        .collect()
}

/// Greedy nearest neighbour from stroke 0 (forward), each next stroke the
/// one whose nearer end is closest to the current exit, ties broken by the
/// lower index so the result is deterministic; then 2-opt.
pub fn shortest(endpoints: &[([f64; 3], [f64; 3])]) -> Vec<Oriented> {
    let mut order = greedy(endpoints);
    two_opt(&mut order, endpoints);
    order
}

fn greedy(endpoints: &[([f64; 3], [f64; 3])]) -> Vec<Oriented> {
    let n = endpoints.len();
    if n == 0 {
        return Vec::new();
    }
    let mut used = vec![false; n];
    let mut order = Vec::with_capacity(n);
    used[0] = true;
    order.push(Oriented {
        stroke: 0,
        reversed: false,
    });
    let mut at = endpoints[0].1;
    for _ in 1..n {
        let mut best: Option<(f64, Oriented)> = None;
        for (i, &(a, b)) in endpoints.iter().enumerate() {
            if used[i] {
                continue;
            }
            for (d, reversed) in [(dist(at, a), false), (dist(at, b), true)] {
                if best.is_none_or(|(bd, _)| d < bd) {
                    best = Some((
                        d,
                        Oriented {
                            stroke: i,
                            reversed,
                        },
                    ));
                }
            }
        }
        let (_, next) = best.expect("an unused stroke remains");
        used[next.stroke] = true;
        at = ends(next, endpoints).1;
        order.push(next);
    }
    order
}

/// 2-opt on an open path of reversible strokes: reversing the run `i..=j`
/// also reverses each stroke in it, so only the two joins around the run
/// change. Repeats passes until no move shortens the travel.
fn two_opt(order: &mut [Oriented], endpoints: &[([f64; 3], [f64; 3])]) {
    let n = order.len();
    if n < 2 {
        return;
    }
    let passes = (TWO_OPT_BUDGET / (n * n)).clamp(1, 250);
    for _ in 0..passes {
        let mut improved = false;
        for i in 0..n {
            for j in i..n {
                if gain(order, endpoints, i, j) > 1e-12 {
                    order[i..=j].reverse();
                    for o in &mut order[i..=j] {
                        o.reversed = !o.reversed;
                    }
                    improved = true;
                }
            }
        }
        if !improved {
            break;
        }
    }
}

/// Travel saved by reversing `order[i..=j]`.
fn gain(order: &[Oriented], endpoints: &[([f64; 3], [f64; 3])], i: usize, j: usize) -> f64 {
    let (first_in, _) = ends(order[i], endpoints);
    let (_, last_out) = ends(order[j], endpoints);
    let mut old = 0.0;
    let mut new = 0.0;
    if i > 0 {
        let before = ends(order[i - 1], endpoints).1;
        old += dist(before, first_in);
        new += dist(before, last_out);
    }
    if j + 1 < order.len() {
        let after = ends(order[j + 1], endpoints).0;
        old += dist(last_out, after);
        new += dist(first_in, after);
    }
    old - new
}

#[cfg(test)]
mod tests {
    use super::*;
    use proptest::prelude::*;

    fn seg(x0: f64, x1: f64, y: f64) -> ([f64; 3], [f64; 3]) {
        ([x0, y, 0.0], [x1, y, 0.0])
    }

    #[test]
    fn hatching_is_drawn_back_and_forth() {
        // Five parallel lines all drawn left to right, given in a shuffled order.
        let lines: Vec<_> = [0.0, 3.0, 1.0, 4.0, 2.0]
            .iter()
            .map(|&y| seg(0.0, 10.0, y))
            .collect();
        let given_travel = travel(&given(lines.len()), &lines);
        let order = shortest(&lines);
        let best = travel(&order, &lines);
        // Boustrophedon: four hops of length 1.
        assert!(
            (best - 4.0).abs() < 1e-9,
            "travel {best} (given {given_travel})"
        );
        let mut seen: Vec<usize> = order.iter().map(|o| o.stroke).collect();
        seen.sort_unstable();
        assert_eq!(seen, vec![0, 1, 2, 3, 4]);
    }

    proptest! {
        #[test]
        fn shortest_is_a_permutation_and_never_worse_than_greedy(
            pts in prop::collection::vec((-1.0f64..1.0, -1.0f64..1.0, -1.0f64..1.0, -1.0f64..1.0), 1..25)
        ) {
            let e: Vec<_> = pts.iter().map(|&(a, b, c, d)| ([a, b, 0.0], [c, d, 0.0])).collect();
            let g = greedy(&e);
            let s = shortest(&e);
            let mut idx: Vec<usize> = s.iter().map(|o| o.stroke).collect();
            idx.sort_unstable();
            prop_assert_eq!(idx, (0..e.len()).collect::<Vec<_>>());
            prop_assert!(travel(&s, &e) <= travel(&g, &e) + 1e-9);
        }
    }
}
