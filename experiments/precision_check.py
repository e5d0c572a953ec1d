"""The first generation of a search under the matmul precision in JAX_DEFAULT_MATMUL_PRECISION.

Found on the first H100 run (2026-12-13): the hard-floor search of experiments/configs/
repro_hard.toml diverged in 63-64 of 64 individuals per seed in its first generation under JAX's
GPU default (TensorFloat-32 products), where the same search on CPU (float32) diverges in none.
This evaluates exactly that generation (engine.make_generation of the search's seeds) and writes
per-seed best f, mean f, diverged count and the wall time, so runs under different precisions
can be set side by side:

    JAX_DEFAULT_MATMUL_PRECISION=default python experiments/precision_check.py --out a.json
    JAX_DEFAULT_MATMUL_PRECISION=highest python experiments/precision_check.py --out b.json
"""

from __future__ import annotations

import snake_mjx  # noqa: F401  (sets the precision default before jax is imported)

import argparse
import json
import os
import sys
import time
from pathlib import Path

import numpy as np

from snake_mjx.config.files import load

CONFIG = Path(__file__).resolve().parent / "configs" / "repro_hard.toml"


def main(argv=None) -> int:
    p = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument("--config", type=Path, default=CONFIG)
    p.add_argument("--runs", type=int, default=3, help="seeds 0..runs-1, as search_floor.sh")
    p.add_argument("--out", type=Path, required=True)
    a = p.parse_args(argv)
    import jax

    from snake_mjx.optim import engine, sharding

    cfg = load(a.config)
    seeds = tuple(range(a.runs))
    step = engine.make_generation(cfg.ga, engine.rollout_objective(cfg), seeds)
    state = sharding.replicate(engine.init(list(seeds), cfg.ga))
    t0 = time.perf_counter()
    _, rows = jax.device_get(step(state))
    seconds = time.perf_counter() - t0
    rows = np.asarray(rows)
    record = {
        "precision": str(jax.config.jax_default_matmul_precision),
        "env": os.environ.get("JAX_DEFAULT_MATMUL_PRECISION"),
        "device": str(jax.devices()[0].device_kind), "config": str(a.config.name),
        "population": cfg.ga.population, "duration": cfg.objective.duration,
        "first_call_s": seconds,
        "per_seed": [{"seed": s, "best_f": float(r[1]), "mean_f": float(r[2]), "best_V": float(r[4]),
                      "best_P": float(r[5]), "diverged": int(r[6])} for s, r in zip(seeds, rows)],
    }
    a.out.parent.mkdir(parents=True, exist_ok=True)
    a.out.write_text(json.dumps(record, indent=2) + "\n")
    print(json.dumps(record), flush=True)
    return 0


if __name__ == "__main__":
    sys.exit(main())
