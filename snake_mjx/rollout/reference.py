"""The closed loop in plain MuJoCo (C): the rollout of `rollout.Rollout.single` stepped by
MuJoCo itself, with the CPG in float64 numpy, for checking the MJX rollout against."""

from __future__ import annotations

import time

import jax
import mujoco
import numpy as np

from snake_mjx.config import ModelConfig
from snake_mjx.control import cpg
from snake_mjx.physics.model import Layout
from snake_mjx.physics.reference import servo_step_c, tactile_c


def cpg_rollout_c(cfg: ModelConfig, m: mujoco.MjModel, layout: Layout, params, key, cpg_cfg,
                  n_settle: int, n_steps: int, feedback: bool = True, on_step=None, pool=None,
                  sensor=tactile_c, timing: dict | None = None):
    """The rollout of `rollout.Rollout.single` in plain MuJoCo: same settle, sensors, CPG
    equations (`snake_mjx.control.cpg` run on numpy, float64), servo and power. Returns (com per
    step, applied torque per step, com after settling); `on_step(d)`, if given, sees the data
    after each step.

    On the near-robot soft floor (`m` from `model.build_model`) `pool` is its `HostPool`, updated
    before every step as `Simulator.step` does, and `sensor` may be `host_pool.tactile_host`
    (vectorised; the default `tactile_c` loops over contacts). With a `timing` dict, the seconds
    spent in MuJoCo's own calls (steps and sensor passes) are added to timing["mujoco_s"]."""
    net = cpg.network(np.asarray(params, np.float64), layout.n_joints, cpg_cfg)
    dt = cfg.sim.timestep
    d = mujoco.MjData(m)
    clock = time.perf_counter
    spent = 0.0

    def step(target):
        nonlocal spent
        if pool is not None:
            pool.update(m, d)
        t0 = clock()
        servo_step_c(cfg, layout, m, d, target)
        spent += clock() - t0

    if pool is not None:
        pool.start(m, d)
    for _ in range(n_settle):
        step(np.zeros(layout.n_joints))
    mass = m.body_mass[layout.link_body]
    com0 = d.xipos[layout.link_body].T @ mass / mass.sum()
    state = jax.tree.map(lambda x: np.asarray(x, np.float64), cpg.init_state(key, layout.n_joints + 1, cpg_cfg))
    state = cpg.CPGState(*state)
    coms, torques = [], []
    for _ in range(n_steps):
        t0 = clock()
        tac = sensor(m, d, layout)
        spent += clock() - t0
        feed = cpg.feedback_input(net, tac, feedback)
        state = cpg.rk4_step(state, net, feed, dt)
        step(cpg.joint_targets(state))
        coms.append(d.xipos[layout.link_body].T @ mass / mass.sum())
        torques.append(-d.qfrc_constraint[layout.servo_ref_dof])
        if on_step is not None:
            on_step(d)
    if timing is not None:
        timing["mujoco_s"] = timing.get("mujoco_s", 0.0) + spent
    return np.array(coms), np.array(torques), com0
