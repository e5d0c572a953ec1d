"""The search loop: generations of `engine` until `ga.generations`, with its outputs in a folder.

`Search(cfg, out).run()` runs the remaining generations of R runs side by side and keeps in `out`
(or in `out/run_<seed>/` per run when R > 1): history.csv (one row per generation, `HISTORY_FIELDS`),
best.json (the best parameters by name with f, V, P and the generation found; it loads as a
parameter file), config.toml (every resolved value) and checkpoints/ (orbax, every
`run.checkpoint_every` generations, the newest `run.keep_checkpoints`). Re-running into the same
folder continues from the newest checkpoint that reads back, and equals the uninterrupted run;
SIGTERM or SIGINT checkpoints the last finished generation and returns 143 or 130.
"""

from __future__ import annotations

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

from snake_mjx.config import MJX_SOLVE, SearchConfig
from snake_mjx.config.files import ConfigError, continued, differences, dumps, load

# Keys that may change when a run is continued: how long it runs and how it checkpoints.
RESUMABLE_CHANGES = ("ga.generations", "run.checkpoint_every", "run.keep_checkpoints", "run.patience",
                     "run.min_generations")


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
    counts = {HISTORY_FIELDS.index(k) for k in ("generation", "diverged", "lost_contacts")}
    for row in history:  # counts as integers ("nan" where a column is not known)
        w.writerow([int(x) if i in counts and np.isfinite(x) else f"{x:.9g}" for i, x in enumerate(row)])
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
    # (search, best params (R, n_genes), history (R, G, k)) -> None, once the last generation is
    # done: the command line draws its figures here (the loop itself writes only data)
    report: Optional[Callable[["Search", np.ndarray, np.ndarray], None]] = None
    # (generation done, seconds it took: the device call and its wait) -> None, after each one
    on_generation: Optional[Callable[[int, float], None]] = None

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
            state = engine.init(self.seeds, cfg.ga)
            history = np.zeros((len(self.seeds), 0, len(engine.HISTORY_FIELDS)), np.float32)
        else:
            state, history = engine.from_tree(restored[1], cfg.ga)
            self.log(f"resuming {out} from checkpoint at generation {restored[0]}")
        # Commit to the devices: jit keys its cache on placement, so an uncommitted first state
        # would compile the generation twice (once for it, once for its successors).
        state = sharding.replicate(state)
        write_atomic(out / "config.toml", dumps(cfg))
        objective = engine.repeated(self.objective or engine.rollout_objective(cfg), cfg.run.evaluations)
        step = engine.make_generation(cfg.ga, objective, tuple(self.seeds))
        done = int(np.asarray(engine.generation(state))[0])
        total = cfg.ga.generations
        devices = jax.devices()
        where = f"{devices[0]}" + (f" and {len(devices) - 1} more devices" if len(devices) > 1 else "")
        runs = cfg.sim.resolved(jax.default_backend())  # what "auto" solver choices run here
        solve = (f", Newton loop {runs.solver_loop}, line search {runs.line_search}, "
                 f"Schur solve {runs.schur_solve}"
                 if cfg.sim.uses_arrow() else "")
        self.log(f"search ({cfg.ga.optimizer}): {len(self.seeds)} run(s) x {cfg.ga.population} "
                 f"individuals on the "
                 f"{cfg.floor.kind} floor, T = {cfg.objective.duration:g} s, generations "
                 f"{done}/{total}, on {where}{solve}")
        if cfg.floor.kind == "soft":
            checks = (("the cap", "cap_overflow", cfg.sim.cap_overflow),
                      ("the slots", "slots_overflow", cfg.floor.slots_overflow))
            lost_at = [where for where, _, value in checks if value == "diverged"]
            unchecked = [f"{key} = 'scored'" for _, key, value in checks if value != "diverged"]
            parts = ([f"a run that loses a contact with force at {' or '.join(lost_at)} counts as diverged"]
                     if lost_at else []) + (
                [f"not checked ({', '.join(unchecked)}): scored as simulated"] if unchecked else [])
            self.log(f"contact cap {cfg.sim.max_contact_points or 'none'}, {cfg.floor.slots_per_link} "
                     f"block slots a link: " + "; ".join(parts))
        # A signal only sets a flag (an exception raised inside a running XLA computation, e.g.
        # in a host callback, would be lost in it); the loop stops at the next check: while
        # waiting for the device (the unfinished generation is dropped) or after a generation.
        stop: list[int] = []
        handler = lambda signum, frame: stop.append(signum)  # noqa: E731
        previous = {sig: signal.signal(sig, handler) for sig in (signal.SIGTERM, signal.SIGINT)}
        times = []
        code = 0
        try:
            stalled = self._stalled(history, done)  # a resumed search that had converged
            while done < total and not stalled:
                t0 = time.perf_counter()
                nxt, rows = step(state)
                if not _wait(rows, stop):
                    raise Interrupted(stop[0])
                rows = np.asarray(rows)
                state, history = nxt, np.concatenate([history, rows[:, None]], axis=1)
                done += 1
                times.append(time.perf_counter() - t0)
                if self.on_generation is not None:
                    self.on_generation(done, times[-1])
                self._progress(done, total, rows, times)
                self._write(state, history)
                stalled = self._stalled(history, done)
                if done % cfg.run.checkpoint_every == 0 or done == total or stalled:
                    ckpt.save(done, engine.to_tree(state, history, cfg.ga))
                if stalled:
                    self.log(f"stopping at generation {done}: no run's best f improved in the last "
                             f"{cfg.run.patience} generations (run.patience)")
                if stop:
                    raise Interrupted(stop[0])
        except Interrupted as e:
            code = 128 + e.signum  # 143 for SIGTERM, 130 for SIGINT, as a shell reports them
            if done == 0:
                self.log("interrupted before the first generation finished: nothing to keep")
            else:
                ckpt.save(done, engine.to_tree(state, history, cfg.ga))
                self.log(f"interrupted: checkpoint at generation {done} in {ckpt.directory}; "
                         f"re-run the same command (or add --resume) to continue")
        finally:
            for sig, h in previous.items():
                signal.signal(sig, h)
            ckpt.close()
        if code == 0:
            self._finish(state, history)
        return code

    def _stalled(self, history: np.ndarray, done: int) -> bool:
        """Whether the search has converged by `run.patience`: at least `run.min_generations`
        done, and in no run did the last `patience` generations find a smaller f than all the
        generations before them (each generation's best includes its elites' fresh draws)."""
        patience = self.cfg.run.patience
        if patience == 0 or done < max(self.cfg.run.min_generations, patience + 1):
            return False
        f = np.where(np.isfinite(history[:, :, 1]), history[:, :, 1], np.inf)
        return bool(np.all(f[:, -patience:].min(1) >= f[:, :-patience].min(1)))

    # ---- helpers ----------------------------------------------------------------------------
    def _progress(self, done: int, total: int, rows: np.ndarray, times: list[float]) -> None:
        per = float(np.mean(times[1:])) if len(times) > 1 else times[0]
        eta = per * (total - done)
        for name, r in zip(self.names, rows):
            who = f"{name} " if len(self.names) > 1 else ""
            self.log(f"{who}gen {done:4d}/{total}  best f {r[1]:10.3f}  mean f {r[2]:10.3f}  "
                     f"best V {r[4]:.4f} m/s  P {r[5]:7.3f} W  diverged {int(r[6])}"
                     + (f" ({int(r[7])} lost contacts)" if r[7] > 0 else "") + "  "
                     f"{times[-1]:7.2f} s/gen  ETA {_clock(eta)}")

    def _write(self, state, history: np.ndarray) -> None:
        import jax

        from snake_mjx.optim import engine

        if jax.process_index() != 0:  # multi-host: the GA state is the same everywhere; one writes
            return

        params, best_f = (np.asarray(x) for x in engine.best_params(state, self.cfg.ga))
        for i, d in enumerate(run_dirs(self.out, self.names)):
            write_atomic(d / "history.csv", history_csv(history[i]))
            rec = best_record(params[i], best_f[i], state.best_V[i], state.best_P[i],
                              state.best_generation[i], seed=self.seeds[i], floor=self.cfg.floor.kind)
            write_atomic(d / "best.json", json.dumps(rec, indent=2) + "\n")

    def _finish(self, state, history: np.ndarray) -> None:
        if self.report is not None:
            from snake_mjx.optim import engine

            self.report(self, np.asarray(engine.best_params(state, self.cfg.ga)[0]), history)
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


