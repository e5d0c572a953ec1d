"""Figure 14's validation matrix, for our searched parameters and for the paper's Table 1.

Conditions: alpha (best found on the soft floor), beta (best on the hard floor), alpha' and beta'
(the same with the feedback cut), and the paper's own Table 1 sets under the same four names;
each run `--runs` times (seeded perturbations of the initial CPG state) on the soft and on the
hard floor, T = 30 s (the paper's). One batched device call per floor. Also keeps, for Figures
12-13, the link positions every 50 ms of one run of the parameters before the search (the first
individual of seed 0's initial population) and after it (alpha, beta), on their floors.

    python experiments/validate.py --soft experiments/results/search_soft --hard experiments/results/search_hard

`--floors hard` runs one floor only (each floor is the floor of its search's config.toml, so
`--hard experiments/results/search_hard_rolling_T30` validates on the hard floor with rolling
friction); "before search" is then the first individual of that floor's search.
"""

from __future__ import annotations

import snake_mjx  # noqa: F401

import argparse
import csv
import dataclasses
import json
import sys
import time
from pathlib import Path

import numpy as np

from snake_mjx.control.params import load_params, params_to_dict, with_internal
from snake_mjx.optim.search import load_saved

RESULTS = Path(__file__).resolve().parent / "results"


def repo_path(path: Path) -> str:
    """A path as the repository names it (relative to its root) where it lies inside it."""
    path = path.resolve()
    return str(path.relative_to(RESULTS.parents[1])) if path.is_relative_to(RESULTS.parents[1]) else str(path)


def best_of(folder: Path) -> tuple[np.ndarray, dict]:
    """Parameters with the smallest f over a search's runs, and their best.json record."""
    from snake_mjx.optim.search import best_file

    path = best_file(folder)
    return load_params(path), json.loads(path.read_text())


def initial_individual(cfg, seed: int = 0) -> np.ndarray:
    """The first individual of a search's initial population (what 'before the search' runs)."""
    from snake_mjx.optim import engine, ga

    state = engine.init([seed], cfg.ga)
    return np.asarray(ga.ask(jax_tree_first(state.opt), cfg.ga))[0]


def jax_tree_first(tree):
    import jax

    return jax.tree.map(lambda x: x[0], tree)


def main(argv=None) -> int:
    p = argparse.ArgumentParser(description=__doc__)
    p.add_argument("--soft", type=Path, default=RESULTS / "search_soft")
    p.add_argument("--hard", type=Path, default=RESULTS / "search_hard")
    p.add_argument("--runs", type=int, default=5)
    p.add_argument("--duration", type=float, default=30.0)
    p.add_argument("--out", type=Path, default=RESULTS)
    p.add_argument("--floors", default="hard,soft", help="which floors to run, in order (hard is the quick one)")
    p.add_argument("--sim-defaults", action="store_true",
                   help="re-score with the package's [sim] defaults (dt 2 ms, the certified contact cap), not the "
                        "searches' own speed levers; the floor, robot and CPG stay the searches'")
    a = p.parse_args(argv)
    floors = [f for f in a.floors.split(",") if f]
    if not floors or set(floors) - {"hard", "soft"}:
        p.error(f"--floors: a comma-separated subset of hard,soft, got {a.floors!r}")
    import jax
    import jax.numpy as jnp

    from snake_mjx.rollout.loop import Rollout
    from snake_mjx.physics.sim import Simulator

    cfgs = {"soft": load_saved(a.soft / "config.toml"),  # the searches' own settings (levers
            "hard": load_saved(a.hard / "config.toml")}  # included, "auto" as they ran it here)
    alpha, alpha_rec = best_of(a.soft)
    beta, beta_rec = best_of(a.hard)
    sets = {"alpha": alpha, "beta": beta, "paper alpha": load_params("table1_soft"),
            "paper beta": load_params("table1_hard"),
            "before search": initial_individual(cfgs["soft" if "soft" in floors else "hard"])}
    conditions = [(name, fb) for name in sets for fb in (True, False) if fb or name != "before search"]
    label = lambda name, fb: name if fb else name.replace("alpha", "alpha'").replace("beta", "beta'")  # noqa: E731
    rows, traces = [], {}
    a.out.mkdir(parents=True, exist_ok=True)

    def write():  # after each floor, so a run stopped on the second keeps the first
        with open(a.out / "validation.csv", "w", newline="") as f:
            w = csv.DictWriter(f, fieldnames=list(rows[0]), lineterminator="\n")
            w.writeheader()
            w.writerows(rows)
        np.savez_compressed(a.out / "top_view_traces.npz", dt=np.float32(0.05), **traces)
        (a.out / "validation_params.json").write_text(json.dumps(
            {k: params_to_dict(v) for k, v in sets.items()}, indent=2) + "\n")
        (a.out / "validation_sources.json").write_text(json.dumps(
            {"alpha": alpha_rec, "beta": beta_rec, "duration": a.duration, "runs": a.runs,
             "device": str(jax.devices()[0].device_kind), "floors": floors,
             "searches": {"soft": repo_path(a.soft), "hard": repo_path(a.hard)},
             "matmul_precision": str(jax.config.jax_default_matmul_precision),
             "sim": "package defaults" if a.sim_defaults else "the searches' own"}, indent=2) + "\n")

    for floor in floors:
        cfg = dataclasses.replace(cfgs[floor], objective=dataclasses.replace(cfgs[floor].objective, duration=a.duration))
        if a.sim_defaults:
            from snake_mjx.config import SimConfig

            cfg = dataclasses.replace(cfg, sim=SimConfig())
        ro = Rollout(Simulator(cfg.model), cfg.cpg, cfg.objective)
        if len({len(v) for v in sets.values()}) > 1:  # a set with searched internal genes
            sets = {k: with_internal(v, cfg.cpg) for k, v in sets.items()}
        params = jnp.asarray(np.stack([sets[n] for n, fb in conditions for _ in range(a.runs)]))
        feedback = jnp.asarray([fb for n, fb in conditions for _ in range(a.runs)])
        keys = jnp.tile(jax.random.split(jax.random.PRNGKey(2023), a.runs), (len(conditions), 1))
        every = int(round(0.05 / ro.dt))  # link positions every 50 ms for Figures 12-13

        def one(p_, k, fb):
            score, link_pos, _ = ro.snapshots(p_, k, every, lambda mx, c: c.sim.data.xpos[ro.sim.layout.link_body],
                                              feedback=fb)
            return score, link_pos

        t0 = time.perf_counter()
        score, link_pos = jax.device_get(jax.jit(jax.vmap(one))(params, keys, feedback))
        seconds = time.perf_counter() - t0
        print(f"{floor}: {len(params)} rollouts of {a.duration:g} s in {seconds:.1f} s on {jax.devices()[0]}",
              flush=True)
        i = 0
        for name, fb in conditions:
            for r in range(a.runs):
                rows.append({"params": label(name, fb), "feedback": fb, "floor": floor, "run": r,
                             **{k: float(getattr(score, k)[i]) for k in ("f", "V", "P", "displacement")},
                             "diverged": bool(score.diverged[i])})
                if r == 0:  # Figures 12-13: the first run of each condition
                    traces[f"{floor}/{label(name, fb)}"] = np.asarray(link_pos[i], np.float32)
                i += 1
        write()
    print(f"wrote {a.out / 'validation.csv'} and {a.out / 'top_view_traces.npz'}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
