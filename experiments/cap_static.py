"""What MJX's contact cap costs when the robot lies flat: the static sinkage.

`lever_fidelity.py` cleared the cap of 160 on 2 s of scripted sidewinding, where at most ~140 of
the 540 block contacts touch at once. A straight robot at rest presses more (201 at the paper's
E = 8.75e3 Pa), so a cap below that drops contacts and the robot sinks deeper than on the full
field. For each (cap, E): 0.8 s at rest on the near-robot floor in MJX, against plain MuJoCo (C)
on the full static field of real blocks; the sinkage, the contacts pressing at the end, the
support force. CPU is fine: 1-2 minutes a row without the cap on the 2-core CI machine, up to
9 minutes with the cap of 160 (with other jobs running; not a controlled timing).

    python experiments/cap_static.py --out experiments/results/cap_static.json
    python experiments/cap_static.py --rows 256:1e3,384:1e3   # only these; the others are kept
"""

from __future__ import annotations

import snake_mjx  # noqa: F401

import argparse
import json
import sys
import time
from pathlib import Path

import numpy as np

from snake_mjx.config import FloorConfig, ModelConfig, SimConfig
from snake_mjx.physics.reference import run_targets_c
from snake_mjx.physics.sim import ChunkRunner, Simulator

REST_STEPS = 400  # 0.8 s at dt = 2 ms: blocks (12 ms) and robot at rest long before
ROWS = [(0, 8.75e3), (160, 8.75e3), (256, 8.75e3), (0, 1e3), (160, 1e3), (256, 1e3), (384, 1e3)]


def sinkage(cfg: ModelConfig, com_z: float) -> float:
    return cfg.floor.surface_height + cfg.robot.radius - com_z


def mjx_at_rest(cap: int, E: float) -> dict:
    cfg = ModelConfig(floor=FloorConfig(youngs_modulus=E),  # MJX's dense solve, as measured
                      sim=SimConfig(max_contact_points=cap, newton_hessian="dense"))
    sim = Simulator(cfg)
    mx = sim.model_for(sim.default_params)
    t0 = time.perf_counter()
    runner = ChunkRunner(sim, 200)
    state, tr = runner.run(mx, runner.init(mx), np.zeros((REST_STEPS, 14), np.float32))
    dist = np.asarray(state.data._impl.contact.dist)
    return {"cap": cap, "E": E, "sinkage_m": float(sinkage(cfg, tr.com[-1, 2])),
            "contacts_kept": int(dist.size), "contacts_pressing": int((dist < 0).sum()),
            "support_N": float(tr.support_force[-50:].mean()), "pool_overflow": int(state.pool.overflow),
            "cpu_s_incl_compile": time.perf_counter() - t0}


def main(argv=None) -> int:
    p = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument("--out", default="experiments/results/cap_static.json")
    p.add_argument("--rows", default="", help="CAP:E,... to run only these, keeping --out's other rows")
    a = p.parse_args(argv)
    todo = [(int(c), float(e)) for c, e in (x.split(":") for x in a.rows.split(",") if x)] or ROWS
    rows = [r for r in (json.loads(Path(a.out).read_text()) if a.rows and Path(a.out).exists() else [])
            if (r["cap"], r["E"]) not in todo]
    reference = {r["E"]: r["full_field_sinkage_m"] for r in rows}
    for cap, E in todo:
        if E not in reference:
            cfg = ModelConfig(floor=FloorConfig(youngs_modulus=E))
            com, *_ = run_targets_c(cfg, np.zeros((REST_STEPS, 14), np.float32))
            reference[E] = float(sinkage(cfg, com[-1, 2]))
        row = mjx_at_rest(cap, E)
        row["full_field_sinkage_m"] = reference[E]
        row["sinkage_error"] = row["sinkage_m"] / reference[E] - 1
        rows.append(row)
        rows.sort(key=lambda r: (-r["E"], r["cap"]))
        print(json.dumps(row), flush=True)
        Path(a.out).parent.mkdir(parents=True, exist_ok=True)
        Path(a.out).write_text(json.dumps(rows, indent=2) + "\n")
    print("\n| cap | E (Pa) | contacts pressing | sinkage (mm) | full field (mm) | error |")
    print("| ---: | ---: | ---: | ---: | ---: | ---: |")
    for r in rows:
        print(f"| {r['cap'] or 'none'} | {r['E']:g} | {r['contacts_pressing']} | {r['sinkage_m'] * 1e3:.2f} | "
              f"{r['full_field_sinkage_m'] * 1e3:.2f} | {r['sinkage_error']:+.1%} |")
    return 0


if __name__ == "__main__":
    sys.exit(main())
