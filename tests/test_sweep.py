"""Floor sweeps and the robust objective: floors are a batch axis, no recompiles."""

from __future__ import annotations

import csv
import dataclasses
import os
import signal

import jax
import jax.numpy as jnp
import numpy as np
import pytest

from snake_mjx.optim import engine
from snake_mjx.optim import sweep
from snake_mjx.config import (FloorConfig, GAConfig, ModelConfig, ObjectiveConfig, RunConfig, SearchConfig,
                              SimConfig)
from snake_mjx.control.params import load_params
from snake_mjx.rollout.loop import Rollout
from snake_mjx.physics.sim import Simulator
from snake_mjx.optim.sweep import (Floor, SweepEvaluator, floor_params_of, group_cfg, parse_moduli,
                                   per_floor_params)
from snake_mjx.sweep import main
from conftest import SHORT_ROBOT

SHORT = ObjectiveConfig(duration=0.1, settle_time=0.2)
SOFT_SHORT = ObjectiveConfig(duration=0.06, settle_time=0.1)  # 80 soft steps: CI time
TABLE1_SOFT = "table1_soft"
# What these tests check is where each floor's numbers go and how the sweep is batched, the same
# code at any robot length: conftest's SHORT_ROBOT (this file took 532 s of a fresh-clone CI
# worker with the 15-link robot, 234 s alone with 6 links). The floor's own fidelity is
# tests/test_floor.py's.


def test_parse_moduli():
    vals = parse_moduli("1e3:1e5:3,hard")
    assert vals[-1] == "hard" and np.allclose(vals[:3], [1e3, 1e4, 1e5])
    from snake_mjx.config.files import ConfigError

    with pytest.raises(ConfigError):
        parse_moduli("1e3:1e2:4")
    with pytest.raises(ConfigError):
        parse_moduli("soft")


def test_soft_sweep_applies_each_members_floor_and_never_recompiles():
    # 12 block slots per link and 6 links (nv 88, against 574 with 36 slots and 15 links): what
    # is checked is where each member's floor numbers go, not the floor's fidelity
    # (tests/test_floor.py); 167 s of a CI worker with 15 links and 12 slots, 71 s alone now.
    # 12 slots are too few for the gait (cells touching a link find no slot), which the default
    # slots_overflow would score f = inf; "scored" simulates the runs as they come
    cfg = group_cfg(SearchConfig(robot=SHORT_ROBOT, floor=FloorConfig(slots_per_link=12, slots_overflow="scored"),
                                 objective=SOFT_SHORT), "soft")
    ev = SweepEvaluator(cfg)
    params = load_params(TABLE1_SOFT)
    swept = ev(params, floor_params_of(cfg, [Floor("soft", 3e3, 1.0), Floor("soft", 3e4, 1.0)]),
               runs=1, seed=0)
    assert not swept.diverged.any()
    z = np.asarray(swept.com_start[:, 0, 2])
    assert z[0] < z[1] - 0.003  # the softer floor: the robot rests deeper
    # member 1's floor in another sweep, beside a new modulus and friction: the same score as
    # inside the first sweep, from the same compiled program
    other = ev(params, floor_params_of(cfg, [Floor("soft", 3e4, 1.0), Floor("soft", 1e5, 0.8)]), runs=1, seed=0)
    assert float(other.f[0, 0]) == pytest.approx(float(swept.f[1, 0]), rel=1e-4)
    assert float(other.f[1, 0]) != pytest.approx(float(other.f[0, 0]), rel=1e-3)
    assert ev.jitted._cache_size() == 1


def test_hard_sweep_member_equals_a_single_floor_run():
    """A friction sweep on the hard floor: member k against Rollout.single on a model whose
    own floor is member k's. Feedback off: on the hard floor the rigid chain's contact forces
    are nearly indeterminate, so with feedback a batch of 2 and a batch of 1 round apart by
    several % within 0.1 s (README, "Known limits"), which is not what this test is about."""
    cfg = group_cfg(SearchConfig(robot=SHORT_ROBOT, objective=SHORT, run=RunConfig(feedback=False)), "hard")
    params = load_params(TABLE1_SOFT)
    ev = SweepEvaluator(cfg)
    floors = floor_params_of(cfg, [Floor("hard", None, 0.4), Floor("hard", None, 1.0)])
    swept = ev(params, floors, runs=1, seed=0)
    model = ModelConfig(robot=SHORT_ROBOT, floor=FloorConfig(kind="hard", friction=1.0))
    ro = Rollout(Simulator(model), cfg.cpg, SHORT)
    key = jax.random.split(jax.random.PRNGKey(0), 1)[0]
    alone = jax.jit(lambda p, k: ro.single(p, k, feedback=False))(jnp.asarray(params), key)
    assert float(swept.f[1, 0]) == pytest.approx(float(alone.f), rel=1e-4)
    assert float(swept.f[0, 0]) != pytest.approx(float(alone.f), rel=1e-3)  # friction matters
    # one parameter vector per floor (a search sweep's optima): floor k runs its own vector,
    # in the same compiled program
    per_floor = ev(np.stack([params * 0.5, params]), floors, runs=1, seed=0)
    halved = ev(params * 0.5, floors, runs=1, seed=0)
    assert float(per_floor.f[0, 0]) == pytest.approx(float(halved.f[0, 0]), rel=1e-5)
    assert float(per_floor.f[1, 0]) == pytest.approx(float(swept.f[1, 0]), rel=1e-5)
    assert ev.jitted._cache_size() == 1


