"""Pictures that need a rollout: a search's figures at its end, and a gait seen from above."""

from __future__ import annotations

import dataclasses
from pathlib import Path
from typing import Optional

import numpy as np

from snake_mjx.config import SearchConfig
from snake_mjx.viz import plots


def best_top_view(cfg: SearchConfig, params, path: Path, search_f: Optional[float] = None,
                  duration: Optional[float] = None) -> float:
    """Re-run `params` once (CPG perturbation key `run.seed`) with a trace and draw its links from
    above (Figures 12-13 style); returns the re-run's f.

    A search scores each individual on one draw of the initial CPG state, and its best f is the
    best of many draws, so a re-run usually scores worse: with `search_f` the title gives both."""
    import jax
    import jax.numpy as jnp

    from snake_mjx.physics.sim import Simulator
    from snake_mjx.rollout.loop import Rollout

    obj = cfg.objective if duration is None else dataclasses.replace(cfg.objective, duration=duration)
    ro = Rollout(Simulator(cfg.model), cfg.cpg, obj)
    score, tr = jax.jit(lambda p, k: ro.single(p, k, feedback=cfg.run.feedback, trace=True))(
        jnp.asarray(params), jax.random.PRNGKey(cfg.run.seed))
    f = float(score.f)
    title = (f"{cfg.floor.kind} floor, the best re-run: f = {f:.1f}, V = {float(score.V):.3f} m/s, "
             f"P = {float(score.P):.0f} W")
    if search_f is not None:
        title += f"\nits best draw in the search (best.json): f = {search_f:.1f}"
    plots.top_view(np.asarray(tr.link_pos), ro.dt, path, title)
    return f


def search_report(top_view: bool, duration: Optional[float] = None):
    """A `Search.report`: convergence.png of all runs and, with `top_view`, each run's best re-run
    once and drawn from above (top_view.png)."""

    def report(search, params: np.ndarray, history: np.ndarray) -> None:
        from snake_mjx.optim.engine import HISTORY_FIELDS
        from snake_mjx.optim.search import run_dirs

        cfg = search.cfg
        plots.convergence(dict(zip(search.names, history)), search.out / "convergence.png",
                          f"{cfg.floor.kind} floor, population {cfg.ga.population}, "
                          f"T = {cfg.objective.duration:g} s")
        if not top_view:
            return
        col = HISTORY_FIELDS.index("best_f")
        for p, h, d in zip(params, history, run_dirs(search.out, search.names)):
            search_f = float(np.nanmin(h[:, col])) if len(h) else None
            f = best_top_view(cfg, p, d / "top_view.png", search_f=search_f, duration=duration)
            if search_f is not None:
                search.log(f"{d / 'top_view.png'}: the best re-run once scores f = {f:.2f} against "
                           f"its best draw in the search, f = {search_f:.2f} (best.json)")

    return report
