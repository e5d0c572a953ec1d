"""Which of `bench --rollouts`' random genomes diverge in a T = 30 s soft rollout, in chunks on the
CPU, and whether a diverged one diverges alone (at dt 8 ms one of the 256 diverged on an H200;
docs/performance.md).

    python experiments/divergence_check.py --timestep 0.008 --line-search exact --out FILE.json
    python experiments/divergence_check.py --timestep 0.008 --member 234 --line-search zoom ...

The genomes are bench_rollout's (`bench.random_genomes`: uniform in the GA's gene bounds, key 0), the
model its (cap 256, arrow). Each chunk is one batched device call; the file is rewritten after
each, so a long run can be read while it goes (256 at dt 8 ms: ~45 min on the 2-core CPU)."""

import argparse
import json
import os
import time

os.environ.setdefault("XLA_FLAGS", "--xla_cpu_use_fusion_emitters=false")

import jax  # noqa: E402
import numpy as np  # noqa: E402

from snake_mjx.perf import levers, throughput  # noqa: E402
from snake_mjx.config import ObjectiveConfig  # noqa: E402
from snake_mjx.rollout.loop import Rollout  # noqa: E402
from snake_mjx.physics.sim import Simulator  # noqa: E402


def main():
    p = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument("--timestep", type=float, default=0.008)
    p.add_argument("--line-search", default="exact", choices=("zoom", "exact", "exact_fused"))
    p.add_argument("--population", type=int, default=256)
    p.add_argument("--chunk", type=int, default=16, help="members a device call (the batch)")
    p.add_argument("--member", type=int, action="append", help="only these members, each alone")
    p.add_argument("--duration", type=float, default=30.0)
    p.add_argument("--out", required=True)
    a = p.parse_args()
    params, keys = throughput.random_genomes(a.population)
    cfg = levers.model_config("soft", "Newton", max_contact_points=256, newton_hessian="arrow",
                              line_search=a.line_search, timestep=a.timestep)
    ro = Rollout(Simulator(cfg), objective=ObjectiveConfig(duration=a.duration))
    run = jax.jit(lambda p, k: ro.population(p, k))
    groups = [[m] for m in a.member] if a.member else [list(range(i, min(i + a.chunk, a.population)))
                                                        for i in range(0, a.population, a.chunk)]
    out = {"timestep": a.timestep, "line_search": a.line_search, "duration": a.duration,
           "batch": 1 if a.member else a.chunk, "members": []}
    for group in groups:
        t0 = time.perf_counter()
        score = jax.block_until_ready(run(params[np.array(group)], keys[np.array(group)]))
        for j, m in enumerate(group):
            out["members"].append({"member": m, "diverged": bool(score.nonfinite[j]), "f": float(score.f[j]),
                                   "V": float(score.V[j]), "P": float(score.P[j]),
                                   "params": np.asarray(params[m]).round(6).tolist()})
        out["diverged"] = [r["member"] for r in out["members"] if r["diverged"]]
        print(f"members {group[0]}..{group[-1]}: {time.perf_counter() - t0:.0f} s, diverged so far "
              f"{out['diverged']}", flush=True)
        with open(a.out, "w") as f:
            json.dump(out, f, indent=1)


if __name__ == "__main__":
    main()
