"""Floor sweeps: many floors in one batched device program, evaluated or each searched.

Floors are Young's moduli E of the soft floor (Eq. 1: K = S E / L, C = 2 sqrt(M K)) and,
optionally, contact frictions; every combination is one member of a batch axis beside the
population, so changing E or friction never recompiles. The hard floor is a different model (a
plane, no blocks): it runs as a second program. `evaluate_rows` scores fixed parameters on every
floor; `search_rows` runs an independent search per floor, all advancing together (`Search`).
"""

from __future__ import annotations

import csv
import dataclasses
import io
import json
import time
from pathlib import Path
from typing import NamedTuple, Optional

import numpy as np

from snake_mjx.config import SearchConfig
from snake_mjx.config.files import ConfigError
from snake_mjx.optim.search import Search, run_dirs


class Floor(NamedTuple):
    """One sweep member: the soft floor with modulus E, or the hard floor; a contact friction."""

    kind: str
    E: Optional[float]
    friction: float

    @property
    def name(self) -> str:
        head = "hard" if self.kind == "hard" else f"E_{self.E:g}"
        return f"{head}_mu_{self.friction:g}"


def parse_moduli(text: str) -> list:
    """'1e3,3e3,hard' or 'LOW:HIGH:N' (N log-spaced values, both ends included), comma-joined."""
    values: list = []
    for part in (p.strip() for p in text.split(",") if p.strip()):
        try:
            if part == "hard":
                values.append("hard")
            elif ":" in part:
                lo, hi, n = part.split(":")
                lo, hi, n = float(lo), float(hi), int(n)
                if not (0 < lo < hi and n >= 2):
                    raise ValueError
                values += [float(x) for x in np.geomspace(lo, hi, n)]
            else:
                values.append(float(part))
        except ValueError:
            raise ConfigError(f"--E: cannot read {part!r} (numbers in Pa, LOW:HIGH:N, or hard)") from None
    if not values:
        raise ConfigError("--E needs at least one floor")
    if any(v != "hard" and not v > 0 for v in values):
        raise ConfigError("--E: moduli must be positive")
    return values


def floors_of(moduli: list, frictions: list[float], default_friction: float) -> list[Floor]:
    frictions = frictions or [default_friction]
    return [Floor("hard", None, mu) if E == "hard" else Floor("soft", float(E), mu)
            for E in moduli for mu in frictions]


def group_cfg(cfg: SearchConfig, kind: str) -> SearchConfig:
    """`cfg` on the floor kind of a group, with no robust floor set of its own."""
    run = dataclasses.replace(cfg.run, floor_E=(), floor_friction=())
    return dataclasses.replace(cfg, floor=dataclasses.replace(cfg.floor, kind=kind), run=run)


def floor_params_of(cfg: SearchConfig, floors: list[Floor]):
    """(F,) FloorParams of a group of floors of one kind."""
    from snake_mjx.physics.floor import floor_set

    Es = [f.E for f in floors] if floors[0].kind == "soft" else []
    return floor_set(cfg.floor, cfg.robot, Es, [f.friction for f in floors])


class SweepEvaluator:
    """f, V, P of one parameter vector (P,), or one per floor (F, P), on F floors x `runs`
    perturbed starts, one jitted call.

    `self.jitted` is compiled once per (F, runs); the floor numbers are arguments, so a new set
    of E or friction values reuses it (`self.jitted._cache_size()` stays 1).
    """

    def __init__(self, cfg: SearchConfig):
        import jax
        import jax.numpy as jnp

        from snake_mjx.rollout.loop import Rollout
        from snake_mjx.physics.sim import Simulator

        self.cfg = cfg
        ro = Rollout(Simulator(cfg.model), cfg.cpg, cfg.objective)

        def evaluate(params, keys, floors):
            F, R = floors.spring_constant.shape[0], keys.shape[0]
            flat_floor = jax.tree.map(lambda x: jnp.repeat(x, R), floors)
            flat_keys = jnp.tile(keys, (F, 1))
            flat_params = jnp.repeat(params, R, axis=0)  # (F, P) -> (F R, P)
            s = ro.population(flat_params, flat_keys, flat_floor, feedback=cfg.run.feedback)
            return jax.tree.map(lambda x: x.reshape(F, R, *x.shape[1:]), s)

        self.jitted = jax.jit(evaluate)

    def __call__(self, params, floors, runs: int, seed: int):
        import jax
        import jax.numpy as jnp

        keys = jax.random.split(jax.random.PRNGKey(seed), runs)
        # one vector for all floors is broadcast here, so both forms share one compiled program
        F = floors.spring_constant.shape[0]
        params = jnp.broadcast_to(jnp.asarray(params, jnp.float32), (F, np.shape(params)[-1]))
        return jax.device_get(self.jitted(params, keys, floors))


def groups(cfg: SearchConfig, floors: list[Floor]):
    """(config, floors) of each floor kind present: one compiled program each."""
    for kind in ("soft", "hard"):
        group = [f for f in floors if f.kind == kind]
        if group:
            yield group_cfg(cfg, kind), group


def _log(msg: str) -> None:
    print(msg, flush=True)


def row_of(fl: Floor) -> dict:
    return {"kind": fl.kind, "E": fl.E if fl.E is not None else "", "friction": fl.friction}


