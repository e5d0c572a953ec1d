"""The CPU baseline: the same robot, servo and controller in plain MuJoCo (C), one process per
core, on the hard floor (the same MJCF) and on the soft floor as a full static field of blocks
(`physics.reference`)."""

from __future__ import annotations

import multiprocessing as mp
import time

import numpy as np

# The paper's Table 1 hard-floor gait drives the CPU-baseline rollouts.
TABLE1_HARD = "table1_hard"



def c_model(floor: str):
    """Plain-MuJoCo model for the CPU baseline: the same MJCF on the hard floor, the full static
    field of blocks (reference.py) on the soft floor. Returns (cfg, model, layout)."""
    from snake_mjx.config import FloorConfig, ModelConfig
    from snake_mjx.physics.model import build_model
    from snake_mjx.physics.reference import build_reference_model

    cfg = ModelConfig(floor=FloorConfig(kind=floor))
    m, lay = build_model(cfg) if floor == "hard" else build_reference_model(cfg)
    return cfg, m, lay


def _c_rollout_worker(args) -> float:
    floor, duration = args
    import jax

    from snake_mjx.config import CPGConfig
    from snake_mjx.control.params import load_params
    from snake_mjx.rollout.reference import cpg_rollout_c

    jax.config.update("jax_platforms", "cpu")
    cfg, m, lay = c_model(floor)
    n = int(round(duration / cfg.sim.timestep))
    params = load_params(TABLE1_HARD)
    t0 = time.perf_counter()
    cpg_rollout_c(cfg, m, lay, params, jax.random.PRNGKey(0), CPGConfig(), 0, n)
    return time.perf_counter() - t0


def bench_c_rollout(floor: str, duration: float, processes: int, full_duration: float = 30.0) -> dict:
    """The same controller in plain MuJoCo, one process per core; scaled to T = full_duration."""
    ctx = mp.get_context("spawn")
    with ctx.Pool(processes) as pool:
        secs = pool.map(_c_rollout_worker, [(floor, duration)] * processes)
    per_rollout = float(np.mean(secs)) * full_duration / duration
    return {"engine": "mujoco-c-rollout", "floor": floor, "processes": processes,
            "measured_duration": duration, "s_per_30s_rollout": per_rollout,
            "rollouts_per_s": processes / per_rollout}


def _c_worker(args) -> tuple[int, float]:
    floor, steps = args
    import mujoco

    from snake_mjx.physics.reference import servo_step_c
    from snake_mjx.control.scripted import sidewinding_targets

    cfg, m, lay = c_model(floor)
    d = mujoco.MjData(m)
    targets = sidewinding_targets(steps, cfg.sim.timestep)
    t0 = time.perf_counter()
    for t in targets:
        servo_step_c(cfg, lay, m, d, t)
    return steps, time.perf_counter() - t0


def bench_c(floor: str, steps: int, processes: int) -> dict:
    ctx = mp.get_context("spawn")
    t0 = time.perf_counter()
    with ctx.Pool(processes) as pool:
        res = pool.map(_c_worker, [(floor, steps)] * processes)
    wall = time.perf_counter() - t0
    per_proc = [s / t for s, t in res]
    return {"engine": "mujoco-c", "floor": floor, "processes": processes, "steps": steps,
            "steps_per_s_per_process": float(np.mean(per_proc)),
            "env_steps_per_s": float(np.sum(per_proc)), "wall_s_incl_startup": wall,
            "model": "same MJCF" if floor == "hard" else "full static field 1.8 m x 0.8 m"}
