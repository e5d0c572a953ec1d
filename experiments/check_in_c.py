"""A validation condition on the hard floor re-run in plain MuJoCo (C), float64 CPG, same keys.

Answers "is what MJX did with these parameters a property of the model or of MJX?": the same
robot, servo, settle, sensors and CPG equations (`rollout.reference.cpg_rollout_c`), started from the
same seeded CPG perturbations as `validate.py` (PRNGKey(2023) split into --runs), and, beside
each run, the MJX row of experiments/results/validation.csv when there is one. Prints per run the
displacement |d|, V, P and f, and, over the run's last second, the largest joint angle and the
middle link's angular velocity about its own axis (a straight body rolling like a log shows
joints at 0 and a steady spin), and writes them as JSON.

On the hard floor with feedback on, two simulators part ways within a fraction of a second (the
rigid chain's contact forces are nearly indeterminate; README "Known limits"), so compare the
distribution over runs, not run by run. A run in which MuJoCo went unstable (and would have
reset itself to the start) is recorded as diverged, with no f.

    python experiments/check_in_c.py --params experiments/results/search_hard/run_2/best.json \\
        --label beta --duration 5 --out experiments/results/check_in_c_beta_hard.json
"""

from __future__ import annotations

import snake_mjx  # noqa: F401

import argparse
import csv
import json
import sys
import time
from pathlib import Path

import numpy as np

from snake_mjx.config import FloorConfig
from snake_mjx.control.params import load_params

RESULTS = Path(__file__).resolve().parent / "results"
LINKS_EVERY = 25  # steps between the link positions kept for the travel angle and --top-view


def mjx_rows(label: str, floor: str = "hard") -> dict[int, dict]:
    path = RESULTS / "validation.csv"
    if not path.exists():
        return {}
    with open(path) as f:
        return {int(r["run"]): r for r in csv.DictReader(f) if r["params"] == label and r["floor"] == floor}


def main(argv=None) -> int:
    p = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument("--params", type=Path, required=True)
    p.add_argument("--label", default=None, help="validation.csv's name for these parameters")
    p.add_argument("--no-feedback", action="store_true")
    p.add_argument("--duration", type=float, default=5.0)
    p.add_argument("--runs", type=int, default=5)
    p.add_argument("--condim", type=int, choices=(3, 4, 6), default=3,
                   help="FloorConfig.condim of the floor contacts: 4 adds torsional, 6 also rolling "
                        "friction (validation.csv's MJX rows ran with 3)")
    p.add_argument("--rolling-friction", type=float, default=FloorConfig.rolling_friction,
                   help="FloorConfig.rolling_friction in m, used with --condim 6")
    p.add_argument("--out", type=Path)
    p.add_argument("--top-view", type=Path, help="PNG: run 0's links seen from above every second")
    a = p.parse_args(argv)
    import jax

    from snake_mjx.viz import plots
    from snake_mjx.config import CPGConfig, ModelConfig, ObjectiveConfig
    from snake_mjx.rollout.objective import power, score
    from snake_mjx.physics.reference import Diverged
    from snake_mjx.rollout.reference import cpg_rollout_c
    from snake_mjx.physics.sim import Simulator

    cfg = ModelConfig(floor=FloorConfig(kind="hard", condim=a.condim, rolling_friction=a.rolling_friction))
    obj = ObjectiveConfig(duration=a.duration)
    sim = Simulator(cfg)
    contacts = {k: getattr(cfg.floor, k) for k in ("condim", "torsional_friction", "rolling_friction")}
    dt = cfg.sim.timestep
    n_steps, n_settle = int(round(obj.duration / dt)), int(round(obj.settle_time / dt))
    params = load_params(a.params)
    keys = jax.random.split(jax.random.PRNGKey(2023), a.runs)  # validate.py's keys
    ref = mjx_rows(a.label, "hard") if a.label and a.condim == 3 else {}  # MJX ran condim 3
    runs = []
    lay, middle = sim.layout, sim.layout.link_body[sim.layout.n_links // 2]
    last_s = int(round(1.0 / dt))
    for r, key in enumerate(keys):
        t0 = time.perf_counter()
        per_step, links = [], []  # |joint angle| max, the middle link's spin about its own axis

        def observe(d, per_step=per_step, links=links):
            axis = d.xmat[middle].reshape(3, 3)[:, 0]
            per_step.append((np.abs(d.qpos[lay.joint_qpos]).max(), float(d.cvel[middle][:3] @ axis)))
            if len(per_step) % LINKS_EVERY == 0:
                links.append(d.xipos[lay.link_body].copy())

        try:
            com, tau, com0 = cpg_rollout_c(cfg, sim.mj_model, lay, params, key, CPGConfig(),
                                           n_settle, n_steps, feedback=not a.no_feedback, on_step=observe)
        except Diverged as e:  # MuJoCo reset the run: no f (MJX would score it inf)
            runs.append({"run": r, "diverged_at_s": e.time_s, "f": None, "error": str(e),
                         "seconds": time.perf_counter() - t0})
            print(f"run {r}: C diverged: {e}", flush=True)
            continue
        late, links = np.array(per_step[-last_s:]), np.array(links)
        # direction of travel against the body's mean axis (tail -> head, averaged over the run):
        # ~0 deg crawls along the body (undulation), towards 90 deg sideways (sidewinding, rolling)
        travel, body = com[-1, :2] - com0[:2], (links[:, 0, :2] - links[:, -1, :2]).mean(0)
        cosine = abs(travel @ body) / (np.linalg.norm(travel) * np.linalg.norm(body) + 1e-12)
        work = np.sum(np.asarray(power(tau, obj))) * dt
        s = score(com0, com[-1], work, False, obj)  # Eqs. 4-8, as the rollout scores it
        disp, V, P, f = (float(x) for x in (s.displacement, s.V, s.P, s.f))
        row = {"run": r, "displacement": disp, "V": V, "P": P, "f": f,
               "last_second_max_joint_deg": float(np.degrees(late[:, 0].max())),
               "last_second_axial_spin_rad_s": float(late[:, 1].mean()),
               "travel_to_body_axis_deg": float(np.degrees(np.arccos(min(cosine, 1.0)))),
               "seconds": time.perf_counter() - t0}
        if r in ref:
            row["mjx"] = {k: float(ref[r][k]) for k in ("displacement", "V", "P", "f")}
        runs.append(row)
        if r == 0 and a.top_view:
            plots.top_view(links, LINKS_EVERY * dt, a.top_view, f"{a.label or a.params} in plain MuJoCo, "
                           f"run 0 (condim {a.condim}): {disp:.2f} m in {a.duration:g} s")
        mj = f"   MJX |d| {row['mjx']['displacement']:.3f} m  P {row['mjx']['P']:6.1f} W" if "mjx" in row else ""
        print(f"run {r}: C |d| {disp:.3f} m  V {V:.4f} m/s  P {P:6.1f} W  f {f:10.1f}  last 1 s: joints "
              f"<= {row['last_second_max_joint_deg']:.2f} deg, spin about the body axis "
              f"{row['last_second_axial_spin_rad_s']:+.2f} rad/s; travel at {row['travel_to_body_axis_deg']:.0f} deg "
              f"to the body axis{mj}", flush=True)
    if a.out:
        a.out.write_text(json.dumps({"params": str(a.params), "label": a.label, "floor": "hard",
                                     "feedback": not a.no_feedback, "duration": a.duration, "contacts": contacts,
                                     "runs": runs}, indent=2) + "\n")
    return 0


if __name__ == "__main__":
    sys.exit(main())