def per_floor_params(path: Path, floors: list[Floor]) -> np.ndarray:
    """(F, P) parameters of each floor from a search sweep's sweep.csv, in the order of `floors`:
    so that `--mode evaluate` re-scores each floor's optimum on fresh perturbed starts (the search's
    best f is the luckiest single draw of many, biased low)."""
    from snake_mjx.control.cpg import INTERNAL_NAMES, PARAM_NAMES

    try:
        table = list(csv.DictReader(Path(path).open()))
    except FileNotFoundError:
        raise ConfigError(f"no such sweep file: {path}") from None
    if not table or not set(PARAM_NAMES) <= set(table[0]):
        raise ConfigError(f"{path} holds no parameters per floor: a search sweep's sweep.csv is needed")
    names = PARAM_NAMES + (INTERNAL_NAMES if set(INTERNAL_NAMES) <= set(table[0]) else ())

    def same(r: dict, fl: Floor) -> bool:
        E_ok = r["E"] == "" if fl.E is None else (r["E"] != "" and abs(float(r["E"]) / fl.E - 1) < 1e-6)
        return r["kind"] == fl.kind and E_ok and abs(float(r["friction"]) - fl.friction) < 1e-9

    out = []
    for fl in floors:
        match = [r for r in table if same(r, fl)]
        if not match:
            raise ConfigError(f"{path} has no row for the floor {fl.name}")
        out.append([float(match[0][k]) for k in names])
    return np.asarray(out, np.float32)


def evaluate_rows(cfg: SearchConfig, floors: list[Floor], params, runs: int, seed: int,
                  log=_log) -> list[dict]:
    """One row per floor (mean and std over runs that did not diverge); `params` is one vector
    for all floors or one row per floor (`per_floor_params`)."""
    params = np.asarray(params, np.float32)
    rows = []
    for gcfg, group in groups(cfg, floors):
        p = params[[floors.index(fl) for fl in group]] if params.ndim == 2 else params
        # one device call per floor kind, compile included: say what it is and how long it took
        log(f"{group[0].kind}: {len(group)} floor(s) x {runs} run(s) of {gcfg.objective.duration:g} s "
            f"in one batch (compiles first) ...")
        t0 = time.perf_counter()
        score = SweepEvaluator(gcfg)(p, floor_params_of(gcfg, group), runs, seed)
        log(f"{group[0].kind}: done in {time.perf_counter() - t0:.0f} s")
        for i, fl in enumerate(group):
            ok = ~np.asarray(score.diverged[i])
            row = row_of(fl)
            for k in ("f", "V", "P"):
                x = np.asarray(getattr(score, k)[i])[ok]
                row[f"{k}_mean"] = float(x.mean()) if x.size else float("nan")
                row[f"{k}_std"] = float(x.std()) if x.size else float("nan")
            row["diverged"] = int((~ok).sum())
            lost = int(np.sum(np.asarray(score.contact_overflow[i])))
            if lost and log is not None:  # counted among the diverged: say why
                log(f"{fl.name}: {lost} run(s) lost contacts with force at the contact cap of "
                    f"{gcfg.sim.max_contact_points} or at a link's {gcfg.floor.slots_per_link} block slots "
                    "(raise --set sim.max_contact_points, 0: no cap, or floor.slots_per_link)")
            rows.append(row)
    return rows


def search_rows(cfg: SearchConfig, floors: list[Floor], out: Path, log=None,
                report=None) -> tuple[int, list[dict]]:
    """An independent GA per floor (same seed, so the same first population on every floor),
    all floors of one kind in one batch; returns (exit code, rows in the order of `floors`).

    The hard group runs first: it costs seconds a generation against the soft group's tens, so a
    time-limited sweep finishes it before the soft one is cut. When a group is interrupted
    (SIGTERM, Ctrl-C) its floors still get rows, from the best so far, and the `generations`
    column says how far each got; the groups not started get none."""
    import jax

    from snake_mjx.optim.engine import rollout_objective

    log = log or _log
    found, ran = {}, set()  # floor -> row; kinds started
    code = 0
    for gcfg, group in sorted(groups(cfg, floors), key=lambda g: g[1][0].kind != "hard"):
        kind = group[0].kind
        per_run = jax.tree.map(lambda x: x[:, None], floor_params_of(gcfg, group))  # (R, 1)
        names = [f.name for f in group]
        search = Search(gcfg, out / kind, objective=rollout_objective(gcfg, floors=per_run),
                        names=names, seeds=[cfg.run.seed] * len(group), log=log, report=report)
        code = search.run()
        ran.add(kind)
        for fl, d in zip(group, run_dirs(out / kind, names)):
            if not (d / "best.json").exists():  # interrupted before its first generation
                continue
            best = json.loads((d / "best.json").read_text())
            generations = len((d / "history.csv").read_text().splitlines()) - 1
            found[fl] = {**row_of(fl), "f_mean": best["f"], "V_mean": best["V"], "P_mean": best["P"],
                         "generations": generations, **{
                             k: v for k, v in best.items() if k not in ("f", "V", "P", "seed", "floor")}}
        if code:
            left = [f.name for f in floors if f.kind not in ran]
            log(f"sweep interrupted in the {kind} group: its rows hold the best so far"
                + (f"; not started: {', '.join(left)}" if left else ""))
            break
    return code, [found[fl] for fl in floors if fl in found]


def rows_csv(rows: list[dict]) -> str:
    keys = list(dict.fromkeys(k for r in rows for k in r))
    buf = io.StringIO()
    w = csv.DictWriter(buf, fieldnames=keys, lineterminator="\n")
    w.writeheader()
    for r in rows:
        w.writerow({k: (f"{v:.9g}" if isinstance(v, float) else v) for k, v in r.items()})
    return buf.getvalue()
