"""What each soft-floor speed lever costs in fidelity (docs/performance.md).

For each configuration: 2 s of the scripted sidewinding pattern on the near-robot floor in MJX
against plain MuJoCo (C) on the full static field (the check of tests/test_floor.py), reporting
the COM deviation as a fraction of the path, the worst per-link correlation of 40 ms-smoothed
tactile signals, the worst error of a link's mean s_i, and the pool's diagnostics. CPU is fine.

    python experiments/lever_fidelity.py --out experiments/results/lever_fidelity.json
"""

from __future__ import annotations

import snake_mjx  # noqa: F401

import argparse
import json
import math
import sys
import time
from pathlib import Path

import numpy as np

from snake_mjx.config import FloorConfig, ModelConfig, SimConfig
from snake_mjx.physics.reference import MOTION_FIELD, motion_fidelity, planar_path_length, run_targets_c
from snake_mjx.control.scripted import sidewinding_targets
from snake_mjx.physics.sim import ChunkRunner, Simulator

LEVERS = {
    # "no cap": every contact (the default before config schema 8; today's default is a cap of 384)
    "default (Newton 4, 36 slots, no cap)": {"sim": {"max_contact_points": 0}},
    "contact cap 160": {"sim": {"max_contact_points": 160}},
    "cap 160 + 24 slots": {"sim": {"max_contact_points": 160}, "floor": {"slots_per_link": 24}},
    "CG 8 + cap 160 + 24 slots": {"sim": {"max_contact_points": 160, "solver": "CG", "iterations": 8},
                                  "floor": {"slots_per_link": 24}},
    # each lever alone and combined, with the caps of 160 and 256
    "contact cap 256": {"sim": {"max_contact_points": 256}},
    "Newton 2 + cap 160": {"sim": {"max_contact_points": 160, "iterations": 2}},
    "Newton 1 + cap 160": {"sim": {"max_contact_points": 160, "iterations": 1}},
    "line search 3 + cap 160": {"sim": {"max_contact_points": 160, "ls_iterations": 3}},
    "elliptic cones + cap 160": {"sim": {"max_contact_points": 160, "cone": "elliptic"}},
    "CG 8 + cap 160": {"sim": {"max_contact_points": 160, "solver": "CG", "iterations": 8}},
    "dt 4 ms + cap 160": {"sim": {"max_contact_points": 160, "timestep": 0.004}},
    "cap 256 + Newton 2 + line search 3": {"sim": {"max_contact_points": 256, "iterations": 2,
                                                    "ls_iterations": 3}},
    "cap 256 + Newton 2 + line search 3 + dt 4 ms": {"sim": {"max_contact_points": 256, "iterations": 2,
                                                              "ls_iterations": 3, "timestep": 0.004}},
    "CG 8 + cap 256": {"sim": {"max_contact_points": 256, "solver": "CG", "iterations": 8}},
    "CG 8 + cap 256 + dt 4 ms": {"sim": {"max_contact_points": 256, "solver": "CG", "iterations": 8,
                                         "timestep": 0.004}},
    # the arrow Newton solve (snake_mjx/solver/newton.py), the same iterates as "dense"
    "arrow Newton (no cap)": {"sim": {"newton_hessian": "arrow", "max_contact_points": 0}},
    "arrow Newton + cap 256": {"sim": {"newton_hessian": "arrow", "max_contact_points": 256}},
    "arrow Newton + cap 256 + Newton 2 + line search 3 + dt 4 ms": {
        "sim": {"newton_hessian": "arrow", "max_contact_points": 256, "iterations": 2,
                "ls_iterations": 3, "timestep": 0.004}},
    # longer timesteps (8 ms halves a generation again; 12 and 16 ms find where the lever ends)
    **{f"arrow Newton + cap 256 + dt {ms} ms": {
        "sim": {"newton_hessian": "arrow", "max_contact_points": 256, "timestep": ms / 1000}}
       for ms in (8, 12, 16)},
    # the exact line search (snake_mjx/solver/linesearch.py), alone and with dt 8 ms
    **{f"arrow Newton + cap 256 + exact line search{dt}": {
        "sim": {"newton_hessian": "arrow", "max_contact_points": 256, "line_search": "exact", **extra}}
       for dt, extra in (("", {}), (" + dt 8 ms", {"timestep": 0.008}))},
    # one Newton iteration fewer at the GPU's defaults (exact search, dt 8 ms): the
    # unrolled loop always runs its cap, so 3 of 4 would cut the solver's kernels by a quarter
    "arrow Newton + cap 256 + exact line search + dt 8 ms + Newton 3": {
        "sim": {"newton_hessian": "arrow", "max_contact_points": 256, "line_search": "exact",
                "timestep": 0.008, "iterations": 3}},
}
STEPS = 1000  # 2 s at dt = 2 ms


