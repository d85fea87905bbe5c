//! The arm-angle plan (module doc of [`super`], eq. C2): dynamic programming
//! over a grid of arm angles at stage poses spread along the whole path.
//!
//! Design: stages are every `M`-th pose (and the last one), with `M` chosen
//! so that one grid cell per stage is a quarter of the tracker's largest ψ
//! step ([`PLAN_SPEED`]); a node is a (stage, grid ψ) pair whose solution in
//! the configuration is valid; an edge joins nodes of consecutive stages at
//! most the stage's reach apart (so the tracker can follow it) whose joints
//! do not jump. Node and edge costs are those of eq. C2; the cheapest path
//! from the first stage to the last is found by the usual forward pass with
//! back-pointers, `O(stages · GRID · edges per node)`. Ties go to the lowest
//! grid index, so the plan is deterministic.

use super::PathIkConfig;
use super::cost::ArmAngleCost;
use super::track::same_bits;
use super::{Fork, fill};
use crate::ik::{ArmPose, GlobalConfig, circ_dist, unwrap_angles};
use crate::model::{Joints, RobotModel};
use crate::spatial::Transform;
use crate::urdf::N_JOINTS;
use std::f64::consts::{PI, TAU};
use std::ops::Range;

/// Arm angles on the grid: 5° apart.
const GRID: usize = 72;

/// Grid spacing `h` (rad).
const CELL: f64 = TAU / GRID as f64;

/// The plan moves ψ at most this fraction of `max_psi_step` per pose: slow
/// enough that the arm angle's own motion adds little joint speed, and
/// leaving the tracker room to step around a limit the grid does not see.
const PLAN_SPEED: f64 = 0.25;

/// The grid arm angle of cell `g`.
fn cell_psi(g: usize) -> f64 {
    -PI + CELL * g as f64
}

/// The stage poses of a path, prepared once and shared by every configuration.
pub(super) struct Stages {
    /// Pose index of each stage: 0, M, 2M, …, and the last pose.
    index: Vec<usize>,
    /// The prepared pose of each stage, `None` if it is unreachable.
    arms: Vec<Option<ArmPose>>,
    /// Largest ψ change from the previous stage to this one (rad).
    reach: Vec<f64>,
    /// Whether the stage's pose is the previous stage's, bit for bit (a pen
    /// at rest): its grid solutions are the previous stage's.
    repeat: Vec<bool>,
}

impl Stages {
    /// Stages of `poses` (not empty) for the tracker's settings `cfg`.
    pub(super) fn new(
        model: &RobotModel,
        poses: &[Transform],
        cfg: &PathIkConfig,
        fork: &dyn Fork,
    ) -> Self {
        let speed = PLAN_SPEED * cfg.max_psi_step;
        // at least one pose per stage; at most one cell of reach per stage
        // unless the tracker is fast enough to do more in one pose
        let spacing = if speed > 0.0 {
            ((CELL / speed).ceil() as usize).max(1)
        } else {
            usize::MAX
        };
        let last = poses.len() - 1;
        let mut index: Vec<usize> = (0..=last).step_by(spacing.min(last.max(1))).collect();
        if index.last() != Some(&last) {
            index.push(last);
        }
        let mut arms = vec![None; index.len()];
        fill(fork, &mut arms, 0, 1024, &|first,
                                         out: &mut [Option<
            ArmPose,
        >]| {
            for (i, arm) in out.iter_mut().enumerate() {
                *arm = ArmPose::new(model, &poses[index[first + i]], &cfg.ik).ok();
            }
        });
        let repeat = std::iter::once(false)
            .chain(
                index
                    .windows(2)
                    .map(|w| same_bits(&poses[w[0]], &poses[w[1]])),
            )
            .collect();
        let reach = std::iter::once(0.0)
            .chain(
                index
                    .windows(2)
                    .map(|w| (speed * (w[1] - w[0]) as f64).max(CELL)),
            )
            .collect();
        Self {
            index,
            arms,
            reach,
            repeat,
        }
    }
}

