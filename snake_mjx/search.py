"""`python -m snake_mjx.search`: GA search of CPG parameters (Sec. 4.2) on a floor.

Without arguments it runs a small real search (hard floor, 32 individuals, 12 generations,
T = 4 s; about 10 minutes on a 2-core CPU, seconds per generation on a GPU, which JAX uses when
present). The paper's setup is `--config experiments/configs/paper_soft.toml`.

While it runs it prints one line per generation. In --out it keeps:
  history.csv      one row per generation: best, mean and worst f, best V and P, diverged count
  best.json        the best parameters (Table 1 keys) with f, V, P and the generation found
  config.toml      the fully resolved configuration
  convergence.png  f over generations (Figure 11 style)
  top_view.png     the best individual's links seen from above (Figures 12-13 style), at the end
  checkpoints/     orbax checkpoints of the whole GA state every N generations (the last k)
With --runs R > 1 (seeds seed .. seed+R-1, simulated together) each run has these files in
run_<seed>/ and convergence.png shows all runs.

Re-running into the same --out continues from its latest checkpoint (--resume requires one);
Ctrl-C or SIGTERM writes a checkpoint of the last finished generation before exiting.

    python -m snake_mjx.search --floor soft --population 64 --generations 50 --out runs/soft
"""

from __future__ import annotations

import snake_mjx  # noqa: F401  (XLA flags before jax)

import argparse
import csv
import dataclasses
import io
import json
import os
import signal
import sys
import time
from pathlib import Path
from typing import Callable, Optional

import numpy as np

from snake_mjx.config import SearchConfig
from snake_mjx.config.files import ConfigError, apply, differences, dumps, load, parse_assignments

# Keys that may change when a run is continued: how long it runs and how it checkpoints.
RESUMABLE_CHANGES = ("ga.generations", "run.checkpoint_every", "run.keep_checkpoints")


class Interrupted(Exception):
    """SIGTERM or SIGINT (Ctrl-C) arrived; `signum` says which."""

    def __init__(self, signum: int):
        super().__init__(signal.Signals(signum).name)
        self.signum = signum


# ---- outputs ------------------------------------------------------------------------------------
def write_atomic(path: Path, text: str) -> None:
    """Write via a temporary file and rename, so a kill never leaves half a file."""
    tmp = path.with_name(path.name + ".tmp")
    tmp.write_text(text)
    os.replace(tmp, path)


def history_csv(history: np.ndarray) -> str:
    from snake_mjx.optim.engine import HISTORY_FIELDS

    buf = io.StringIO()
    w = csv.writer(buf, lineterminator="\n")
    w.writerow(HISTORY_FIELDS)
    for row in history:
        w.writerow([int(row[0])] + [f"{x:.9g}" for x in row[1:-1]] + [int(row[-1])])
    return buf.getvalue()


def best_record(params: np.ndarray, f: float, V: float, P: float, generation: int, **extra) -> dict:
    """best.json: the parameters by name, then params.RECORD_KEYS (so it loads as a parameter file)."""
    from snake_mjx.control.params import params_to_dict

    return {**params_to_dict(params), "f": float(f), "V": float(V), "P": float(P),
            "generation": int(generation), **extra}


def run_dirs(out: Path, names: list[str]) -> list[Path]:
    return [out] if len(names) == 1 else [out / name for name in names]


def best_file(out: Path) -> Path:
    """The best.json with the smallest f among a search's runs (run_*/best.json, or the
    best.json of a single run): what experiments take as "the parameters found"."""
    files = sorted(Path(out).glob("run_*/best.json")) or [Path(out) / "best.json"]
    return min(files, key=lambda f: json.loads(f.read_text())["f"])


