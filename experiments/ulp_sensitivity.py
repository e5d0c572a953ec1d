"""How far one float32 ulp of the CPG weights moves a rollout's score (docs/scaling.md).

The population a search scores first (generation 0 of `--seed`'s GA, the perturbation keys the
search uses), scored once as it is and again with every weight scaled by 1 + k * 2^-23 (k ulps,
k = 1, 2, -1); prints and appends one JSON line with each member's relative change of P and f.
Rounding differs between any two compiles of a rollout (another batch layout, another device
count, another surrounding program), and this says how much such a difference can grow: on the
hard floor, open loop, one ulp moved a member's P by 1.5e-3 within 0.1 s. A test that compares
two programs' scores cannot ask for less than this. CPU, a few minutes:

    python experiments/ulp_sensitivity.py --floor hard --duration 0.1 --no-feedback
"""

from __future__ import annotations

import snake_mjx  # noqa: F401  (XLA flags before jax)

import argparse
import json
import time

import jax
import jax.numpy as jnp
import numpy as np

from snake_mjx.optim import engine
from snake_mjx import cli, search
from snake_mjx.physics.floor import floor_set

ULP = 2.0 ** -23  # float32's relative spacing at 1
STEPS = (1, 2, -1)


def main(argv=None) -> None:
    p = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument("--floor", default="hard", choices=("hard", "soft"))
    p.add_argument("--duration", type=float, default=0.1, help="T in s (after the settling)")
    p.add_argument("--population", type=int, default=6)
    p.add_argument("--seed", type=int, default=0, help="the GA seed whose generation 0 is scored")
    p.add_argument("--no-feedback", action="store_true")
    p.add_argument("--out", default="experiments/results/ulp_sensitivity.jsonl")
    a = p.parse_args(argv)
    flags = ["--floor", a.floor, "--population", str(a.population), "--duration", str(a.duration),
             "--seed", str(a.seed), "--out", "/nonexistent"] + (["--no-feedback"] if a.no_feedback else [])
    cfg = cli.resolve(search.parser().parse_args(flags), check=False)
    seeds = [cfg.run.seed]
    state = engine.init(seeds, cfg.ga)
    params, keys = (x[0] for x in engine.generation_inputs(state, cfg.ga, engine.eval_keys(seeds)))
    floors = jax.tree.map(lambda x: jnp.broadcast_to(x, (cfg.ga.population,)),
                          floor_set(cfg.floor, cfg.robot, cfg.run.floor_E, cfg.run.floor_friction))
    fn = engine.flat_population(cfg.model, cfg.cpg, cfg.objective, cfg.run.feedback)  # the search's

    t0 = time.time()
    base = jax.device_get(fn(params, keys, floors))
    row = {"floor": a.floor, "duration": a.duration, "feedback": cfg.run.feedback, "seed": a.seed,
           "P": np.asarray(base.P).tolist(), "f": np.asarray(base.f).tolist(), "ulps": {}}
    for k in STEPS:
        moved = jax.device_get(fn(params * (1 + k * ULP), keys, floors))
        row["ulps"][str(k)] = {
            "rel_dP": np.abs(np.asarray(moved.P) / np.asarray(base.P) - 1).tolist(),
            "rel_df": np.abs(np.asarray(moved.f) / np.asarray(base.f) - 1).tolist()}
    row["max_rel_dP"] = max(max(v["rel_dP"]) for v in row["ulps"].values())
    row["max_rel_df"] = max(max(v["rel_df"]) for v in row["ulps"].values())
    row["seconds"] = time.time() - t0
    print(f"{a.floor} floor, T = {a.duration:g} s, feedback {'on' if cfg.run.feedback else 'off'}: "
          f"one or two ulps of every weight move P by up to {row['max_rel_dP']:.2g} "
          f"and f by up to {row['max_rel_df']:.2g} (relative, {cfg.ga.population} members)")
    print(json.dumps(row))
    with open(a.out, "a") as f:
        f.write(json.dumps(row) + "\n")


if __name__ == "__main__":
    main()