/// What the plan weighs (eq. C2).
pub(super) struct PlanWeights {
    /// `c(q)` (eq. C1).
    pub cost: ArmAngleCost,
    /// `1 / v_i`, 0 for a joint without a velocity limit.
    pub inverse_velocity: [f64; N_JOINTS],
    /// `λ`.
    pub travel_weight: f64,
    /// `Δt` (s).
    pub period: f64,
    /// Largest joint step between consecutive poses (rad).
    pub max_joint_step: f64,
}

/// A planned arm angle for every pose of a path.
pub(super) struct Plan {
    /// `J` of the plan (eq. C2).
    pub cost: f64,
    /// ψ per pose, continuous (not wrapped), rad.
    pub psi: Vec<f64>,
}

/// One node of the current stage: its solution and the cheapest way there.
#[derive(Clone, Copy)]
struct Node {
    q: Joints,
    /// Cost of the cheapest path from the first stage to this node.
    total: f64,
}

/// The nodes of one stage, `(ψ, node)`; `None` where the solution is not valid
/// or cannot be reached.
type StageNodes = Vec<(f64, Option<Node>)>;

/// The dynamic programme of one configuration.
struct Search {
    prev: StageNodes,
    /// The stage being built (kept to reuse its allocation).
    cur: StageNodes,
    /// `back[s − 1][g]`: index into stage s−1's nodes of the best predecessor
    /// of cell g at stage s.
    back: Vec<[u16; GRID]>,
    /// `false` once a stage has no reachable node.
    alive: bool,
}

/// The cheapest plan for each configuration of `gcs` (in that order),
/// starting anywhere on the grid or, with `start` (one configuration), at
/// the given arm angle and joints; `None` for a configuration with no path
/// through the grid (the caller then tracks without a plan, which names the
/// pose and joints that block); [`Stopped`] if `fork` says so between blocks.
pub(super) fn plan(
    stages: &Stages,
    n_poses: usize,
    gcs: &[GlobalConfig],
    start: Option<(f64, &Joints)>,
    w: &PlanWeights,
    fork: &dyn Fork,
) -> Result<Vec<Option<Plan>>, Stopped> {
    let table = GridTrig::new();
    let mut searches: Vec<Search> = start_nodes(stages, gcs, start, w, &table)
        .into_iter()
        .map(|prev| Search {
            prev,
            cur: Vec::with_capacity(GRID),
            back: Vec::with_capacity(stages.index.len()),
            alive: true,
        })
        .collect();
    // The grid solutions of a block of stages are computed (in parallel)
    // while the search walks the block before: they depend only on the
    // stage poses. They are computed for the configurations alive when
    // the block before began, a superset of those alive when it is walked.
    let n_stages = stages.index.len();
    let block_of =
        |b: usize| (1 + b * PLAN_BLOCK).min(n_stages)..(1 + (b + 1) * PLAN_BLOCK).min(n_stages);
    let (mut cur, mut next) = (Vec::new(), Vec::new());
    let alive = |searches: &[Search]| searches.iter().map(|x| x.alive).collect::<Vec<bool>>();
    grid_block(
        stages,
        block_of(0),
        gcs,
        &alive(&searches),
        w,
        &table,
        fork,
        &mut cur,
    );
    for b in 0.. {
        let range = block_of(b);
        if range.is_empty() {
            break;
        }
        if fork.stopped() {
            return Err(Stopped);
        }
        let mask = alive(&searches);
        let mut unreachable = false;
        fork.join(
            &mut || {
                grid_block(
                    stages,
                    block_of(b + 1),
                    gcs,
                    &mask,
                    w,
                    &table,
                    fork,
                    &mut next,
                )
            },
            &mut || {
                let mut last = 0;
                for (i, s) in range.clone().enumerate() {
                    if !searches.iter().any(|x| x.alive) {
                        break;
                    }
                    if stages.arms[s].is_none() {
                        unreachable = true;
                        break;
                    }
                    if !stages.repeat[s] || i == 0 {
                        last = i;
                    }
                    let solutions = &cur[last];
                    let poses = (stages.index[s] - stages.index[s - 1]) as f64;
                    for (n, search) in searches.iter_mut().enumerate().filter(|(_, x)| x.alive) {
                        search.advance(solutions, n, gcs[n], stages.reach[s], poses, w);
                    }
                }
            },
        );
        if unreachable {
            return Ok(gcs.iter().map(|_| None).collect());
        }
        if !searches.iter().any(|x| x.alive) {
            break;
        }
        std::mem::swap(&mut cur, &mut next);
    }
    Ok(searches
        .iter()
        .map(|x| x.alive.then(|| finish(x, stages, start, n_poses)).flatten())
        .collect())
}

