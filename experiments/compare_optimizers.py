"""The paper's GA against evosax strategies on the soft floor, at one budget of rollouts.

    python experiments/compare_optimizers.py search [--optimizers ga,cma_es,snes] [--generations 10]
    python experiments/compare_optimizers.py rescore [--runs 20]

`search` runs `--seeds` independent searches of each optimiser (side by side in one device
batch, `snake_mjx.search --runs`), all with the same population, taking turns of `--round`
generations, so that whenever it stops every optimiser has had the same number of rollouts. The searches
run at dt 8 ms (`sim.timestep = 0.008`, the speed lever whose fidelity cost docs/performance.md
measures); each keeps its history, best.json, config and checkpoints in
experiments/results/optimizers_soft/<optimizer>/run_<seed>/ and resumes when re-run, so a search
cut off by a time limit continues in the next call. timing.csv records each generation's wall
time (the first generation of a process includes its compile, and is flagged).

`rescore` re-runs every search's best with the package defaults (dt 2 ms, the certified contact
cap) from `--runs` perturbed initial CPG states, all in one batch, and writes rescored.json: a search's
own best f is its luckiest draw at dt 8 ms, the re-scored median is what it found.
`make figures` turns both into docs/results.md's optimiser table and figure.
"""

from __future__ import annotations

import snake_mjx  # noqa: F401  (XLA flags before jax)

import argparse
import csv
import json
import sys
import time
from pathlib import Path

import numpy as np

from snake_mjx.config import FloorConfig, GAConfig, ObjectiveConfig, RunConfig, SearchConfig, SimConfig
from snake_mjx.control.params import load_params, params_to_dict

RESULTS = Path(__file__).resolve().parent / "results" / "optimizers_soft"
SEARCH_TIMESTEP = 0.008