# ---- the loop -----------------------------------------------------------------------------------
@dataclasses.dataclass
class Search:
    """A search writing into `out`: `run()` does the remaining generations and returns 0, or
    130/143 when interrupted (after checkpointing)."""

    cfg: SearchConfig
    out: Path
    objective: Optional[Callable] = None  # engine.Objective; None: the batched rollout
    names: Optional[list[str]] = None  # run names (default run_<seed>)
    seeds: Optional[list[int]] = None
    log: Callable[[str], None] = lambda msg: print(msg, flush=True)
    plot: bool = True
    top_view: Optional[Callable] = None  # (params, path) -> None, for the best at the end

    def __post_init__(self):
        r = self.cfg.run
        self.seeds = self.seeds or [r.seed + i for i in range(r.runs)]
        self.names = self.names or [f"run_{s}" for s in self.seeds]
        self.out = Path(self.out)

    def run(self) -> int:
        import jax

        from snake_mjx.optim import engine, sharding
        from snake_mjx.optim.checkpoint import Checkpoints

        cfg, out = self.cfg, self.out
        out.mkdir(parents=True, exist_ok=True)
        for d in run_dirs(out, self.names):
            d.mkdir(exist_ok=True)
        ckpt = Checkpoints(out / "checkpoints", cfg.run.keep_checkpoints)
        restored = ckpt.latest(self.log)
        if restored is None and ckpt.steps():
            self.log(f"error: no checkpoint in {ckpt.directory} reads back; not starting over "
                     f"(that would overwrite {out}'s history): move the folder away to start again")
            ckpt.close()
            return 2
        if restored is None:
            state, history = engine.init(self.seeds, cfg.ga), np.zeros((len(self.seeds), 0, 7), np.float32)
        else:
            state, history = engine.from_tree(restored[1])
            self.log(f"resuming {out} from checkpoint at generation {restored[0]}")
        # Commit to the devices: jit keys its cache on placement, so an uncommitted first state
        # would compile the generation twice (once for it, once for its successors).
        state = sharding.replicate(state)
        write_atomic(out / "config.toml", dumps(cfg))
        objective = self.objective or engine.rollout_objective(cfg)
        step = engine.make_generation(cfg.ga, objective, tuple(self.seeds))
        done = int(np.asarray(state.ga.generation)[0])
        total = cfg.ga.generations
        devices = jax.devices()
        where = f"{devices[0]}" + (f" and {len(devices) - 1} more devices" if len(devices) > 1 else "")
        runs = cfg.sim.resolved(jax.default_backend())  # what "auto" solver choices run here
        solve = (f", Newton loop {runs.solver_loop}, line search {runs.line_search}, "
                 f"Schur solve {runs.schur_solve}"
                 if cfg.sim.uses_arrow() else "")
        self.log(f"search: {len(self.seeds)} run(s) x {cfg.ga.population} individuals on the "
                 f"{cfg.floor.kind} floor, T = {cfg.objective.duration:g} s, generations "
                 f"{done}/{total}, on {where}{solve}")
        # A signal only sets a flag (an exception raised inside a running XLA computation, e.g.
        # in a host callback, would be lost in it); the loop stops at the next check: while
        # waiting for the device (the unfinished generation is dropped) or after a generation.
        stop: list[int] = []
        handler = lambda signum, frame: stop.append(signum)  # noqa: E731
        previous = {sig: signal.signal(sig, handler) for sig in (signal.SIGTERM, signal.SIGINT)}
        times = []
        code = 0
        try:
            while done < total:
                t0 = time.perf_counter()
                nxt, rows = step(state)
                if not _wait(rows, stop):
                    raise Interrupted(stop[0])
                rows = np.asarray(rows)
                state, history = nxt, np.concatenate([history, rows[:, None]], axis=1)
                done += 1
                times.append(time.perf_counter() - t0)
                self._progress(done, total, rows, times)
                self._write(state, history)
                if done % cfg.run.checkpoint_every == 0 or done == total:
                    ckpt.save(done, engine.to_tree(state, history))
                if stop:
                    raise Interrupted(stop[0])
        except Interrupted as e:
            code = 128 + e.signum  # 143 for SIGTERM, 130 for SIGINT, as a shell reports them
            if done == 0:
                self.log("interrupted before the first generation finished: nothing to keep")
            else:
                ckpt.save(done, engine.to_tree(state, history))
                self.log(f"interrupted: checkpoint at generation {done} in {ckpt.directory}; "
                         f"re-run the same command (or add --resume) to continue")
        finally:
            for sig, h in previous.items():
                signal.signal(sig, h)
            ckpt.close()
        if code == 0:
            self._finish(state, history)
        return code

    # ---- helpers ----------------------------------------------------------------------------
    def _progress(self, done: int, total: int, rows: np.ndarray, times: list[float]) -> None:
        per = float(np.mean(times[1:])) if len(times) > 1 else times[0]
        eta = per * (total - done)
        for name, r in zip(self.names, rows):
            who = f"{name} " if len(self.names) > 1 else ""
            self.log(f"{who}gen {done:4d}/{total}  best f {r[1]:10.3f}  mean f {r[2]:10.3f}  "
                     f"best V {r[4]:.4f} m/s  P {r[5]:7.3f} W  diverged {int(r[6])}  "
                     f"{times[-1]:7.2f} s/gen  ETA {_clock(eta)}")

    def _write(self, state, history: np.ndarray) -> None:
        import jax

        from snake_mjx.optim import ga

        if jax.process_index() != 0:  # multi-host: the GA state is the same everywhere; one writes
            return

        params = np.asarray(ga.params_of(state.ga.best_genome, self.cfg.ga))
        for i, d in enumerate(run_dirs(self.out, self.names)):
            write_atomic(d / "history.csv", history_csv(history[i]))
            rec = best_record(params[i], state.ga.best_f[i], state.best_V[i], state.best_P[i],
                              state.best_generation[i], seed=self.seeds[i], floor=self.cfg.floor.kind)
            write_atomic(d / "best.json", json.dumps(rec, indent=2) + "\n")

    def _finish(self, state, history: np.ndarray) -> None:
        if not self.plot:
            return
        from snake_mjx.optim import ga
        from snake_mjx.viz import plots

        plots.convergence(dict(zip(self.names, history)), self.out / "convergence.png",
                          f"{self.cfg.floor.kind} floor, population {self.cfg.ga.population}, "
                          f"T = {self.cfg.objective.duration:g} s")
        if self.top_view is not None:
            params = np.asarray(ga.params_of(state.ga.best_genome, self.cfg.ga))
            for i, d in enumerate(run_dirs(self.out, self.names)):
                self.top_view(params[i], d / "top_view.png")
        self.log(f"wrote {self.out}")


