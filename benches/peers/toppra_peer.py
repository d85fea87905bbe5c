"""Runs toppra (Pham & Pham's own Python implementation) on the problem of
robodraw's TOPP-RA benchmark and prints its duration and solve time next to
ours.

Run by toppra.sh (which makes the throwaway venv and the JSON). Argument:
the JSON of `cargo run --release -p robodraw-runtime --example
toppra_export -- OUT.json`.

Same problem, not merely a similar one: the path class returns robodraw's
q, q', q'' at the grid points (so both solve the same discretised problem,
not a spline fitted through waypoints), every constraint uses the
collocation scheme (toppra 0.6's JointAccelerationConstraint defaults to
interpolation, so it is set explicitly), and the torque constraint's
inverse dynamics returns M(q) q̈ + C(q, q')q' + g(q) from robodraw's model at
the grid point toppra asks about. That lookup is cheaper than a real RNEA,
so toppra's times here are, if anything, flattering to it.
"""

import json
import statistics
import sys
import time

import numpy as np
import toppra
import toppra.algorithm as algo
import toppra.constraint as constraint
from toppra.constraint import DiscretizationType

COLLOCATION = DiscretizationType.Collocation


class GridPath(toppra.interpolator.AbstractGeometricPath):
    """q, q', q'' known at the grid points only (all toppra asks for)."""

    def __init__(self, grid, q, dq, ddq):
        self.grid, self.arrays = grid, (q, dq, ddq)
        self.index = {float(s): i for i, s in enumerate(grid)}

    def __call__(self, s, order=0):
        a = self.arrays[order]
        if np.isscalar(s):
            return a[self.index[float(s)]]
        return np.array([a[self.index[float(x)]] for x in s])

    @property
    def dof(self):
        return 7

    @property
    def path_interval(self):
        return np.array([self.grid[0], self.grid[-1]])


def inverse_dynamics(doc):
    """τ(q, q̇, q̈) at the grid points, from robodraw's M, g and C(q, q')q'.

    toppra calls it with (q, 0, 0), (q, 0, q') and (q, q', q''): the
    Coriolis term is C(q, q')q' when q̇ = q' and zero when q̇ = 0."""
    q = np.array(doc["q"])
    dq = np.array(doc["dq"])
    mass, grav, cor = (np.array(doc[k]) for k in ("mass", "gravity", "coriolis"))
    index = {q[i].tobytes(): i for i in range(len(q))}

    def inv_dyn(qq, qd, qdd):
        i = index[np.asarray(qq, dtype=float).tobytes()]
        tau = mass[i] @ qdd + grav[i]
        if np.any(qd):
            assert np.allclose(qd, dq[i]), "toppra asked for a velocity other than q'"
            tau = tau + cor[i]
        return tau

    return inv_dyn


def duration(grid, sd):
    """Σ 2Δ/(ṡ_i + ṡ_{i+1}): constant s̈ per interval, as ours."""
    return float(np.sum(2.0 * np.diff(grid) / (sd[:-1] + sd[1:])))


def solve(doc, scale, path, grid):
    vlim = np.array(doc["velocity_limit"])
    alim = np.array(doc["acceleration_limit"])
    tlim = np.array(doc["torque_limit"]) * scale
    cons = [
        constraint.JointVelocityConstraint(np.stack([-vlim, vlim], axis=1)),
        constraint.JointAccelerationConstraint(
            np.stack([-alim, alim], axis=1), discretization_scheme=COLLOCATION),
        constraint.JointTorqueConstraint(
            inverse_dynamics(doc), np.stack([-tlim, tlim], axis=1), np.zeros(7),
            discretization_scheme=COLLOCATION),
    ]
    t0 = time.perf_counter()
    inst = algo.TOPPRA(cons, path, gridpoints=grid, solver_wrapper="seidel")
    t1 = time.perf_counter()
    sdd, sd, _ = inst.compute_parameterization(0, 0)
    t2 = time.perf_counter()
    return sd, (t2 - t0) * 1e3, (t2 - t1) * 1e3


def main(path_json):
    doc = json.load(open(path_json))
    grid = np.array(doc["grid"])
    path = GridPath(grid, np.array(doc["q"]), np.array(doc["dq"]), np.array(doc["ddq"]))
    print(f"{len(grid)} grid points, 7 joints, velocity + acceleration + torque limits, collocation")
    print(f"{'torque limits':>14} {'':>9} {'duration s':>12} {'whole ms (min / median)':>26} {'passes ms':>18}")
    for case in doc["cases"]:
        scale = case["torque_scale"]
        runs = [solve(doc, scale, path, grid) for _ in range(7)]
        sd = runs[0][0]
        if sd is None:
            print(f"toppra failed on torque scale {scale}")
            sys.exit(1)
        whole = [r[1] for r in runs]
        passes = [r[2] for r in runs]
        ours, theirs = case["duration"], duration(grid, np.asarray(sd))
        label = f"{scale * 100:.0f} %"
        print(f"{label:>14} {'toppra':>9} {theirs:12.6f} {min(whole):12.2f} / {statistics.median(whole):8.2f} "
              f"{min(passes):8.2f} / {statistics.median(passes):6.2f}")
        w, s = case["parameterize_ms"], case["solve_ms"]
        print(f"{'':>14} {'robodraw':>9} {ours:12.6f} {w['min']:12.3f} / {w['median']:8.3f} "
              f"{s['min']:8.3f} / {s['median']:6.3f}")
        ours_sd = np.asarray(case["sd"])
        print(f"{'':>14} {'':>9} duration {(ours - theirs) / theirs:+.1e} (relative), "
              f"max |ṡ − ṡ_toppra| {np.max(np.abs(ours_sd - sd)):.2e}, "
              f"speed-up whole {statistics.median(whole) / w['median']:.1f}×, "
              f"passes {statistics.median(passes) / s['median']:.1f}×")


if __name__ == "__main__":
    main(sys.argv[1])
