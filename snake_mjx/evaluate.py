"""`python -m snake_mjx.evaluate`: f, V, P of given CPG parameters on a floor (Sec. 5.2).

Runs `--runs` rollouts at once (one batched device call), each from a seeded perturbation of the
initial CPG state, as the paper's five validation runs per condition; prints one line per run
and the mean and standard deviation, and writes them as JSON with `--out`. Progress (simulated
time reached, elapsed, what is left) goes to stderr every `--progress-every` s of simulated time.

    python -m snake_mjx.evaluate --floor soft --params table1_soft

`--set section.key=value` changes the model ([robot], [servo], [floor], [sim] of a search config,
e.g. `--set sim.timestep=0.004 --set sim.iterations=2`): to score a gait under the model a search
ran with, or what a speed lever does to a found gait's f.
"""

from __future__ import annotations

import snake_mjx  # noqa: F401  (XLA flags before jax)

import json
import sys
from pathlib import Path

import numpy as np

from snake_mjx import cli
from snake_mjx.config import GAConfig
from snake_mjx.config.files import ConfigError, parse_assignments
from snake_mjx.control.params import PAPER_SETS, ParamsError, load_params
from snake_mjx.rollout.evaluate import evaluate, model_config


def range_warnings(params: np.ndarray) -> list[str]:
    """One line per parameter outside the range the search explores (Sec. 4.2's W in [0, 2],
    F in [-0.2, 0.2]; `ga.internal_low`/`internal_high` for the internal ones): such a set still
    runs, but no search could have found it."""
    from snake_mjx.control.cpg import INTERNAL_NAMES, PARAM_NAMES
    from snake_mjx.optim.ga import gene_bounds

    low, high = gene_bounds(GAConfig(internal_genes=params.size > len(PARAM_NAMES)))
    names = PARAM_NAMES + INTERNAL_NAMES
    return [f"{names[i]} = {params[i]:g} is outside the search's range [{low[i]:g}, {high[i]:g}]"
            for i in range(params.size) if not low[i] <= params[i] <= high[i]]


def main(argv=None) -> int:
    p = cli.parser("python -m snake_mjx.evaluate", __doc__)
    p.add_argument("--floor", choices=("soft", "hard"), required=True)
    p.add_argument("--params", required=True, help="JSON file with the 10 keys of Table 1 (or a search's best.json), or a set shipped "
                        "with the package: " + ", ".join(PAPER_SETS))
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
        return cli.fail(str(e))
    for line in range_warnings(params):
        print(f"warning: {line}", file=sys.stderr)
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
        flag = ("  non-finite" if r["nonfinite"] else "") + (
            "  lost contacts at the contact cap or a link's block slots (raise --set "
            "sim.max_contact_points=N, 0: no cap, or floor.slots_per_link)"
            if r["contact_overflow"] else "")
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