def _wait(x, stop: list) -> bool:
    """Wait until `x` is computed (True), or until a signal sets `stop` first (False)."""
    import jax

    leaves = jax.tree.leaves(x)
    while not all(leaf.is_ready() for leaf in leaves):
        if stop:
            return False
        time.sleep(0.02)
    return True


def _clock(seconds: float) -> str:
    s = int(round(seconds))
    return f"{s // 3600}h{s % 3600 // 60:02d}m" if s >= 3600 else f"{s // 60}m{s % 60:02d}s"


# ---- the command line ---------------------------------------------------------------------------
class _Parser(argparse.ArgumentParser):
    def error(self, message):  # one line, non-zero exit
        self.exit(2, f"error: {message} (see --help)\n")


def add_config_arguments(p: argparse.ArgumentParser) -> None:
    """The options that set SearchConfig values (shared with `snake_mjx.sweep`)."""
    p.add_argument("--config", help="TOML file with any of the sections of config.toml")
    p.add_argument("--population", type=int, help="individuals per generation (ga.population)")
    p.add_argument("--generations", type=int, help="generations to run in total (ga.generations)")
    p.add_argument("--duration", type=float, help="T in seconds (objective.duration)")
    p.add_argument("--seed", type=int, help="random seed (run.seed)")
    p.add_argument("--runs", type=int, help="independent runs side by side (run.runs)")
    p.add_argument("--no-feedback", action="store_true", help="cut the tactile feedback (run.feedback)")
    p.add_argument("--internal-genes", action="store_true",
                   help="also search the CPG's beta, w_fe, tau, tau', u0 (ga.internal_genes)")
    p.add_argument("--set", action="append", default=[], metavar="SECTION.KEY=VALUE",
                   help="set any config value, e.g. --set ga.mutation_rate=0.01 (repeatable)")
    p.add_argument("--resume", action="store_true",
                   help="continue the search in --out from its latest checkpoint (error if none)")