def load_saved(path: Path, base: SearchConfig = SearchConfig()) -> SearchConfig:
    """A search's saved config.toml, loaded to run here: its "auto" solver choices pinned to what
    they ran on this JAX backend (config.files.AUTO_BEFORE)."""
    import jax

    return load(path, base, backend=jax.default_backend())


def check_saved_config(out: Path, cfg: SearchConfig) -> SearchConfig:
    """The config that goes on with the search in `out`: `cfg`, with the solver choices it leaves
    to "auto" taken from the saved search's (config.files.continued), or a ConfigError unless
    `out` is new or holds a search of `cfg` (up to RESUMABLE_CHANGES)."""
    saved_path = out / "config.toml"
    if not saved_path.exists():
        return cfg
    try:
        saved = load_saved(saved_path)
    except ConfigError as e:
        raise ConfigError(f"{out} holds an unreadable config.toml ({e}); choose another --out")
    went_on = continued(cfg, saved)
    for key in (k for k in MJX_SOLVE if getattr(went_on.sim, k) != getattr(cfg.sim, k)):
        print(f"{out}: sim.{key} = {getattr(went_on.sim, key)!r}, as the saved search ran "
              f"(the command leaves it to \"auto\")", file=sys.stderr, flush=True)
    cfg = went_on
    diff = differences(cfg, saved, ignore=RESUMABLE_CHANGES)
    if diff:
        raise ConfigError(f"{out} holds a search with another config (differs in "
                          f"{', '.join(diff)}); choose another --out or use the same config")
    return cfg
