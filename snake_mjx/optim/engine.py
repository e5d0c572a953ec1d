"""One generation as one jitted device call, for R independent runs side by side.

`SearchState` batches an optimiser's state (`strategies`: the GA of Sec. 4.2 or an evosax
strategy) over runs (seeds, or floors in a sweep); a generation is `ask -> objective -> tell` for
all runs at once, and returns one history row per run. The objective is a function `(params (R, P, n_genes), keys (R, P, 2)) -> Fitness (R, P)`: the
batched rollout (`rollout_objective`) or, in tests, a cheap known problem.

CPG-noise keys are `fold_in(run key, generation)`, so a generation's evaluation depends only on
the state it starts from: resuming from a checkpoint repeats the uninterrupted run exactly.
"""

from __future__ import annotations

import dataclasses
import functools
from typing import Any, Callable, NamedTuple, Optional

import jax
import jax.numpy as jnp
import numpy as np

from snake_mjx.config import GAConfig, RunConfig, SearchConfig
from snake_mjx.optim import ga
from snake_mjx.optim.strategies import optimizer
from snake_mjx.physics.floor import FloorParams
from snake_mjx.optim.sharding import over_devices

# Columns of a run's history (one row per generation); f statistics are over finite f.
# `diverged` counts the individuals scored f = inf; `lost_contacts` how many of those lost a
# contact with force at the contact cap or the block slots rather than going non-finite
# (NaN in the rows of a checkpoint written before the column existed).
HISTORY_FIELDS = ("generation", "best_f", "mean_f", "worst_f", "best_V", "best_P", "diverged", "lost_contacts")


class Fitness(NamedTuple):
    """Objective values of a population, each (R, P)."""

    f: jax.Array
    V: jax.Array
    P: jax.Array
    diverged: jax.Array
    lost_contacts: jax.Array  # bool: lost a contact with force (Score.contact_overflow)


Objective = Callable[[jax.Array, jax.Array], Fitness]


class SearchState(NamedTuple):
    """Optimiser state of R runs (leading axis) and what is known about each run's best."""

    opt: Any  # the optimiser's state (strategies.Optimizer), batched over runs
    best_V: jax.Array  # (R,) V of the best individual
    best_P: jax.Array  # (R,) P of the best individual
    best_generation: jax.Array  # (R,) int32: generation (0-based) that found it, -1 before


def init(seeds, cfg: GAConfig) -> SearchState:
    """Fresh state for runs with these integer seeds."""
    keys = jnp.stack([jax.random.fold_in(jax.random.PRNGKey(s), 0) for s in seeds])
    state = jax.vmap(optimizer(cfg).init)(keys)
    n = len(seeds)
    # explicit dtypes: a weakly typed float here would make the second generation compile again
    return SearchState(state, jnp.full(n, jnp.nan, jnp.float32), jnp.full(n, jnp.nan, jnp.float32),
                       jnp.full(n, -1, jnp.int32))


def eval_keys(seeds) -> jax.Array:
    """(R, 2) per-run keys of the CPG-state perturbation (independent of the GA's keys)."""
    return jnp.stack([jax.random.fold_in(jax.random.PRNGKey(s), 1) for s in seeds])


def generation(state: SearchState) -> jax.Array:
    """(R,) int32: generations told so far, per run."""
    return _generation(state.opt)


def _generation(opt_state) -> jax.Array:
    return opt_state.generation  # every optimiser's state has it (strategies.py)


def best_params(state: SearchState, cfg: GAConfig) -> tuple[jax.Array, jax.Array]:
    """(params (R, n_genes), f (R,)) of each run's best individual told so far."""
    return jax.vmap(optimizer(cfg).best)(state.opt)


def ask(state: SearchState, cfg: GAConfig, run_keys: jax.Array):
    """(params (R, P, n_genes), keys (R, P, 2), asked, optimiser state): what a generation scores,
    every run's population and its members' CPG-perturbation keys (fresh each generation), with
    what `tell` needs of the asking."""
    params, asked, opt = jax.vmap(optimizer(cfg).ask)(state.opt)  # n_genes: 10, or 15
    keys = jax.vmap(lambda k, g: jax.random.split(jax.random.fold_in(k, g), cfg.population))(
        run_keys, _generation(state.opt))
    return params, keys, asked, opt


def generation_inputs(state: SearchState, cfg: GAConfig, run_keys: jax.Array):
    """(params (R, P, n_genes), keys (R, P, 2)): what the next generation scores."""
    return ask(state, cfg, run_keys)[:2]