/// The plan was stopped by its caller ([`Fork::stopped`]).
pub(super) struct Stopped;

/// Stages per block of [`plan`].
const PLAN_BLOCK: usize = 512;

/// Stages per parallel work item of [`grid_block`].
const PLAN_GRAIN: usize = 32;

/// The grid solutions of the stages `range` for the configurations of `gcs`
/// marked `alive`, into `out` (one per stage; a stage that repeats the
/// previous one of the same block is left empty: the search reuses that
/// one's, and so is an unreachable stage).
#[allow(clippy::too_many_arguments)]
fn grid_block(
    stages: &Stages,
    range: Range<usize>,
    gcs: &[GlobalConfig],
    alive: &[bool],
    w: &PlanWeights,
    table: &GridTrig,
    fork: &dyn Fork,
    out: &mut Vec<GridSolutions>,
) {
    out.resize_with(range.len(), GridSolutions::default);
    let first = range.start;
    let len = range.len();
    fill(
        fork,
        out,
        0,
        PLAN_GRAIN,
        &|k0, chunk: &mut [GridSolutions]| {
            // The valid cells of the solutions the search uses at the stage
            // before (per elbow), once known in this chunk: a cell none of
            // whose possible predecessors is valid gets no node, so it is
            // not solved. A stage that the next one repeats is solved on
            // every cell: the repeat reaches its cells from this stage.
            let mut before: Option<[Cells; 2]> = None;
            for (i, sol) in chunk.iter_mut().enumerate() {
                let (k, s) = (k0 + i, first + k0 + i);
                if k > 0 && stages.repeat[s] {
                    continue;
                }
                let Some(arm) = stages.arms[s].as_ref() else {
                    before = None;
                    continue;
                };
                let repeated = k + 1 < len && stages.repeat[s + 1];
                let need = match before {
                    Some(valid) if !repeated => {
                        let span = span(stages.reach[s]);
                        valid.map(|v| dilate(v, span))
                    }
                    _ => [ALL_CELLS; 2],
                };
                before = Some(sol.fill(arm, gcs, alive, &w.cost, table, need));
            }
        },
    );
}

/// A set of grid cells, bit `g` for cell `g`.
type Cells = u128;

/// Every cell of the grid.
const ALL_CELLS: Cells = (1 << GRID) - 1;

/// The cells within `span` of a cell of `cells`, around the circle.
fn dilate(cells: Cells, span: usize) -> Cells {
    if span >= GRID / 2 {
        return ALL_CELLS;
    }
    let mut out = cells;
    for d in 1..=span {
        let left = ((cells << d) | (cells >> (GRID - d))) & ALL_CELLS;
        let right = ((cells >> d) | (cells << (GRID - d))) & ALL_CELLS;
        out |= left | right;
    }
    out
}

/// How many cells ψ can move from one stage to the next with `reach` (rad).
fn span(reach: f64) -> usize {
    ((reach / CELL + 1e-9).floor() as usize).min(GRID / 2)
}

/// `(sin ψ, cos ψ)` of every grid arm angle.
struct GridTrig([(f64, f64); GRID]);

impl GridTrig {
    fn new() -> Self {
        Self(std::array::from_fn(|g| {
            crate::fastmath::sin_cos(cell_psi(g))
        }))
    }
}

