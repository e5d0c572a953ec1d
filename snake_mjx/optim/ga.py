"""The genetic algorithm of Sec. 4.2 as pure JAX functions on a state pytree.

Genotype: each of the 10 parameters of Eq. 3 is a 12-bit unsigned integer (most significant bit
first) mapped linearly onto its range, W_* in [0, 2] and F_* in [-0.2, 0.2]; the genome is their
concatenation (120 bits); with `GAConfig.internal_genes`, 5 more parameters (Eq. 9's internal
ones, on their configured ranges) follow (180 bits). One generation: rank by fitness = -f (a diverged individual, f = inf or
NaN, ranks last), keep the `elite` best unchanged, and fill the rest by ranking selection with
truncation rank k_t (p_k proportional to k_t - k for ranks k < k_t, zero from k_t on: the
"constant rate" decrease of Sec. 4.2), uniform crossover, and bit-flip ("simple") mutation.

Like evosax's `ask`/`tell`: `init(key, cfg)` makes the state, `ask(state, cfg)` decodes the
population to evaluate, `tell(state, f, cfg)` returns the next state. Keys are split explicitly,
so the same seed gives the same run.
"""

from __future__ import annotations

from typing import NamedTuple

import jax
import jax.numpy as jnp
import numpy as np

from snake_mjx.config import GAConfig  # noqa: F401  (re-exported: the GA's settings)

GENE_LOW = np.array([0.0] * 6 + [-0.2] * 4, np.float32)  # Sec. 4.2
GENE_HIGH = np.array([2.0] * 6 + [0.2] * 4, np.float32)


def gene_bounds(cfg: GAConfig) -> tuple[np.ndarray, np.ndarray]:
    """(low, high) of every gene: Eq. 3's 10, then the internal ones if they are searched."""
    if not cfg.internal_genes:
        return GENE_LOW, GENE_HIGH
    return (np.concatenate([GENE_LOW, np.asarray(cfg.internal_low, np.float32)]),
            np.concatenate([GENE_HIGH, np.asarray(cfg.internal_high, np.float32)]))


def params_of(genomes, cfg: GAConfig) -> jax.Array:
    """(..., n_genes) parameter values of genomes under `cfg` (bits and ranges)."""
    return decode(genomes, cfg.bits, *gene_bounds(cfg))


class GAState(NamedTuple):
    key: jax.Array
    genomes: jax.Array  # (population, n_genes * bits) bool: the population to evaluate next
    generation: jax.Array  # () int32: generations told so far
    best_genome: jax.Array  # (n_genes * bits,) best ever
    best_f: jax.Array  # () objective f of best_genome (inf before the first tell)


def encode(values, bits: int = 12, low=GENE_LOW, high=GENE_HIGH) -> jax.Array:
    """(..., n) values -> (..., n * bits) bools, rounding to the nearest of 2^bits levels."""
    levels = 2**bits - 1
    q = jnp.round((jnp.asarray(values) - low) / (high - low) * levels)
    q = jnp.clip(q, 0, levels).astype(jnp.int32)
    shifts = jnp.arange(bits - 1, -1, -1)
    return ((q[..., None] >> shifts) & 1).astype(bool).reshape(*q.shape[:-1], -1)


def decode(genomes, bits: int = 12, low=GENE_LOW, high=GENE_HIGH) -> jax.Array:
    """(..., n * bits) bools -> (..., n) float32 values in [low, high] (both ends reachable)."""
    g = jnp.asarray(genomes).reshape(*jnp.shape(genomes)[:-1], -1, bits).astype(jnp.int32)
    q = jnp.sum(g << jnp.arange(bits - 1, -1, -1), axis=-1)
    return low + (high - low) * q.astype(jnp.float32) / (2**bits - 1)


def selection_probabilities(population: int, truncation_rank: int) -> jax.Array:
    """p_k for ranks k = 0 (best) .. population-1: (k_t - k) / sum, zero for k >= k_t."""
    k = jnp.arange(population)
    w = jnp.maximum(truncation_rank - k, 0).astype(jnp.float32)
    return w / jnp.sum(w)


def ranking(f: jax.Array) -> jax.Array:
    """Indices from best (smallest f) to worst; NaN and inf (diverged) go last, ties by index."""
    bad = ~jnp.isfinite(f)
    return jnp.lexsort((jnp.arange(f.size), jnp.where(bad, 0.0, f), bad))


def init(key: jax.Array, cfg: GAConfig) -> GAState:
    n_genes = len(gene_bounds(cfg)[0])
    key, sub = jax.random.split(key)
    genomes = jax.random.bernoulli(sub, 0.5, (cfg.population, n_genes * cfg.bits))
    return GAState(key, genomes, jnp.zeros((), jnp.int32), genomes[0], jnp.asarray(jnp.inf, jnp.float32))


def ask(state: GAState, cfg: GAConfig) -> jax.Array:
    """(population, n_genes) parameters to evaluate."""
    return params_of(state.genomes, cfg)


def tell(state: GAState, f: jax.Array, cfg: GAConfig) -> GAState:
    """Next state from the objective f (smaller is better, fitness = -f) of `state.genomes`."""
    P, L = state.genomes.shape
    key, k_sel, k_mask, k_do, k_mut = jax.random.split(state.key, 5)
    order = ranking(f)
    ranked = state.genomes[order]
    n_child = P - cfg.elite
    probs = selection_probabilities(P, cfg.truncation_rank)
    parents = jax.random.choice(k_sel, P, shape=(n_child, 2), p=probs)  # ranks of the parents
    a, b = ranked[parents[:, 0]], ranked[parents[:, 1]]
    take_b = jax.random.bernoulli(k_mask, 0.5, (n_child, L))  # uniform crossover mask
    cross = jax.random.bernoulli(k_do, cfg.crossover_rate, (n_child, 1))
    child = jnp.where(cross & take_b, b, a)
    flip = jax.random.bernoulli(k_mut, cfg.mutation_rate, (n_child, L))
    child = child ^ flip
    genomes = jnp.concatenate([ranked[: cfg.elite], child], axis=0)
    best = order[0]
    improved = jnp.isfinite(f[best]) & (f[best] < state.best_f)
    return GAState(
        key=key,
        genomes=genomes,
        generation=state.generation + 1,
        best_genome=jnp.where(improved, state.genomes[best], state.best_genome),
        best_f=jnp.where(improved, f[best], state.best_f),
    )
