"""Scores of a fixed parameter set: `runs` rollouts from perturbed initial CPG states in one batch
(the paper's validation runs, Sec. 5.2), with progress while it runs."""

from __future__ import annotations

import time

import numpy as np

from snake_mjx.config.files import ConfigError
from snake_mjx.control.params import params_to_dict

FIELDS = ("f", "V", "P", "displacement", "W")
MODEL_SECTIONS = ("robot", "servo", "floor", "sim")  # what --set may change


def model_config(floor: str, overrides: dict | None = None):
    """The ModelConfig of `floor` (the package defaults) with `overrides` ({section: {key: value}},
    model sections only; the floor's kind is `floor`) applied and checked as a config file's are."""
    from snake_mjx.config import FloorConfig, ModelConfig, SearchConfig
    from snake_mjx.config.files import apply

    overrides = overrides or {}
    other = sorted(set(overrides) - set(MODEL_SECTIONS))
    if other:
        raise ConfigError(f"--set changes the model only ({', '.join(MODEL_SECTIONS)}), not [{other[0]}]")
    if "kind" in overrides.get("floor", {}):
        raise ConfigError("the floor's kind is --floor's, not floor.kind")
    cfg = apply(SearchConfig(floor=FloorConfig(kind=floor)), overrides)
    return ModelConfig(robot=cfg.robot, servo=cfg.servo, floor=cfg.floor, sim=cfg.sim)


def evaluate(floor: str, params: np.ndarray, *, runs: int = 5, seed: int = 0, duration: float = 30.0,
             feedback: bool = True, progress_every: float = 1.0, log=None,
             model_overrides: dict | None = None) -> dict:
    """f, V, P, |d|, W of `runs` rollouts of `params` (one batch), with `log(line)` told the
    simulated time reached every `progress_every` s of it (segments of one device call each), on
    the floor's default model changed by `model_overrides` (`model_config`)."""
    import jax
    import jax.numpy as jnp

    from snake_mjx.config import ObjectiveConfig
    from snake_mjx.rollout.loop import Rollout
    from snake_mjx.physics.sim import Simulator

    sim = Simulator(model_config(floor, model_overrides))
    ro = Rollout(sim, objective=ObjectiveConfig(duration=duration))
    keys = jax.random.split(jax.random.PRNGKey(seed), runs)
    batch = jnp.broadcast_to(jnp.asarray(params), (runs, params.size))
    t0 = time.perf_counter()

    first: list[tuple[int, float]] = []  # (steps, time) when the first segment (with its compiles) ended

    def on_segment(done: int, total: int) -> None:
        if log is None:
            return
        spent = time.perf_counter() - t0
        line = f"t = {done * ro.dt:7.2f} / {total * ro.dt:g} s simulated, {spent:7.1f} s elapsed"
        if not first:
            first.append((done, spent))
            line += " (compiles included)"
        elif done > first[0][0]:  # the rate of the segments after the first, which compile nothing new
            rate = (spent - first[0][1]) / (done - first[0][0])
            line += f", ~{rate * (total - done):.0f} s left"
        log(line)

    if log is not None:  # the progress lines count the settling before t = 0 too
        log(f"{runs} runs: {ro.n_settle * ro.dt:g} s of settling, then T = {duration:g} s")
    segment_steps = max(1, int(round(progress_every / ro.dt)))
    score = ro.population_in_segments(batch, keys, feedback=feedback, segment_steps=segment_steps,
                                      on_segment=on_segment)
    score = jax.device_get(score)
    seconds = time.perf_counter() - t0
    rows = [{k: float(getattr(score, k)[i]) for k in FIELDS} | {"diverged": bool(score.diverged[i]),
                                                         "contact_overflow": bool(score.contact_overflow[i]),
                                                         "nonfinite": bool(score.nonfinite[i])}
            for i in range(runs)]
    ok = [r for r in rows if not r["diverged"]]
    mean = {k: float(np.mean([r[k] for r in ok])) if ok else None for k in FIELDS}
    std = {k: float(np.std([r[k] for r in ok])) if ok else None for k in FIELDS}
    return {"floor": floor, "feedback": feedback, "duration": duration, "seed": seed,
            "params": params_to_dict(params), "model_overrides": model_overrides or {},
            "runs": rows, "mean": mean, "std": std,
            "device": str(jax.devices()[0]), "seconds": seconds}