impl Search {
    /// Adds the next stage: the solutions of configuration `n` (`gc`), reached from
    /// the current stage's nodes within `reach`, `poses` poses later.
    fn advance(
        &mut self,
        solutions: &GridSolutions,
        n: usize,
        gc: GlobalConfig,
        reach: f64,
        poses: f64,
        w: &PlanWeights,
    ) {
        let mut cur = std::mem::take(&mut self.cur);
        cur.clear();
        let mut from = [u16::MAX; GRID];
        let span = span(reach);
        for (g, from_g) in from.iter_mut().enumerate() {
            let psi = cell_psi(g);
            let node = solutions.at(g, n, gc).and_then(|(q, c)| {
                let (total, a) =
                    best_predecessor(&self.prev, g, &q, span, reach, poses * w.max_joint_step, w)?;
                *from_g = a as u16;
                Some(Node {
                    q,
                    total: total + w.period * poses * c,
                })
            });
            cur.push((psi, node));
        }
        self.alive = cur.iter().any(|(_, node)| node.is_some());
        self.back.push(from);
        self.cur = std::mem::replace(&mut self.prev, cur);
    }
}

/// The first stage's nodes of each configuration: the start, or every valid
/// grid arm angle.
fn start_nodes(
    stages: &Stages,
    gcs: &[GlobalConfig],
    start: Option<(f64, &Joints)>,
    w: &PlanWeights,
    table: &GridTrig,
) -> Vec<StageNodes> {
    let node = |q: Joints| Node {
        q,
        total: w.period * w.cost.of(&q),
    };
    if let Some((psi, q)) = start {
        return gcs.iter().map(|_| vec![(psi, Some(node(*q)))]).collect();
    }
    let Some(arm) = stages.arms[0].as_ref() else {
        return gcs.iter().map(|_| vec![(0.0, None)]).collect();
    };
    let mut solutions = GridSolutions::default();
    solutions.fill(
        arm,
        gcs,
        &vec![true; gcs.len()],
        &w.cost,
        table,
        [ALL_CELLS; 2],
    );
    (0..gcs.len())
        .map(|n| {
            (0..GRID)
                .map(|g| {
                    let node = solutions.at(g, n, gcs[n]).map(|(q, c)| Node {
                        q,
                        total: w.period * c,
                    });
                    (cell_psi(g), node)
                })
                .collect()
        })
        .collect()
}

/// The valid solutions of every configuration of `gcs` at every grid arm
/// angle of one stage pose, with their costs `c(q)`: per cell the solution
/// of each elbow sign's (+, ±, +) configuration, whose flips are the others.
#[derive(Default)]
struct GridSolutions {
    /// `[cell][elbow]`, elbow 0 for + and 1 for −.
    base: Vec<[Joints; 2]>,
    /// `[cell · gcs.len() + configuration]`: `c(q)`, `None` where not valid.
    cost: Vec<Option<f64>>,
    configs: usize,
}

impl GridSolutions {
    /// One solve per elbow sign and cell: the other configurations are its
    /// shoulder and wrist flips (2.23), which also share `|sin q2|`, `|sin q6|`.
    /// Configurations not `alive`, and cells not in `need` (per elbow sign,
    /// `[+, −]`), are left `None`. Returns the cells with a valid solution,
    /// per elbow sign.
    fn fill(
        &mut self,
        arm: &ArmPose,
        gcs: &[GlobalConfig],
        alive: &[bool],
        cost: &ArmAngleCost,
        table: &GridTrig,
        need: [Cells; 2],
    ) -> [Cells; 2] {
        self.base.clear();
        self.cost.clear();
        self.cost.reserve(GRID * gcs.len());
        self.configs = gcs.len();
        let mut valid: [Cells; 2] = [0; 2];
        for (g, &(s, c)) in table.0.iter().enumerate() {
            let mut base: [Option<(Joints, [f64; 2])>; 2] = [None, None];
            for (gc, &on) in gcs.iter().zip(alive) {
                let e = usize::from(gc.elbow < 0);
                if !on || need[e] >> g & 1 == 0 {
                    self.cost.push(None);
                    continue;
                }
                let (q0, sines) = *base[e].get_or_insert_with(|| {
                    arm.solve_grid(
                        s,
                        c,
                        GlobalConfig {
                            shoulder: 1,
                            elbow: gc.elbow,
                            wrist: 1,
                        },
                    )
                });
                let q = flipped(q0, gc.shoulder < 0, gc.wrist < 0);
                if arm.check(&q).is_err() {
                    self.cost.push(None);
                    continue;
                }
                self.cost.push(Some(cost.of_with_sines(&q, sines)));
                valid[e] |= 1 << g;
            }
            self.base
                .push(base.map(|b| b.map_or_else(Joints::zeros, |(q, _)| q)));
        }
        valid
    }

