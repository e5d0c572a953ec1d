"""How much an individual's f depends on the batch it runs in (`[sim] solver`, docs/configuration.md).

1 s on the soft floor with feedback on: 8 individuals (the paper's soft set and 7 perturbed by
20% per gene) in one batch, and the first 4 again each alone; appends one JSON line with the
relative f differences. Rounding differs between the batched and unbatched programs and the
closed loop amplifies it, so this measures a solver's sensitivity, not a bug. CPU, minutes:

    python experiments/batch_sensitivity.py --solver CG --iterations 8 --cap 160
"""

from __future__ import annotations

import snake_mjx  # noqa: F401  (XLA flags before jax)

import argparse
import json
import time
from pathlib import Path

import jax
import jax.numpy as jnp

from snake_mjx.config import FloorConfig, ModelConfig, ObjectiveConfig, SimConfig
from snake_mjx.control.params import load_params
from snake_mjx.rollout.loop import Rollout
from snake_mjx.physics.sim import Simulator

PAPER_SOFT = "table1_soft"


def main(argv=None) -> None:
    p = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument("--solver", default="Newton")
    p.add_argument("--iterations", type=int, default=4)
    p.add_argument("--cap", type=int, default=160, help="max_contact_points")
    p.add_argument("--newton-hessian", default="dense", help="dense (MJX) or arrow (newton.py)")
    p.add_argument("--out", default="experiments/results/batch_sensitivity.jsonl")
    a = p.parse_args(argv)
    cfg = ModelConfig(floor=FloorConfig(kind="soft", slots_overflow="scored"),
                      sim=SimConfig(solver=a.solver, iterations=a.iterations, max_contact_points=a.cap,
                                    newton_hessian=a.newton_hessian,
                                    # scored as simulated at the cap and the slots, as when it
                                    # was measured
                                    cap_overflow="scored"))
    ro = Rollout(Simulator(cfg), objective=ObjectiveConfig(duration=1.0))
    paper = jnp.asarray(load_params(PAPER_SOFT), jnp.float32)
    scale = 1 + 0.2 * jax.random.normal(jax.random.PRNGKey(1), (8, 10))
    params = (paper[None] * scale).at[0].set(paper)
    keys = jax.random.split(jax.random.PRNGKey(5), 8)
    fn = jax.jit(ro.population)
    t0 = time.time()
    batch = fn(params, keys)
    rel = [abs(float(fn(params[i:i + 1], keys[i:i + 1]).f[0]) / float(batch.f[i]) - 1) for i in range(4)]
    row = {"solver": a.solver, "iterations": a.iterations, "cap": a.cap,
           "newton_hessian": a.newton_hessian,
           "f_batch": [float(x) for x in batch.f[:4]], "rel_diff_alone_vs_batch8": rel,
           "seconds": time.time() - t0}
    print(json.dumps(row))
    with open(a.out, "a") as f:
        f.write(json.dumps(row) + "\n")


if __name__ == "__main__":
    main()