def test_per_floor_params_reads_a_search_sweeps_rows_by_floor(tmp_path):
    from snake_mjx.config.files import ConfigError
    from snake_mjx.control.cpg import PARAM_NAMES

    rows = [("soft", "1930.69773", 0.1), ("hard", "", 0.2)]
    (tmp_path / "sweep.csv").write_text("kind,E,friction,f_mean," + ",".join(PARAM_NAMES) + "\n" + "".join(
        f"{k},{E},1,700," + ",".join(str(v + i) for i in range(10)) + "\n" for k, E, v in rows))
    got = per_floor_params(tmp_path / "sweep.csv", [Floor("hard", None, 1.0), Floor("soft", 1930.6977288832495, 1.0)])
    np.testing.assert_allclose(got[:, 0], [0.2, 0.1])
    np.testing.assert_allclose(got[1], 0.1 + np.arange(10), rtol=1e-6)
    with pytest.raises(ConfigError, match="no row for the floor E_5000"):
        per_floor_params(tmp_path / "sweep.csv", [Floor("soft", 5e3, 1.0)])
    with pytest.raises(ConfigError, match="hard_mu_0.5"):
        per_floor_params(tmp_path / "sweep.csv", [Floor("hard", None, 0.5)])


def hard_cfg(generations: int, **run) -> SearchConfig:
    return SearchConfig(robot=SHORT_ROBOT, objective=ObjectiveConfig(duration=0.2),
                        ga=GAConfig(population=4, generations=generations, truncation_rank=2),
                        run=RunConfig(checkpoint_every=1, **run))


def test_robust_objective_is_the_mean_or_max_of_per_floor_f():
    frictions = (0.4, 1.0)
    cfg = hard_cfg(1, floor_friction=frictions)
    params = jnp.broadcast_to(jnp.asarray(load_params(TABLE1_SOFT)), (1, 2, 10))
    params = params.at[0, 1].multiply(0.5)
    keys = jax.random.split(jax.random.PRNGKey(3), 2)[None]
    # called eagerly, both objectives run one compiled flat batch of 4 (engine.flat_population)
    robust = engine.rollout_objective(cfg)(params, keys)  # (1, 2) over both floors
    # the same individuals, one floor per run
    single = dataclasses.replace(cfg, run=RunConfig())
    per_run = engine.floor_set_per_run(single, frictions)
    per_floor = engine.rollout_objective(single, floors=per_run)(
        jnp.concatenate([params, params]), jnp.concatenate([keys, keys]))  # (2 floors, 2)
    np.testing.assert_allclose(robust.f[0], per_floor.f.mean(0), rtol=1e-5)
    f = jnp.stack([per_floor.f[0], per_floor.f[1]], -1)
    np.testing.assert_allclose(engine.aggregate_floors(f, "max"), per_floor.f.max(0))
    assert float(engine.aggregate_floors(jnp.array([1.0, jnp.nan]), "mean")) == np.inf


def test_sweep_search_stops_on_sigterm_keeps_rows_and_resumes_exactly(tmp_path, capsys, monkeypatch):
    common = ["--E", "hard", "--friction", "0.5,1.0", "--mode", "search", "--population", "4",
              "--duration", "0.2", "--set", "run.checkpoint_every=1", "--set", f"robot.n_links={SHORT_ROBOT.n_links}"]
    assert main(common + ["--generations", "2", "--out", str(tmp_path / "straight")]) == 0

    # SIGTERM during the first generation (as a device call's time limit sends it): the sweep
    # checkpoints after that generation and still writes sweep.csv with the best so far
    def log_then_terminate(msg):
        print(msg, flush=True)
        if "gen    1/" in msg:
            os.kill(os.getpid(), signal.SIGTERM)

    monkeypatch.setattr(sweep, "_log", log_then_terminate)
    assert main(common + ["--generations", "2", "--out", str(tmp_path / "split")]) == 128 + signal.SIGTERM
    monkeypatch.undo()
    partial = list(csv.DictReader((tmp_path / "split" / "sweep.csv").open()))
    assert [r["friction"] for r in partial] == ["0.5", "1"]
    assert [r["generations"] for r in partial] == ["1", "1"]
    assert main(common + ["--generations", "2", "--out", str(tmp_path / "split")]) == 0
    assert "resuming" in capsys.readouterr().out
    for name in ("hard/hard_mu_0.5/history.csv", "hard/hard_mu_1/best.json", "sweep.csv"):
        assert (tmp_path / "straight" / name).read_text() == (tmp_path / "split" / name).read_text()
    assert (tmp_path / "split" / "sweep_fVP.png").stat().st_size > 0
    assert (tmp_path / "split" / "sweep_params.png").stat().st_size > 0
    # another floor list into the same folder is refused
    assert main(common[:2] + ["--friction", "0.3"] + common[4:] + ["--generations", "2", "--out",
                str(tmp_path / "split")]) == 2