    /// The solution and cost of configuration `n` (index into `gcs`, `gc`)
    /// at cell `g`.
    fn at(&self, g: usize, n: usize, gc: GlobalConfig) -> Option<(Joints, f64)> {
        let c = self.cost[g * self.configs + n]?;
        let q0 = self.base[g][usize::from(gc.elbow < 0)];
        Some((flipped(q0, gc.shoulder < 0, gc.wrist < 0), c))
    }
}

/// The shoulder and/or wrist flip of (2.23): `q_i + π, −q_{i+1}, q_{i+2} + π`
/// for i = 1 (shoulder) and i = 5 (wrist), pivots wrapped into (−π, π]. The
/// same elbow point and pen pose, the other sign of q2 or q6.
fn flipped(mut q: Joints, shoulder: bool, wrist: bool) -> Joints {
    for (i, on) in [(0usize, shoulder), (4, wrist)] {
        if on {
            q[i] = half_turn(q[i]);
            q[i + 1] = -q[i + 1];
            q[i + 2] = half_turn(q[i + 2]);
        }
    }
    q
}

/// `a + π` wrapped into (−π, π], for `a` in (−π, π].
fn half_turn(a: f64) -> f64 {
    if a > 0.0 { a - PI } else { a + PI }
}

/// The plan of a finished search: its cheapest last node, traced back.
fn finish(
    search: &Search,
    stages: &Stages,
    start: Option<(f64, &Joints)>,
    n_poses: usize,
) -> Option<Plan> {
    let (mut g, cost) = search
        .prev
        .iter()
        .enumerate()
        .filter_map(|(g, (_, n))| n.map(|n| (g, n.total)))
        .min_by(|a, b| a.1.total_cmp(&b.1))?;
    // the stage arm angles, last to first
    let mut stage_psi = Vec::with_capacity(stages.index.len());
    stage_psi.push(cell_psi(g));
    for (s, from) in search.back.iter().enumerate().rev() {
        g = usize::from(from[g]);
        stage_psi.push(match (s, start) {
            (0, Some((psi, _))) => psi,
            _ => cell_psi(g),
        });
    }
    stage_psi.reverse();
    Some(Plan {
        cost,
        psi: interpolate(&stages.index, &stage_psi, n_poses),
    })
}

/// The cheapest way to reach the node at grid cell `g` (joints `q`) from
/// the previous stage: (total cost, index of the predecessor). On a grid
/// stage only the cells within `span` of `g` are looked at; the start
/// stage has one node, looked at if within `reach`. A joint may move at
/// most `max_step`.
fn best_predecessor(
    prev: &[(f64, Option<Node>)],
    g: usize,
    q: &Joints,
    span: usize,
    reach: f64,
    max_step: f64,
    w: &PlanWeights,
) -> Option<(f64, usize)> {
    let grid = prev.len() == GRID;
    let (first, count) = if grid {
        // −span..=span around g, each cell once even when span = GRID/2
        ((g + GRID - span) % GRID, (2 * span + 1).min(GRID))
    } else {
        (0, prev.len())
    };
    let mut best: Option<(f64, usize)> = None;
    for k in 0..count {
        let a = if grid { (first + k) % GRID } else { k };
        let (pa, Some(node)) = &prev[a] else {
            continue;
        };
        if !grid && circ_dist(*pa, cell_psi(g)) > reach + 1e-9 {
            continue;
        }
        let Some(travel) = travel(&node.q, q, max_step, &w.inverse_velocity) else {
            continue;
        };
        let total = node.total + w.travel_weight * travel;
        if best.is_none_or(|(b, _)| total < b) {
            best = Some((total, a));
        }
    }
    best
}