def parser() -> argparse.ArgumentParser:
    p = _Parser(prog="python -m snake_mjx.search", description=__doc__,
                formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument("--floor", help="soft or hard (floor.kind)")
    add_config_arguments(p)
    p.add_argument("--floors", help="robust objective: Young's moduli (Pa) of several soft floors, "
                                    "e.g. 3e3,8.75e3,3e4, every individual scored on all (run.floor_E)")
    p.add_argument("--aggregate", choices=("mean", "max"), help="f over --floors: mean or worst case")
    p.add_argument("--out", default="runs/search", help="output folder (default runs/search)")
    p.add_argument("--no-top-view", action="store_true", help="skip the final top-view rollout")
    return p


def resolve(a: argparse.Namespace, out: Optional[Path] = None, check: bool = True) -> SearchConfig:
    """The configuration of a command line: defaults <- --config <- flags (later wins); with
    --resume the base is the config saved in `out` (default --out), and with `check` it must
    match a config saved there. Raises ConfigError."""
    out = Path(a.out) if out is None else out
    saved_path = out / "config.toml"
    if a.resume and not saved_path.exists():
        raise ConfigError(f"--resume: {out} holds no search (no config.toml)")
    cfg = load(saved_path) if a.resume else SearchConfig()
    if a.config:
        cfg = load(a.config, cfg)
    floors = getattr(a, "floors", None)
    if floors is not None:
        try:
            floors = [float(x) for x in floors.split(",") if x.strip()]
        except ValueError:
            raise ConfigError(f"--floors expects comma-separated numbers, got {a.floors!r}") from None
    flags: dict[str, dict] = {}
    for section, key, value in [
        ("floor", "kind", getattr(a, "floor", None)), ("run", "floor_E", floors),
        ("run", "aggregate", getattr(a, "aggregate", None)), ("ga", "population", a.population),
        ("ga", "generations", a.generations), ("objective", "duration", a.duration),
        ("run", "seed", a.seed), ("run", "runs", a.runs),
        ("run", "feedback", False if a.no_feedback else None),
        ("ga", "internal_genes", True if a.internal_genes else None),
    ]:
        if value is not None:
            flags.setdefault(section, {})[key] = value
    parse_assignments(a.set, flags)
    if "population" in flags.get("ga", {}) and "truncation_rank" not in flags["ga"]:
        # k_t follows the population (half of it) unless it is set explicitly
        flags["ga"]["truncation_rank"] = max(1, flags["ga"]["population"] // 2)
    cfg = apply(cfg, flags)
    if cfg.run.floor_E and cfg.floor.kind != "soft":
        raise ConfigError("run.floor_E (--floors) needs the soft floor: the hard floor has no stiffness")
    if check:
        check_saved_config(out, cfg)
    return cfg


def check_saved_config(out: Path, cfg: SearchConfig) -> None:
    """ConfigError unless `out` is new or holds a search of `cfg` (up to RESUMABLE_CHANGES)."""
    saved_path = out / "config.toml"
    if saved_path.exists():
        try:
            saved = load(saved_path)
        except ConfigError as e:
            raise ConfigError(f"{out} holds an unreadable config.toml ({e}); choose another --out")
        diff = differences(cfg, saved, ignore=RESUMABLE_CHANGES)
        if diff:
            raise ConfigError(f"{out} holds a search with another config (differs in "
                              f"{', '.join(diff)}); choose another --out or use the same config")


def top_view_writer(cfg: SearchConfig, duration: Optional[float] = None):
    """(params, path) -> None: one traced rollout of `params` and its top-view plot."""

    def write(params, path):
        import dataclasses as dc

        import jax
        import jax.numpy as jnp

        from snake_mjx.viz import plots
        from snake_mjx.rollout.loop import Rollout
        from snake_mjx.physics.sim import Simulator

        obj = cfg.objective if duration is None else dc.replace(cfg.objective, duration=duration)
        ro = Rollout(Simulator(cfg.model), cfg.cpg, obj)
        score, tr = jax.jit(lambda p, k: ro.single(p, k, feedback=cfg.run.feedback, trace=True))(
            jnp.asarray(params), jax.random.PRNGKey(cfg.run.seed))
        plots.top_view(np.asarray(tr.link_pos), ro.dt, path,
                       f"best on the {cfg.floor.kind} floor: f = {float(score.f):.2f}, "
                       f"V = {float(score.V):.4f} m/s, P = {float(score.P):.2f} W")

    return write


def main(argv=None) -> int:
    a = parser().parse_args(argv)
    from snake_mjx.optim import sharding

    sharding.initialize()  # multi-host when the cluster variables are set (docs/scaling.md)
    try:
        cfg = resolve(a)
    except ConfigError as e:
        print(f"error: {e}", file=sys.stderr)
        return 2
    out = Path(a.out)
    if a.resume and not (out / "checkpoints").is_dir():
        print(f"error: --resume: {out} has no checkpoints to resume from", file=sys.stderr)
        return 2
    search = Search(cfg, out, top_view=None if a.no_top_view else top_view_writer(cfg))
    if a.resume and search.cfg.ga.generations <= _checkpoint_generation(out):
        print(f"nothing to do: {out} already has {cfg.ga.generations} generations "
              f"(raise --generations to go on)")
    return search.run()


def _checkpoint_generation(out: Path) -> int:
    steps = [int(p.name) for p in (out / "checkpoints").iterdir() if p.name.isdigit()]
    return max(steps, default=0)


if __name__ == "__main__":
    sys.exit(main())
