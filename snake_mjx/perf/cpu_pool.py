"""The CPU baseline: the same robot, servo and controller in plain MuJoCo (C), one process per core.

The fair pool (`bench_c_pool_rollout`) runs the MJX model's own MJCF with the vectorised
controller and sensors, whole rollouts timed, under a solver setting that passes the 2 s check
(`c_pool_fidelity`): on the soft floor the near-robot floor with its block pool as host code
(`physics.host_pool`), checked against the full static field; on the hard floor the same model,
checked against the package's own solver setting. Beside it: the full static field of blocks
(`physics.reference`), what a CPU user without the near-robot pool would build, and on the hard
floor the scaled rollouts of the same MJCF with the contact-by-contact sensors
(`bench_c_rollout`)."""

from __future__ import annotations

import functools
import multiprocessing as mp
import time

import numpy as np

from snake_mjx.perf.levers import levers_of, model_config

# The paper's Table 1 gaits drive the CPU-baseline rollouts: the hard-floor set on the hard
# floor and the full field, the soft-floor set on the near-robot floor.
TABLE1_HARD = "table1_hard"
TABLE1_SOFT = "table1_soft"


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


# ---- the fair pool: the MJX model's own MJCF in plain MuJoCo (soft: the near-robot floor) ------
def c_pool_config(solver: str, iterations: int, floor: str = "soft", slots_per_link: int | None = None):
    """The floor's ModelConfig under a plain-MuJoCo solver setting (MuJoCo runs float64), with
    `slots_per_link` block slots a link on the soft floor (None: the default): a bench row's
    config (`perf.levers.model_config`), so that the pool steps the same model as an MJX row run
    with that lever."""
    return model_config(floor, solver, iterations=iterations, slots_per_link=slots_per_link)


def _c_pool_rollout_worker(args) -> tuple[float, float, int, int]:
    duration, solver, iterations, floor, slots_per_link = args
    import jax

    from snake_mjx.config import CPGConfig, ObjectiveConfig
    from snake_mjx.control.params import load_params
    from snake_mjx.physics.host_pool import host_pool_for, tactile_host
    from snake_mjx.physics.model import build_model
    from snake_mjx.rollout.reference import cpg_rollout_c

    jax.config.update("jax_platforms", "cpu")
    cfg = c_pool_config(solver, iterations, floor, slots_per_link)
    m, lay = build_model(cfg)
    dt = cfg.sim.timestep
    n_settle = int(round(ObjectiveConfig().settle_time / dt))
    n = int(round(duration / dt))
    pool = host_pool_for(lay, cfg.floor, cfg.robot)
    timing = {}
    t0 = time.perf_counter()
    params = load_params(TABLE1_SOFT if floor == "soft" else TABLE1_HARD)
    cpg_rollout_c(cfg, m, lay, params, jax.random.PRNGKey(0), CPGConfig(), n_settle, n,
                  pool=pool, sensor=tactile_host, timing=timing)
    return time.perf_counter() - t0, timing["mujoco_s"], n_settle + n, m.nv


def bench_c_pool_rollout(duration: float, processes: int, solver: str = "Newton", iterations: int = 4,
                         floor: str = "soft", slots_per_link: int | None = None) -> dict:
    """Rollouts of T = `duration` (settling included, timed whole, not scaled) of the MJX model's
    own MJCF in plain MuJoCo (on the soft floor the near-robot floor, `slots_per_link` slots a
    link: `c_pool_config`), one process per core; with the share of the time MuJoCo's own calls
    took (the rest: the host pool, the CPG, the sensors' numpy and Python)."""
    cfg = c_pool_config(solver, iterations, floor, slots_per_link)
    ctx = mp.get_context("spawn")
    with ctx.Pool(processes) as pool:
        res = pool.map(_c_pool_rollout_worker, [(duration, solver, iterations, floor, slots_per_link)] * processes)
    secs = np.array([r[0] for r in res])
    return {"engine": "mujoco-c-pool-rollout", "floor": floor,
            "model": "near-robot block pool" if floor == "soft" else "same MJCF",
            "slots_per_link": levers_of(cfg)["slots_per_link"], "nv": res[0][3],
            "solver": solver, "iterations": iterations, "processes": processes,
            "duration": duration, "steps": res[0][2], "s_per_rollout": float(secs.mean()),
            "rollouts_per_s": float(processes / secs.mean()),
            "env_steps_per_s": float(processes * res[0][2] / secs.mean()),
            "mujoco_share": float(np.mean([r[1] / r[0] for r in res]))}


MOTION_STEPS = 1000  # the 2 s check at dt 2 ms


@functools.lru_cache(maxsize=2)
def motion_reference(floor: str = "soft") -> tuple[np.ndarray, np.ndarray]:
    """(com, tactile) of the 2 s scripted sidewinding pattern that every solver setting's check
    compares with, stepped once per process: on the soft floor the full static field (plain
    MuJoCo, the package's numerics), on the hard floor the same MJCF at the package's solver
    setting."""
    from snake_mjx.config import FloorConfig, ModelConfig
    from snake_mjx.control.scripted import sidewinding_targets
    from snake_mjx.physics.reference import MOTION_FIELD, run_targets_c, run_targets_pool_c

    targets = sidewinding_targets(MOTION_STEPS, ModelConfig().sim.timestep)
    if floor == "soft":
        return run_targets_c(ModelConfig(), targets, **MOTION_FIELD)[:2]
    return run_targets_pool_c(ModelConfig(floor=FloorConfig(kind=floor)), targets)[:2]


def c_pool_fidelity(solver: str, iterations: int, floor: str = "soft", slots_per_link: int | None = None) -> dict:
    """The 2 s check of the floor's MJCF in plain MuJoCo under this solver setting against
    `motion_reference(floor)`: `physics.reference.motion_fidelity` of the scripted sidewinding
    pattern; `passes` when the COM stays within 10% of its path, the smoothed tactile signals
    correlate >= 0.9, every link's mean s_i is within 10% and (soft floor) the pool neither
    overflows nor takes in a touched cell (tests/test_floor.py's bounds)."""
    from snake_mjx.config import ModelConfig
    from snake_mjx.control.scripted import sidewinding_targets
    from snake_mjx.physics.reference import motion_fidelity, run_targets_pool_c

    targets = sidewinding_targets(MOTION_STEPS, ModelConfig().sim.timestep)
    pools = []
    cfg = c_pool_config(solver, iterations, floor, slots_per_link)
    com, tac, *_ = run_targets_pool_c(cfg, targets, pools)
    fid = motion_fidelity(com, tac, *motion_reference(floor))
    overflow = pools[0].overflow if pools else 0
    entered = pools[0].entered_in_contact if pools else 0
    return {"engine": "mujoco-c-pool-fidelity", "floor": floor, "solver": solver, "iterations": iterations,
            "slots_per_link": levers_of(cfg)["slots_per_link"], **fid, "pool_overflow": overflow, "entered_in_contact": entered,
            "passes": (fid["com_deviation_over_path"] < 0.10 and fid["min_tactile_corr"] >= 0.9
                       and fid["max_mean_tactile_error"] < 0.10 and overflow == 0 and entered == 0)}