/// `Σ_i |Δq_i| / v_i` between two stage solutions, `None` if a joint moves
/// more than `max_step` (a jump the tracker could not follow).
fn travel(
    a: &Joints,
    b: &Joints,
    max_step: f64,
    inverse_velocity: &[f64; N_JOINTS],
) -> Option<f64> {
    let mut t = 0.0;
    for i in 0..N_JOINTS {
        let d = (b[i] - a[i]).abs();
        if d > max_step {
            return None;
        }
        t += d * inverse_velocity[i];
    }
    Some(t)
}

/// ψ per pose: the stage arm angles made continuous, linear in between.
fn interpolate(index: &[usize], stage_psi: &[f64], n_poses: usize) -> Vec<f64> {
    let unwrapped = unwrap_angles(stage_psi);
    let mut psi = Vec::with_capacity(n_poses);
    psi.push(unwrapped[0]);
    for s in 1..index.len() {
        let (k0, k1) = (index[s - 1], index[s]);
        let (p0, p1) = (unwrapped[s - 1], unwrapped[s]);
        for k in k0 + 1..=k1 {
            let t = (k - k0) as f64 / (k1 - k0) as f64;
            psi.push(p0 + (p1 - p0) * t);
        }
    }
    psi
}

#[cfg(test)]
mod tests {
    use super::*;
    use rand::{RngExt, SeedableRng};
    use rand_chacha::ChaCha8Rng;

    #[test]
    fn flips_equal_the_flipped_configurations_solutions() {
        let m = RobotModel::iiwa14();
        let l = *m.limits();
        let mut rng = ChaCha8Rng::seed_from_u64(7);
        for _ in 0..2000 {
            let q = Joints::from_fn(|i, _| rng.random_range(l.lower[i]..l.upper[i]));
            let Ok(arm) = ArmPose::new(&m, &m.tool_pose(&q), &crate::IkConfig::default()) else {
                continue;
            };
            let psi = rng.random_range(-PI..PI);
            for gc in GlobalConfig::ALL {
                let base = GlobalConfig {
                    shoulder: 1,
                    elbow: gc.elbow,
                    wrist: 1,
                };
                let f = flipped(arm.solve(psi, base), gc.shoulder < 0, gc.wrist < 0);
                let direct = arm.solve(psi, gc);
                for i in 0..N_JOINTS {
                    assert!(circ_dist(f[i], direct[i]) < 1e-12, "{gc} joint {}", i + 1);
                }
            }
        }
    }

    #[test]
    fn interpolation_is_continuous_across_the_wrap() {
        // stages at poses 0, 4, 8; ψ crosses ±π between the last two
        let psi = interpolate(&[0, 4, 8], &[3.0, PI - 0.01, -PI + 0.05], 9);
        assert_eq!(psi.len(), 9);
        assert_eq!(psi[0], 3.0);
        assert!((psi[4] - (PI - 0.01)).abs() < 1e-15);
        assert!((psi[8] - (PI + 0.05)).abs() < 1e-12, "{}", psi[8]);
        assert!(psi.windows(2).all(|w| (w[1] - w[0]).abs() < 0.04));
    }

    #[test]
    fn stages_cover_the_path_with_the_plan_speed() {
        let m = RobotModel::iiwa14();
        let poses = vec![m.tool_pose(&Joints::from([0.1, 0.5, 0.0, -1.0, 0.0, 1.0, 0.0])); 100];
        let cfg = PathIkConfig {
            max_psi_step: 0.01,
            ..PathIkConfig::default()
        };
        let st = Stages::new(&m, &poses, &cfg, &super::super::Sequential);
        // one 5° cell per stage at a quarter of 0.01 rad per pose: 35 poses
        assert_eq!(st.index, vec![0, 35, 70, 99]);
        assert!((st.reach[1] - 35.0 * 0.0025).abs() < 1e-12);
        assert_eq!(
            st.reach[3], CELL,
            "a short last stage still reaches one cell"
        );
    }
}