def reference(cfg: ModelConfig, targets):
    com, tac, *_ = run_targets_c(cfg, targets, **MOTION_FIELD)
    return com, tac


def compare(cfg: ModelConfig, targets, com_ref, tac_ref, base_dt: float) -> dict:
    """MJX under `cfg` against the reference stepped at `base_dt`; a lever with a timestep k times
    the base's runs every k-th target and is compared at the reference's matching steps."""
    k = int(round(cfg.sim.timestep / base_dt))
    if abs(k * base_dt - cfg.sim.timestep) > 1e-12 or k < 1:
        raise ValueError(f"timestep {cfg.sim.timestep} is not a multiple of {base_dt}")
    sim = Simulator(cfg)
    mx = sim.model_for(sim.default_params)
    targets = targets[k - 1::k]
    runner = ChunkRunner(sim, math.gcd(len(targets), 100))  # 500 steps at dt = 4 ms, 250 at 8, 166 at 12
    t0 = time.perf_counter()
    state, tr = runner.run(mx, runner.init(mx), targets)
    seconds = time.perf_counter() - t0
    return {**motion_fidelity(tr.com, tr.tactile, com_ref, tac_ref, every=k),
            "path_m": planar_path_length(np.asarray(com_ref)[k - 1::k]),
            "pool_overflow": int(state.pool.overflow), "entered_in_contact": int(state.pool.entered_in_contact),
            "cpu_seconds_incl_compile": seconds, "nv": int(sim.mj_model.nv)}


def main(argv=None) -> int:
    p = argparse.ArgumentParser(description=__doc__)
    p.add_argument("--out", default="experiments/results/lever_fidelity.json")
    p.add_argument("--only", help="comma-separated lever names (default: all)")
    a = p.parse_args(argv)
    base = ModelConfig()
    targets = sidewinding_targets(STEPS, base.sim.timestep)
    refs = {}  # the reference uses the lever's friction cone: a cone is a model choice, not a lever of MJX alone
    out = Path(a.out)
    results = json.loads(out.read_text()) if out.exists() else {}  # --only adds to, keeps the rest
    names = a.only.split(",") if a.only else list(LEVERS)
    for name in names:
        lv = LEVERS[name]
        # levers on MJX's own dense Newton step (as they were measured) unless they name the arrow
        sim_kw = {"newton_hessian": "dense", **lv.get("sim", {})}
        cfg = ModelConfig(floor=FloorConfig(**lv.get("floor", {})), sim=SimConfig(**sim_kw))
        cone = cfg.sim.cone
        if cone not in refs:
            refs[cone] = reference(ModelConfig(sim=SimConfig(cone=cone)), targets)
        results[name] = compare(cfg, targets, *refs[cone], base.sim.timestep)
        results[name]["reference_cone"] = cone
        print(name, json.dumps(results[name]), flush=True)
        out.parent.mkdir(parents=True, exist_ok=True)  # after each lever: a long run may be cut
        out.write_text(json.dumps(results, indent=2) + "\n")
    print("\n| lever | COM deviation / path | min tactile corr | max mean-s_i error | overflow |")
    print("| --- | ---: | ---: | ---: | ---: |")
    for name, r in results.items():
        print(f"| {name} | {r['com_deviation_over_path']:.3f} | {r['min_tactile_corr']:.3f} | "
              f"{r['max_mean_tactile_error']:.3f} | {r['pool_overflow']} |")
    return 0


if __name__ == "__main__":
    sys.exit(main())