def history_rows(generation: jax.Array, fit: Fitness) -> jax.Array:
    """(R, len(HISTORY_FIELDS)) statistics of one evaluated generation."""
    ok = jnp.isfinite(fit.f)
    best = jax.vmap(lambda f: ga.ranking(f)[0])(fit.f)
    take = lambda x: jnp.take_along_axis(x, best[:, None], 1)[:, 0]  # noqa: E731
    n_ok = jnp.sum(ok, 1)
    mean = jnp.where(n_ok > 0, jnp.sum(jnp.where(ok, fit.f, 0.0), 1) / jnp.maximum(n_ok, 1), jnp.nan)
    worst = jnp.where(n_ok > 0, jnp.max(jnp.where(ok, fit.f, -jnp.inf), 1), jnp.nan)
    best_f = jnp.where(n_ok > 0, take(fit.f), jnp.nan)
    return jnp.stack([generation.astype(jnp.float32), best_f, mean, worst,
                      take(fit.V), take(fit.P), jnp.sum(~ok, 1).astype(jnp.float32),
                      jnp.sum(fit.lost_contacts, 1).astype(jnp.float32)], axis=1)


@functools.lru_cache(maxsize=16)
def repeated(objective: Objective, k: int) -> Objective:
    """The objective of the mean of `k` draws: each individual scored with k keys split from its
    own, f the mean of the k (inf when any diverged: `jnp.mean` of an inf), V and P the mean,
    diverged if any was. k = 1 is `objective` itself. Cached, so that one search's generations
    (and a resumed one in the same process) share one compiled program."""
    if k == 1:
        return objective

    def mean_of_k(params, keys):
        R, P, n = params.shape
        many = jnp.broadcast_to(params[:, :, None], (R, P, k, n)).reshape(R, P * k, n)
        subkeys = jax.vmap(jax.vmap(lambda key: jax.random.split(key, k)))(keys).reshape(R, P * k, -1)
        fit = objective(many, subkeys)
        shape = lambda x: x.reshape(R, P, k)  # noqa: E731
        f = jnp.where(jnp.isfinite(shape(fit.f)), shape(fit.f), jnp.inf)
        return Fitness(jnp.mean(f, -1), jnp.mean(shape(fit.V), -1), jnp.mean(shape(fit.P), -1),
                       jnp.any(shape(fit.diverged), -1), jnp.any(shape(fit.lost_contacts), -1))

    return mean_of_k


def make_generation(cfg: GAConfig, objective: Objective, seeds: tuple):
    """Jitted `state -> (next state, history rows (R, k))`: one generation of every run.

    Cached on its (hashable) arguments, so searches of one config in one process share the
    compiled program (a resumed or repeated run compiles nothing); how many generations a search
    runs is not part of the program, so a search continued with more shares it too."""
    return _make_generation(dataclasses.replace(cfg, generations=1), objective, tuple(seeds))


@functools.lru_cache(maxsize=16)
def _make_generation(cfg: GAConfig, objective: Objective, seeds: tuple):
    run_keys = eval_keys(seeds)

    opt = optimizer(cfg)

    def generation(state: SearchState):
        params, keys, asked, asked_state = ask(state, cfg, run_keys)
        fit = objective(params, keys)
        f = jnp.where(jnp.isfinite(fit.f), fit.f, jnp.inf)  # NaN ranks last and is never best
        fit = fit._replace(f=f)
        rows = history_rows(_generation(state.opt), fit)
        nxt = jax.vmap(opt.tell)(asked_state, asked, f)
        improved = jax.vmap(opt.best)(nxt)[1] < jax.vmap(opt.best)(state.opt)[1]
        col = {k: i for i, k in enumerate(HISTORY_FIELDS)}  # the generation's best V and P
        new = SearchState(
            nxt,
            jnp.where(improved, rows[:, col["best_V"]], state.best_V),
            jnp.where(improved, rows[:, col["best_P"]], state.best_P),
            jnp.where(improved, _generation(state.opt), state.best_generation),
        )
        return new, rows

    return jax.jit(generation)


RECORD_KEYS = ("best_V", "best_P", "best_generation")


def to_tree(state: SearchState, history: np.ndarray, cfg: GAConfig) -> dict:
    """A flat dict of arrays for the checkpoint (no NamedTuples: any reader can restore it): the
    optimiser's own keys (for the GA: key, genomes, generation, best_genome, best_f), the best's
    V, P and generation, and the history."""
    return {**optimizer(cfg).to_tree(state.opt), "best_V": state.best_V, "best_P": state.best_P,
            "best_generation": state.best_generation, "history": history}


def from_tree(tree: dict, cfg: GAConfig) -> tuple[SearchState, np.ndarray]:
    """The state and history of a checkpoint written by `to_tree` under the same `cfg`; a
    history written before a column of HISTORY_FIELDS existed gets NaN in it (not known)."""
    opt = optimizer(cfg).from_tree({k: v for k, v in tree.items() if k not in RECORD_KEYS + ("history",)})
    state = SearchState(opt, *(jnp.asarray(tree[k]) for k in RECORD_KEYS))
    history = np.asarray(tree["history"], np.float32)
    missing = len(HISTORY_FIELDS) - history.shape[-1]
    if missing < 0:
        raise ValueError(f"a checkpoint history of {history.shape[-1]} columns: this snake_mjx knows "
                         f"{len(HISTORY_FIELDS)} ({', '.join(HISTORY_FIELDS)})")
    if missing:
        history = np.concatenate([history, np.full(history.shape[:-1] + (missing,), np.nan, np.float32)], -1)
    return state, history


