"""The optimisers a search can run, behind one interface: the paper's GA or an evosax strategy.

An `Optimizer` is five pure functions on a state pytree (evosax's init/ask/tell, with the key
kept in the state so that a checkpointed state resumes exactly):

    state = init(key)
    params, asked, state = ask(state)      # params (P, n_genes) in the genes' own units
    state = tell(state, asked, f)          # f (P,): smaller is better, inf for a diverged run
    params, f = best(state)                # the best individual told so far

plus `to_tree`/`from_tree`, a flat dict of arrays for orbax checkpoints. Every state has a
`generation` field, the generations told (the engine reads it).

The GA (`ga.py`, Sec. 4.2) keeps the genes on its 12-bit grid of their ranges. The evosax
strategies (CMA-ES, separable CMA-ES, SNES: distribution-based, so each generation is one
ask/tell with no initial evaluation) search an unbounded space y and the genes are
    x = low + (high - low) * r(y),   r(y) = 1 - |(y mod 2) - 1|,
a triangle wave that reflects y into [0, 1] at the box's walls: every asked individual lies in
the paper's ranges (W in [0, 2], F in [-0.2, 0.2], and `ga.internal_low`/`internal_high` for the
internal genes), r is continuous (no plateau of clipped values for the strategy to sit on), and
inside the box it is the identity up to the box's scale. The mean starts at the box's centre
(y = 0.5) with step size `ga.std_init` (in units of each gene's range; evosax's default 1.0);
every other hyper-parameter is evosax's default for the population size and number of genes.
"""

from __future__ import annotations

import functools
from typing import Any, Callable, NamedTuple

import jax
import jax.numpy as jnp

from snake_mjx.config import OPTIMIZERS, GAConfig
from snake_mjx.optim import ga


class Optimizer(NamedTuple):
    init: Callable[[jax.Array], Any]
    ask: Callable[[Any], tuple[jax.Array, Any, Any]]
    tell: Callable[[Any, Any, jax.Array], Any]
    best: Callable[[Any], tuple[jax.Array, jax.Array]]
    to_tree: Callable[[Any], dict]
    from_tree: Callable[[dict], Any]


def reflect(y: jax.Array) -> jax.Array:
    """The triangle wave r(y) of period 2 with r(0) = 0 and r(1) = 1: y folded into [0, 1]."""
    return 1.0 - jnp.abs(jnp.mod(y, 2.0) - 1.0)


# ---- the paper's GA ---------------------------------------------------------------------------
def _ga(cfg: GAConfig) -> Optimizer:
    def to_tree(s: ga.GAState) -> dict:
        return {"key": s.key, "genomes": s.genomes, "generation": s.generation,
                "best_genome": s.best_genome, "best_f": s.best_f}

    def from_tree(t: dict) -> ga.GAState:
        return ga.GAState(jnp.asarray(t["key"]), jnp.asarray(t["genomes"]).astype(bool),
                          jnp.asarray(t["generation"]), jnp.asarray(t["best_genome"]).astype(bool),
                          jnp.asarray(t["best_f"]))

    return Optimizer(
        init=lambda key: ga.init(key, cfg),
        ask=lambda s: (ga.ask(s, cfg), None, s),
        tell=lambda s, _, f: ga.tell(s, f, cfg),
        best=lambda s: (ga.params_of(s.best_genome, cfg), s.best_f),
        to_tree=to_tree, from_tree=from_tree)


# ---- evosax strategies ------------------------------------------------------------------------
class ESState(NamedTuple):
    key: jax.Array
    es: Any  # the evosax strategy's own state (a flax struct dataclass)
    generation: jax.Array  # () int32: generations told
    best_params: jax.Array  # (n_genes,) best individual told so far, in the genes' units
    best_f: jax.Array  # () its f (inf before the first tell)


def _strategy(cfg: GAConfig, n: int):
    from evosax.algorithms import CMA_ES, SNES, Sep_CMA_ES

    cls = {"cma_es": CMA_ES, "sep_cma_es": Sep_CMA_ES, "snes": SNES}[cfg.optimizer]
    strategy = cls(population_size=cfg.population, solution=jnp.zeros(n, jnp.float32))
    return strategy, strategy.default_params.replace(std_init=jnp.float32(cfg.std_init))


def _evosax(cfg: GAConfig) -> Optimizer:
    low, high = (jnp.asarray(b, jnp.float32) for b in ga.gene_bounds(cfg))
    n = low.size
    strategy, hyper = _strategy(cfg, n)
    to_params = lambda y: low + (high - low) * reflect(y)  # noqa: E731

    def init(key):
        key, sub = jax.random.split(key)
        es = strategy.init(sub, jnp.full(n, 0.5, jnp.float32), hyper)
        # strong dtypes (evosax starts some fields as Python scalars): a weakly typed leaf would
        # make the second generation, and a restored checkpoint, compile the step again
        es = jax.tree.map(lambda x: jnp.asarray(x, jnp.asarray(x).dtype), es)
        return ESState(key, es, jnp.zeros((), jnp.int32), to_params(jnp.full(n, 0.5, jnp.float32)),
                       jnp.asarray(jnp.inf, jnp.float32))

    def ask(s: ESState):
        key, sub = jax.random.split(s.key)
        y, es = strategy.ask(sub, s.es, hyper)
        return to_params(y), y, s._replace(key=key, es=es)

    def tell(s: ESState, y, f):
        key, sub = jax.random.split(s.key)
        es, _ = strategy.tell(sub, y, f, s.es, hyper)
        i = ga.ranking(f)[0]
        improved = jnp.isfinite(f[i]) & (f[i] < s.best_f)
        return ESState(key, es, s.generation + 1,
                       jnp.where(improved, to_params(y[i]), s.best_params),
                       jnp.where(improved, f[i], s.best_f))

    template = jax.eval_shape(init, jax.random.PRNGKey(0))
    paths, treedef = jax.tree_util.tree_flatten_with_path(template)

    def name(path) -> str:
        return "__".join(str(getattr(p, "name", getattr(p, "key", getattr(p, "idx", p)))) for p in path)

    names = [name(p) for p, _ in paths]

    def to_tree(s: ESState) -> dict:
        return dict(zip(names, jax.tree.leaves(s)))

    def from_tree(t: dict) -> ESState:
        missing = [k for k in names if k not in t]
        if missing:
            raise ValueError(f"not a checkpoint of {cfg.optimizer}: it lacks {', '.join(missing[:3])}")
        return jax.tree_util.tree_unflatten(treedef, [jnp.asarray(t[k]) for k in names])

    return Optimizer(init=init, ask=ask, tell=tell, best=lambda s: (s.best_params, s.best_f),
                     to_tree=to_tree, from_tree=from_tree)


@functools.lru_cache(maxsize=16)
def optimizer(cfg: GAConfig) -> Optimizer:
    """The optimiser `cfg.optimizer` names (config.OPTIMIZERS), with `cfg`'s settings."""
    if cfg.optimizer not in OPTIMIZERS:
        raise ValueError(f"optimizer must be one of {', '.join(OPTIMIZERS)}, got {cfg.optimizer!r}")
    return _ga(cfg) if cfg.optimizer == "ga" else _evosax(cfg)
