"""The GA operators (Sec. 4.2) and a run on a cheap known problem."""

import jax
import jax.numpy as jnp
import numpy as np
import pytest

from snake_mjx.optim import ga

CFG = ga.GAConfig(population=64, generations=60, truncation_rank=32, elite=2)


def test_encoding_round_trips_and_covers_exact_ranges():
    rng = np.random.default_rng(0)
    x = ga.GENE_LOW + (ga.GENE_HIGH - ga.GENE_LOW) * rng.random((100, 10), dtype=np.float32)
    bits = ga.encode(x)
    assert bits.shape == (100, 120) and bits.dtype == bool
    step = (ga.GENE_HIGH - ga.GENE_LOW) / 4095
    assert np.all(np.abs(np.asarray(ga.decode(bits)) - x) <= step / 2 + 1e-6)
    np.testing.assert_array_equal(np.asarray(ga.encode(ga.decode(bits))), np.asarray(bits))
    np.testing.assert_allclose(ga.decode(jnp.zeros(120, bool)), ga.GENE_LOW)
    np.testing.assert_allclose(ga.decode(jnp.ones(120, bool)), ga.GENE_HIGH, rtol=1e-6)
    # most significant bit first: only the first bit of gene 0 set -> 2048/4095 of the range
    one = jnp.zeros(120, bool).at[0].set(True)
    assert float(ga.decode(one)[0]) == pytest.approx(2.0 * 2048 / 4095)


def test_selection_probabilities_follow_the_ranking_formula():
    p = np.asarray(ga.selection_probabilities(10, 4))
    np.testing.assert_allclose(p, np.array([4, 3, 2, 1, 0, 0, 0, 0, 0, 0]) / 10)
    p = np.asarray(ga.selection_probabilities(64, 64))
    assert p.sum() == pytest.approx(1.0) and np.all(np.diff(p) < 0)


def test_operators_meet_their_rates_and_elites_survive():
    cfg = ga.GAConfig(population=400, truncation_rank=100, crossover_rate=0.7,
                      mutation_rate=0.01, elite=3)
    state = ga.init(jax.random.PRNGKey(0), cfg)
    f = jnp.arange(cfg.population, dtype=jnp.float32)[::-1]  # individual 399 is best
    new = ga.tell(state, f, cfg)
    # elites: the 3 best, unchanged, in rank order
    np.testing.assert_array_equal(np.asarray(new.genomes[:3]), np.asarray(state.genomes)[[399, 398, 397]])
    assert float(new.best_f) == 0.0
    np.testing.assert_array_equal(np.asarray(new.best_genome), np.asarray(state.genomes[399]))
    # statistics of the operators, with crossover off and on
    no_cross = ga.GAConfig(population=400, truncation_rank=100, crossover_rate=0.0, mutation_rate=0.01, elite=0)
    child = ga.tell(state, f, no_cross).genomes
    ranked = np.asarray(state.genomes)[np.argsort(np.asarray(f))]
    # each child is a copy of one parent of rank < k_t with ~1% of bits flipped
    dist = (np.asarray(child)[:, None, :] != ranked[None, :100, :]).mean(-1).min(1)
    assert dist.mean() == pytest.approx(0.01, abs=0.003)
    # with crossover rate 0.7, about 70% of children are mixtures (far from every parent)
    cross = ga.GAConfig(population=400, truncation_rank=100, crossover_rate=0.7, mutation_rate=0.0, elite=0)
    child = np.asarray(ga.tell(state, f, cross).genomes)
    dist = (child[:, None, :] != ranked[None, :100, :]).mean(-1).min(1)
    mixed = (dist > 0.1).mean()
    assert mixed == pytest.approx(0.7 * (1 - 1 / 100), abs=0.07)  # same two parents: no change


def test_nan_and_inf_rank_last():
    f = jnp.array([3.0, jnp.nan, 1.0, jnp.inf, 2.0])
    np.testing.assert_array_equal(np.asarray(ga.ranking(f)), [2, 4, 0, 1, 3])
    cfg = ga.GAConfig(population=5, truncation_rank=3, elite=1)
    state = ga.init(jax.random.PRNGKey(1), cfg)
    new = ga.tell(state, jnp.array([jnp.nan, jnp.nan, 5.0, jnp.inf, jnp.nan]), cfg)
    np.testing.assert_array_equal(np.asarray(new.genomes[0]), np.asarray(state.genomes[2]))
    assert float(new.best_f) == 5.0


def _run(cfg, key, target, use_scan):
    def objective(params):
        return jnp.sum(((params - target) / (ga.GENE_HIGH - ga.GENE_LOW)) ** 2, axis=-1)

    def gen(state, _):
        f = objective(ga.ask(state, cfg))
        return ga.tell(state, f, cfg), jnp.min(f)

    state = ga.init(key, cfg)
    if use_scan:
        return jax.lax.scan(gen, state, None, length=cfg.generations)
    bests = []
    step = jax.jit(lambda s: gen(s, None))
    for _ in range(cfg.generations):
        state, b = step(state)
        bests.append(b)
    return state, jnp.stack(bests)


def test_converges_on_a_known_target_and_best_never_worsens():
    target = jnp.asarray(ga.GENE_LOW + 0.3 * (ga.GENE_HIGH - ga.GENE_LOW))
    state, bests = _run(CFG, jax.random.PRNGKey(0), target, use_scan=False)
    bests = np.asarray(bests)
    assert bests[-1] < 0.05 * bests[0]
    assert np.all(np.diff(bests) <= 0)  # elitism: the population's best never gets worse
    scale = ga.GENE_HIGH - ga.GENE_LOW
    assert np.all(np.abs(np.asarray(ga.decode(state.best_genome)) - target) < 0.08 * scale)
    # the loop and the lax.scan versions are the same run; the same seed gives the same run
    state2, bests2 = _run(CFG, jax.random.PRNGKey(0), target, use_scan=True)
    np.testing.assert_array_equal(np.asarray(state2.genomes), np.asarray(state.genomes))
    np.testing.assert_allclose(np.asarray(bests2), bests)


@pytest.mark.parametrize("kw", [dict(population=1), dict(truncation_rank=100), dict(truncation_rank=0),
                                dict(elite=64), dict(mutation_rate=1.5), dict(generations=0)])
def test_bad_config_is_rejected(kw):
    with pytest.raises(ValueError):
        ga.GAConfig(**{"population": 64, **kw})


def test_internal_genes_extend_the_genome_on_their_ranges():
    cfg = ga.GAConfig(population=64, truncation_rank=32, internal_genes=True)
    low, high = ga.gene_bounds(cfg)
    assert len(low) == 15
    np.testing.assert_allclose(low[10:], cfg.internal_low, rtol=1e-6)
    np.testing.assert_allclose(high[10:], cfg.internal_high, rtol=1e-6)
    state = ga.init(jax.random.PRNGKey(0), cfg)
    assert state.genomes.shape == (64, 15 * cfg.bits)
    x = np.asarray(ga.ask(state, cfg))
    assert x.shape == (64, 15) and np.all(x >= low - 1e-6) and np.all(x <= high + 1e-6)
    np.testing.assert_allclose(ga.params_of(jnp.ones(180, bool), cfg), high, rtol=1e-6)
    assert ga.ask(ga.init(jax.random.PRNGKey(0), ga.GAConfig(population=8, truncation_rank=4)),
                  ga.GAConfig(population=8, truncation_rank=4)).shape == (8, 10)  # off by default
    with pytest.raises(ValueError, match="below"):
        ga.GAConfig(internal_low=(1.0, 1.0, 0.05, 0.1, 3.0))
