"""The optimisers behind `--optimizer` (optim/strategies.py): each improves a known function
without leaving the genes' ranges, resumes exactly, and survives diverged (NaN) individuals.

The objective is test_search's cheap quadratic, so these test the optimisers' state handling
(evosax's CMA-ES, separable CMA-ES and SNES, and the paper's GA), not the physics.
"""

from __future__ import annotations

import dataclasses
import json

import jax
import jax.numpy as jnp
import numpy as np
import pytest

from snake_mjx.config import OPTIMIZERS, GAConfig, RunConfig, SearchConfig
from snake_mjx.optim import engine, ga
from snake_mjx.optim.search import Search
from snake_mjx.optim.strategies import optimizer, reflect
from snake_mjx.search import main
from test_search import files, quadratic

ES = [name for name in OPTIMIZERS if name != "ga"]


def cfg_of(name: str, generations=6, population=16, runs=1, every=2, internal=False) -> SearchConfig:
    return SearchConfig(ga=GAConfig(optimizer=name, population=population, generations=generations,
                                    truncation_rank=population // 2, internal_genes=internal),
                        run=RunConfig(runs=runs, checkpoint_every=every))


def run(cfg, out, objective=quadratic) -> int:
    return Search(cfg, out, objective=objective, log=lambda m: None).run()


def test_reflect_folds_every_real_into_the_box_continuously():
    y = jnp.linspace(-5.0, 5.0, 100_001)
    r = reflect(y)
    assert float(r.min()) >= 0.0 and float(r.max()) <= 1.0
    assert jnp.allclose(reflect(jnp.array([0.0, 0.25, 1.0, 1.25, -0.25, 2.0])),
                        jnp.array([0.0, 0.25, 1.0, 0.75, 0.25, 0.0]))
    assert float(jnp.max(jnp.abs(jnp.diff(r)))) <= float(y[1] - y[0]) * 1.0001  # Lipschitz 1


@pytest.mark.parametrize("name", OPTIMIZERS)
@pytest.mark.parametrize("internal", [False, True])
def test_every_optimizer_asks_inside_the_genes_ranges(name, internal):
    cfg = cfg_of(name, internal=internal).ga
    low, high = ga.gene_bounds(cfg)
    opt = optimizer(cfg)
    state = opt.init(jax.random.PRNGKey(1))
    ask, tell = jax.jit(opt.ask), jax.jit(opt.tell)
    for _ in range(3):
        params, asked, state = ask(state)
        assert params.shape == (cfg.population, len(low))
        assert np.all(np.asarray(params) >= low - 1e-6) and np.all(np.asarray(params) <= high + 1e-6)
        state = tell(state, asked, jnp.sum(params, -1))


@pytest.mark.parametrize("name", OPTIMIZERS)
def test_every_optimizer_improves_a_quadratic(name, tmp_path):
    exact = lambda p, k: quadratic(p, k, noise=0.0)  # noqa: E731
    assert run(cfg_of(name, generations=25), tmp_path, objective=exact) == 0
    h = np.loadtxt(tmp_path / "history.csv", delimiter=",", skiprows=1)
    best = json.loads((tmp_path / "best.json").read_text())
    assert best["f"] == pytest.approx(np.min(h[:, 1]), rel=1e-6)  # best.json is the best told
    assert best["f"] - 1 < 0.5 * (h[0, 1] - 1)  # distance to the target at least halved
    from snake_mjx.control.params import load_params

    p = load_params(tmp_path / "best.json")
    assert np.all(p >= ga.GENE_LOW) and np.all(p <= ga.GENE_HIGH)


@pytest.mark.parametrize("name", ES)
def test_resume_is_exact_for_every_strategy(name, tmp_path):
    straight, split = tmp_path / "straight", tmp_path / "split"
    assert run(cfg_of(name, generations=6, runs=2), straight) == 0
    assert run(cfg_of(name, generations=3, runs=2), split) == 0
    assert run(cfg_of(name, generations=6, runs=2), split) == 0  # from the checkpoint at 3
    for run_name in ("run_0", "run_1"):
        assert files(straight / run_name) == files(split / run_name)
    assert engine.make_generation(cfg_of(name, generations=6, runs=2).ga, quadratic, (0, 1))._cache_size() == 1


@pytest.mark.parametrize("name", ES)
def test_nan_individuals_rank_last_and_are_never_best(name, tmp_path):
    """A diverged rollout (NaN f) is told as the worst f, as the GA does: the search goes on, the
    history counts it, and best.json never holds it."""

    def half_nan(params, keys):
        fit = quadratic(params, keys)
        bad = params[..., 0] > 1.0  # about half the box
        return fit._replace(f=jnp.where(bad, jnp.nan, fit.f), diverged=bad)

    assert run(cfg_of(name, generations=5), tmp_path, objective=half_nan) == 0
    h = np.loadtxt(tmp_path / "history.csv", delimiter=",", skiprows=1)
    assert np.all(np.isfinite(h[:, 1])) and h[:, 6].sum() > 0
    best = json.loads((tmp_path / "best.json").read_text())
    assert np.isfinite(best["f"]) and best["W_t-p"] <= 1.0


def test_a_checkpoint_of_another_optimizer_is_refused(tmp_path):
    assert run(cfg_of("cma_es", generations=2), tmp_path) == 0
    with pytest.raises(Exception, match="another config|ga.optimizer"):
        from snake_mjx.optim.search import check_saved_config

        check_saved_config(tmp_path, cfg_of("snes", generations=2))


def test_a_bad_optimizer_name_is_one_error_line(tmp_path, capsys):
    with pytest.raises(SystemExit) as e:
        main(["--optimizer", "adam", "--out", str(tmp_path / "x")])
    assert e.value.code == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and err[0].startswith("error:") and "adam" in err[0]
    assert main(["--set", "ga.optimizer=adam", "--out", str(tmp_path / "y")]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and err[0].startswith("error:") and "cma_es" in err[0]


def test_saved_configs_without_an_optimizer_resume_as_the_ga():
    """Runs saved under schema version 4 or older predate `ga.optimizer`: they ran the GA."""
    from snake_mjx.config.files import dumps, loads

    text = dumps(cfg_of("cma_es"))
    old = "\n".join(line for line in text.splitlines()
                    if not line.startswith(("schema_version", "optimizer", "std_init")))
    assert loads(old).ga.optimizer == "ga"
    assert loads(text).ga.optimizer == "cma_es"
    assert dataclasses.replace(loads(old).ga, optimizer="cma_es") == loads(text).ga
