"""`python -m snake_mjx.evaluate`: f, V, P of given CPG parameters on a floor (Sec. 5.2).

Runs `--runs` rollouts at once (one batched device call), each from a seeded perturbation of the
initial CPG state, as the paper's five validation runs per condition; prints one line per run
and the mean and standard deviation, and writes them as JSON with `--out`. Progress (simulated
time reached, elapsed, what is left) goes to stderr every `--progress-every` s of simulated time.

    python -m snake_mjx.evaluate --floor soft --params experiments/params/table1_soft.json

`--set section.key=value` changes the model ([robot], [servo], [floor], [sim] of a search config,
e.g. `--set sim.timestep=0.004 --set sim.iterations=2`): to score a gait under the model a search
ran with, or what a speed lever does to a found gait's f.
"""

from __future__ import annotations

import snake_mjx  # noqa: F401  (XLA flags before jax)

import argparse
import json
import sys
import time
from pathlib import Path

import numpy as np

from snake_mjx.config.files import ConfigError, parse_assignments
from snake_mjx.control.params import ParamsError, load_params, params_to_dict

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
    rows = [{k: float(getattr(score, k)[i]) for k in FIELDS} | {"diverged": bool(score.diverged[i])}
            for i in range(runs)]
    ok = [r for r in rows if not r["diverged"]]
    mean = {k: float(np.mean([r[k] for r in ok])) if ok else None for k in FIELDS}
    std = {k: float(np.std([r[k] for r in ok])) if ok else None for k in FIELDS}
    return {"floor": floor, "feedback": feedback, "duration": duration, "seed": seed,
            "params": params_to_dict(params), "model_overrides": model_overrides or {},
            "runs": rows, "mean": mean, "std": std,
            "device": str(jax.devices()[0]), "seconds": seconds}


def main(argv=None) -> int:
    p = argparse.ArgumentParser(prog="python -m snake_mjx.evaluate", description=__doc__,
                                formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument("--floor", choices=("soft", "hard"), required=True)
    p.add_argument("--params", required=True, help="JSON file with the 10 keys of Table 1")
    p.add_argument("--no-feedback", action="store_true", help="cut the tactile feedback (alpha', beta')")
    p.add_argument("--duration", type=float, default=30.0, help="T in seconds (default 30, Sec. 5.1)")
    p.add_argument("--runs", type=int, default=5, help="runs with perturbed initial CPG states (default 5)")
    p.add_argument("--seed", type=int, default=0)
    p.add_argument("--out", help="write the results as JSON here")
    p.add_argument("--progress-every", type=float, default=1.0, metavar="S",
                   help="report progress on stderr every S s of simulated time (default 1)")
    p.add_argument("--set", action="append", default=[], metavar="SECTION.KEY=VALUE",
                   help="change the model, e.g. --set sim.timestep=0.004 (robot, servo, floor, sim; "
                        "repeatable)")
    a = p.parse_args(argv)
    if a.runs < 1:
        p.error("--runs must be at least 1")
    if not a.duration > 0:
        p.error("--duration must be positive")
    if not a.progress_every > 0:
        p.error("--progress-every must be positive")
    try:
        params = load_params(a.params)
        overrides = parse_assignments(a.set)
        model_config(a.floor, overrides)  # bad values fail here, before anything compiles
    except (ParamsError, ConfigError) as e:
        print(f"error: {e}", file=sys.stderr)
        return 2
    res = evaluate(a.floor, params, runs=a.runs, seed=a.seed, duration=a.duration,
                   feedback=not a.no_feedback, progress_every=a.progress_every,
                   log=lambda line: print(line, file=sys.stderr, flush=True),
                   model_overrides=overrides)
    changed = ", ".join(a.set)
    print(f"{a.params} on the {a.floor} floor{f' ({changed})' if changed else ''}, feedback "
          f"{'off' if a.no_feedback else 'on'}, T = {a.duration:g} s, {a.runs} runs "
          f"({res['seconds']:.1f} s on {res['device']})")
    print(f"{'run':>4} {'f':>10} {'V m/s':>9} {'P W':>9} {'|d| m':>8}")
    for i, r in enumerate(res["runs"]):
        flag = "  diverged" if r["diverged"] else ""
        print(f"{i:4d} {r['f']:10.2f} {r['V']:9.4f} {r['P']:9.2f} {r['displacement']:8.3f}{flag}")
    m, s = res["mean"], res["std"]
    if m["f"] is not None:
        print(f"mean {m['f']:10.2f} {m['V']:9.4f} {m['P']:9.2f} {m['displacement']:8.3f}")
        print(f" std {s['f']:10.2f} {s['V']:9.4f} {s['P']:9.2f} {s['displacement']:8.3f}")
    if a.out:
        Path(a.out).write_text(json.dumps(res, indent=2))
        print(f"wrote {a.out}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
