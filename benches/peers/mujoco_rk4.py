"""The peer of robodraw's simulated tick: MuJoCo's RK4 step of the same bare
iiwa 14 (robodraw's built-in URDF, no contact, no sensors) at 125 µs.

Run in a throwaway venv (nothing of it is committed or needed by the tests):
    python3 -m venv /tmp/mjv && /tmp/mjv/bin/pip install mujoco
    /tmp/mjv/bin/python benches/peers/mujoco_rk4.py
It times `mujoco.rollout` (the stepping loop in C, no Python per step) and,
for reference, a Python loop of `mj_step`. Armature is set to robodraw's
reduced-model motor inertias so that both integrate the same dynamics.
"""
import pathlib
import time

import mujoco
import numpy as np
from mujoco import rollout

urdf = (pathlib.Path(__file__).parents[2] / "runtime/src/iiwa14.urdf").read_text()
# MuJoCo reads URDF directly; keep the given inertias and joint limits
urdf = urdf.replace(
    '<robot name="iiwa14">',
    '<robot name="iiwa14"><mujoco><compiler discardvisual="true" balanceinertia="false" fusestatic="false"/></mujoco>',
)
model = mujoco.MjModel.from_xml_string(urdf)
model.opt.timestep = 125e-6
model.opt.integrator = mujoco.mjtIntegrator.mjINT_RK4
armature = np.array([0.25, 0.25, 0.12, 0.12, 0.06, 0.03, 0.03]) / 5.0
model.dof_armature[:] = armature
data = mujoco.MjData(model)
data.qpos[:] = [0.2, 0.8, -0.3, -1.2, 0.4, 0.9, 0.1]
mujoco.mj_forward(model, data)

steps = 80_000
state = np.zeros(mujoco.mj_stateSize(model, mujoco.mjtState.mjSTATE_FULLPHYSICS))
mujoco.mj_getState(model, data, state, mujoco.mjtState.mjSTATE_FULLPHYSICS)
control = np.zeros((1, steps, model.nu))
best = float("inf")
for _ in range(5):
    t0 = time.perf_counter()
    rollout.rollout(model, data, state[None, :], control, nstep=steps)
    best = min(best, time.perf_counter() - t0)
print(f"mujoco {mujoco.__version__} RK4 at 125 us, rollout: {best / steps * 1e6:.2f} us/step "
      f"({125e-6 * steps / best:.0f}x real time)")
best = float("inf")
for _ in range(3):
    mujoco.mj_setState(model, data, state, mujoco.mjtState.mjSTATE_FULLPHYSICS)
    t0 = time.perf_counter()
    for _ in range(20_000):
        mujoco.mj_step(model, data)
    best = min(best, time.perf_counter() - t0)
print(f"mujoco mj_step from Python: {best / 20_000 * 1e6:.2f} us/step")