def search_config(optimizer: str, generations: int, population: int, seeds: int,
                  duration: float) -> SearchConfig:
    """Every optimiser's search: the soft floor at T = `duration`, dt 8 ms, feedback on."""
    return SearchConfig(
        floor=FloorConfig(kind="soft"), sim=SimConfig(timestep=SEARCH_TIMESTEP),
        objective=ObjectiveConfig(duration=duration),
        ga=GAConfig(optimizer=optimizer, population=population, generations=generations,
                    truncation_rank=max(1, population // 2)),
        run=RunConfig(seed=0, runs=seeds, checkpoint_every=1, keep_checkpoints=2))


def search(a) -> int:
    """Every optimiser `--round` generations at a time, in turn, up to `--generations`: the
    optimisers always have the same number of generations (so of rollouts) when this stops, at
    the end or when the next round would not finish within `--deadline` s of the start. Each
    optimiser's generation compiles once in the process; its later rounds compile nothing."""
    import jax

    from snake_mjx.optim.search import Search, check_saved_config, run_dirs

    if a.round < 1:
        print("error: --round must be at least 1", file=sys.stderr)
        return 2
    t_start = time.perf_counter()
    names = a.optimizers.split(",")
    first_dir = lambda name: run_dirs(a.out / name, [f"run_{s}" for s in range(a.seeds)])[0]  # noqa: E731
    done = {name: _generations_done(first_dir(name)) for name in names}
    for name in names:  # the same search as before, or an error line (not a shape traceback)
        check_saved_config(a.out / name, search_config(name, a.generations, a.population, a.seeds,
                                                       a.duration))
    target = min(done.values())
    while target < a.generations:
        target = min(target + a.round, a.generations)
        # the next round's time: each optimiser's median generation so far (compiles left out)
        estimate = sum(a.round * _median_generation(a.out / name) for name in names)
        if time.perf_counter() - t_start + estimate > a.deadline:
            print(f"stopping before the round to {target} generations: {a.deadline:g} s deadline",
                  flush=True)
            break
        for name in names:
            if done[name] >= target:
                continue
            cfg = check_saved_config(a.out / name, search_config(name, target, a.population, a.seeds,
                                                                 a.duration))
            code = Search(cfg, a.out / name, on_generation=_timing_recorder(a.out / name, jax)).run()
            if code:
                return code
            done[name] = target
    print(f"generations: {done}", flush=True)
    return 0


def _generations_done(run_dir: Path) -> int:
    h = run_dir / "history.csv"
    return len(h.read_text().splitlines()) - 1 if h.exists() else 0


def _median_generation(out: Path) -> float:
    """Median seconds of this optimiser's generations without a compile (0 before any)."""
    timing = out / "timing.csv"
    if not timing.exists():
        return 0.0
    rows = list(csv.DictReader(timing.open()))
    plain = [float(r["seconds"]) for r in rows if r["includes_compile"] == "0"]
    return float(np.median(plain)) if plain else 0.0


def _timing_recorder(out: Path, jax):
    """A Search's on_generation that appends each generation's time to out/timing.csv (the
    device call and its wait, not the writing of files and checkpoints); the first generation a
    process runs of an optimiser includes its compile, and says so."""
    out.mkdir(parents=True, exist_ok=True)
    timing = out / "timing.csv"
    if not timing.exists():
        timing.write_text("generation,seconds,includes_compile,device\n")
    state = {"first": str(out) not in _COMPILED}
    _COMPILED.add(str(out))

    def record(generation: int, seconds: float) -> None:
        with open(timing, "a", newline="") as f:
            csv.writer(f).writerow([generation, f"{seconds:.3f}", int(state["first"]),
                                    jax.devices()[0].device_kind])
        state["first"] = False

    return record


_COMPILED: set = set()  # optimisers whose generation this process has compiled


def rescore(a) -> int:
    import jax
    import jax.numpy as jnp

    from snake_mjx.optim.engine import flat_population
    from snake_mjx.physics.floor import floor_set

    bests = sorted(a.out.glob("*/run_*/best.json")) or sorted(a.out.glob("*/best.json"))
    if not bests:
        print(f"error: no searches in {a.out} (run the search step first)", file=sys.stderr)
        return 2
    cfg = SearchConfig(floor=FloorConfig(kind="soft"), objective=ObjectiveConfig(duration=a.duration))
    params = np.stack([load_params(b) for b in bests])
    population = flat_population(cfg.model, cfg.cpg, cfg.objective, True)
    n = len(bests) * a.runs
    batch = jnp.asarray(np.repeat(params, a.runs, axis=0))
    keys = jnp.tile(jax.random.split(jax.random.PRNGKey(2024), a.runs), (len(bests), 1))
    floors = jax.tree.map(lambda x: jnp.broadcast_to(x, (n,)), floor_set(cfg.floor, cfg.robot, (), ()))
    t0 = time.perf_counter()
    s = jax.device_get(population(batch, keys, floors))
    seconds = time.perf_counter() - t0
    rows = []
    for i, b in enumerate(bests):
        sl = slice(i * a.runs, (i + 1) * a.runs)
        rec = json.loads(b.read_text())
        single = not b.parent.name.startswith("run_")
        rows.append({"optimizer": b.parent.name if single else b.parent.parent.name,
                     "run": "run_0" if single else b.parent.name,
                     "search_f": rec["f"], "generation": rec["generation"],
                     "params": params_to_dict(params[i]),
                     "f": [float(x) for x in s.f[sl]], "V": [float(x) for x in s.V[sl]],
                     "P": [float(x) for x in s.P[sl]],
                     "diverged": [bool(x) for x in s.diverged[sl]]})
    out = {"duration": a.duration, "runs": a.runs, "timestep": cfg.sim.timestep,
           "device": str(jax.devices()[0].device_kind), "seconds": seconds, "bests": rows}
    (a.out / "rescored.json").write_text(json.dumps(out, indent=2) + "\n")
    print(f"{n} rollouts of {a.duration:g} s in {seconds:.1f} s on {out['device']}")
    for r in rows:
        f = np.asarray(r["f"])
        print(f"{r['optimizer']:11} {r['run']:6} search f {r['search_f']:10.1f}  re-scored median "
              f"{np.median(f):10.1f}  (IQR {np.percentile(f, 25):.1f}-{np.percentile(f, 75):.1f})")
    print(f"wrote {a.out / 'rescored.json'}")
    return 0


def main(argv=None) -> int:
    p = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument("step", choices=("search", "rescore", "both"))
    p.add_argument("--optimizers", default="ga,cma_es,snes")
    p.add_argument("--generations", type=int, default=10, help="search: generations in all")
    p.add_argument("--round", type=int, default=2, help="search: generations per optimiser per turn")
    p.add_argument("--deadline", type=float, default=float("inf"),
                   help="search: start no round that would end later than this many s")
    p.add_argument("--population", type=int, default=64)
    p.add_argument("--seeds", type=int, default=3)
    p.add_argument("--duration", type=float, default=30.0)
    p.add_argument("--runs", type=int, default=20, help="rescore: runs per best")
    p.add_argument("--out", type=Path, default=RESULTS)
    a = p.parse_args(argv)
    from snake_mjx.config.files import ConfigError

    if a.step in ("search", "both"):
        try:
            code = search(a)
        except ConfigError as e:
            print(f"error: {e}", file=sys.stderr)
            return 2
        if code:
            return code
    return rescore(a) if a.step in ("rescore", "both") else 0


if __name__ == "__main__":
    sys.exit(main())