@functools.lru_cache(maxsize=16)
def flat_population(model, cpg_cfg, objective, feedback: bool):
    """Jitted scores of a flat batch `(params (B, 10), keys (B, 2), floors (B,))`, the batch split
    over every device (padding when it does not divide). Cached per configuration, so objectives
    that differ only in how they arrange the batch share one compiled program when called
    eagerly; inside another jit it is traced inline."""
    from snake_mjx.rollout.loop import Rollout
    from snake_mjx.physics.sim import Simulator

    ro = Rollout(Simulator(model), cpg_cfg, objective)
    return jax.jit(over_devices(lambda p, k, f: ro.population(p, k, f, feedback=feedback)))


def aggregate_floors(f: jax.Array, how: str) -> jax.Array:
    """f over the last (floor) axis: the mean, or the worst case ('max'); a diverged floor
    (non-finite f) makes the individual's f inf either way."""
    f = jnp.where(jnp.isfinite(f), f, jnp.inf)
    return jnp.mean(f, -1) if how == "mean" else jnp.max(f, -1)


def rollout_objective(cfg: SearchConfig, floors: Optional[FloorParams] = None,
                      aggregate: Optional[str] = None) -> Objective:
    """See `_rollout_objective`; the same model, objective and floors give the same (cached)
    function, whatever the optimiser's and the run's bookkeeping settings (so a search continued
    with more generations, or another optimiser in the same process, compiles no new rollout)."""
    key = None if floors is None else tuple(
        (tuple(np.shape(x)), tuple(np.asarray(x, np.float64).ravel().tolist())) for x in floors)
    run = dataclasses.replace(RunConfig(), floor_E=cfg.run.floor_E, floor_friction=cfg.run.floor_friction,
                              feedback=cfg.run.feedback, aggregate=cfg.run.aggregate)
    return _rollout_objective(dataclasses.replace(cfg, ga=GAConfig(), run=run), key, aggregate)


@functools.lru_cache(maxsize=16)
def _rollout_objective(cfg: SearchConfig, floors_key, aggregate: Optional[str]) -> Objective:
    """The batched rollout as an Objective: f, V, P of every individual of every run.

    `floors` holds each run's floor set as FloorParams of shape (R, F) (None: every run on the
    floors of `cfg.run.floor_E` / `floor_friction`, or on `cfg.floor`); each individual is
    simulated on its run's F floors and its f is the mean (or, with aggregate='max', the worst)
    over them, V and P the mean. The whole batch R * P * F is one `vmap` (`flat_population`).
    `aggregate` defaults to `cfg.run.aggregate`.
    """
    from snake_mjx.physics.floor import floor_set

    shared = floor_set(cfg.floor, cfg.robot, cfg.run.floor_E, cfg.run.floor_friction)  # (F,)
    floors = None if floors_key is None else FloorParams(
        *(jnp.asarray(np.reshape(v, shape), jnp.float32) for shape, v in floors_key))
    if aggregate is None:
        aggregate = cfg.run.aggregate
    if aggregate not in ("mean", "max"):
        raise ValueError(f"aggregate must be 'mean' or 'max', got {aggregate!r}")

    population = flat_population(cfg.model, cfg.cpg, cfg.objective, cfg.run.feedback)

    def objective(params, keys):
        R, P, n = params.shape
        fl = floors
        if fl is None:
            fl = jax.tree.map(lambda x: jnp.broadcast_to(x, (R, x.shape[0])), shared)
        F = fl.spring_constant.shape[1]
        flat_params = jnp.broadcast_to(params[:, :, None], (R, P, F, n)).reshape(-1, n)
        flat_keys = jnp.broadcast_to(keys[:, :, None], (R, P, F, keys.shape[-1])).reshape(-1, keys.shape[-1])
        flat_floor = jax.tree.map(lambda x: jnp.broadcast_to(x[:, None], (R, P, F)).reshape(-1), fl)
        s = population(flat_params, flat_keys, flat_floor)
        shape = lambda x: x.reshape(R, P, F)  # noqa: E731
        f, V, Pw, div = shape(s.f), shape(s.V), shape(s.P), shape(s.diverged)
        return Fitness(aggregate_floors(f, aggregate), jnp.mean(V, -1), jnp.mean(Pw, -1),
                       jnp.any(div, -1), jnp.any(shape(s.contact_overflow), -1))

    return objective


def floor_set_per_run(cfg: SearchConfig, frictions=(), youngs_moduli=()) -> FloorParams:
    """(R, 1) FloorParams: run r on the r-th of these floors (a sweep's one floor per run)."""
    from snake_mjx.physics.floor import floor_set

    return jax.tree.map(lambda x: x[:, None], floor_set(cfg.floor, cfg.robot, youngs_moduli, frictions))

