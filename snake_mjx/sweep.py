"""`python -m snake_mjx.sweep`: many floors in one batched device program.

Floors are Young's moduli E of the soft floor (Eq. 1: K = S E / L, C = 2 sqrt(M K)) and,
optionally, contact frictions; every combination is one member of a batch axis beside the
population, so changing E or friction never recompiles. The hard floor is a different model (a
plane, no blocks): named `hard` in --E, it runs as a second program.

  --mode evaluate --params FILE.json   f, V, P of fixed parameters on every floor (--runs each)
  --mode evaluate --params sweep.csv   each floor with its own row of a search sweep's sweep.csv
                                       (its optimum re-scored on fresh starts)
  --mode search                        an independent GA per floor, all advancing together, with
                                       the outputs and checkpoint resume of snake_mjx.search

Outputs in --out: sweep.csv (one row per floor: E, friction, f, V, P, and in search mode the
best parameters and the generations run), sweep_fVP.png (f, V, P against E, log axis),
sweep_params.png (search mode: each best parameter against E), and per floor the files of
snake_mjx.search (search mode).
A search stopped by SIGTERM or Ctrl-C checkpoints and still writes sweep.csv with the best so far
(the hard floors run first, being cheap); re-running the same command continues it.

    python -m snake_mjx.sweep --E 1e3:1e5:8,hard --mode evaluate --params table1_soft
    python -m snake_mjx.sweep --E 1e3:1e5:8 --friction 0.5,1.0 --mode search --generations 30
"""

from __future__ import annotations

import snake_mjx  # noqa: F401  (XLA flags before jax)

import dataclasses
import json
import sys
from pathlib import Path

from snake_mjx import cli
from snake_mjx.config.files import ConfigError
from snake_mjx.optim.search import check_saved_config, write_atomic
from snake_mjx.optim.sweep import (evaluate_rows, floors_of, group_cfg, parse_moduli,  # noqa: F401
                                   per_floor_params, rows_csv, search_rows)
from snake_mjx.viz.gait import search_report


def main(argv=None) -> int:
    p = cli.parser("python -m snake_mjx.sweep", __doc__)
    p.add_argument("--E", required=True, help="Young's moduli: 1e3,3e3,... or LOW:HIGH:N (log), and/or hard")
    p.add_argument("--friction", default="", help="contact frictions, e.g. 0.5,1.0 (default: [floor] friction)")
    p.add_argument("--mode", choices=("evaluate", "search"), required=True)
    p.add_argument("--params", help="--mode evaluate: JSON file with the 10 keys of Table 1, or a "
                                    "search sweep's sweep.csv (each floor its own row)")
    p.add_argument("--out", default="runs/sweep")
    cli.add_config_arguments(p)
    a = p.parse_args(argv)
    out = Path(a.out)
    try:
        moduli = parse_moduli(a.E)
        try:
            frictions = [float(x) for x in a.friction.split(",") if x.strip()]
        except ValueError:
            raise ConfigError(f"--friction expects comma-separated numbers, got {a.friction!r}") from None
        if any(not mu >= 0 for mu in frictions):
            raise ConfigError("--friction values must be >= 0")
        if a.mode == "evaluate" and not a.params:
            raise ConfigError("--mode evaluate needs --params FILE.json")
        saved = out / "soft" if (out / "soft" / "config.toml").exists() else out / "hard"
        cfg = group_cfg(cli.resolve(a, out=saved, check=False), "soft")  # groups checked below
        floors = floors_of(moduli, frictions, cfg.floor.friction)
        spec = {"mode": a.mode, "floors": [f._asdict() for f in floors], "params": a.params}
        spec_path = out / "sweep.json"
        if spec_path.exists() and json.loads(spec_path.read_text()) != spec:
            raise ConfigError(f"{out} holds another sweep (its sweep.json differs); choose another --out")
        if a.mode == "search":
            for kind in sorted({f.kind for f in floors}):  # both groups' solver choices are cfg's
                cfg = dataclasses.replace(cfg, sim=check_saved_config(out / kind, group_cfg(cfg, kind)).sim)
    except ConfigError as e:
        return cli.fail(str(e))
    if a.mode == "evaluate":
        from snake_mjx.control.params import ParamsError, load_params

        try:
            params = per_floor_params(a.params, floors) if a.params.endswith(".csv") else load_params(a.params)
        except (ParamsError, ConfigError) as e:
            return cli.fail(str(e))
    out.mkdir(parents=True, exist_ok=True)
    write_atomic(spec_path, json.dumps(spec, indent=2) + "\n")
    if a.mode == "evaluate":
        rows = evaluate_rows(cfg, floors, params, cfg.run.runs, cfg.run.seed)
        code = 0
        for r in rows:
            print(f"{r['kind']:4} E {r['E'] or '-':>10} mu {r['friction']:4g}  f {r['f_mean']:10.3f} "
                  f"+- {r['f_std']:8.3f}  V {r['V_mean']:.4f} m/s  P {r['P_mean']:7.3f} W  "
                  f"diverged {r['diverged']}", flush=True)
    else:
        code, rows = search_rows(cfg, floors, out, report=search_report(top_view=False))
    if rows:
        write_atomic(out / "sweep.csv", rows_csv(rows))
        from snake_mjx.viz import plots

        plots.sweep(rows, out, params=a.mode == "search")
        print(f"wrote {out / 'sweep.csv'}")
    return code


if __name__ == "__main__":
    sys.exit(main())
