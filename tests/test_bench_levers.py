"""perf_levers.LEVERS: the one table of levers that serves bench's flags, a row's ModelConfig and its
JSON. No jax work: configs only."""

import dataclasses

import pytest

from snake_mjx import bench
from snake_mjx.perf import levers as perf_levers
from snake_mjx.config import ModelConfig


def test_every_lever_is_a_field_of_its_config_section():
    cfg = ModelConfig()
    for name, section, kind, _ in perf_levers.LEVERS:
        fields = {f.name for f in dataclasses.fields(getattr(cfg, section))}
        assert name in fields, f"{name} is not a field of ModelConfig.{section}"
        assert isinstance(getattr(getattr(cfg, section), name), kind)


def test_flags_reach_the_config_and_the_json_and_none_keeps_the_default():
    levers = {"solver_loop": "unrolled", "timestep": 0.004, "slots_per_link": 24,
              "max_contact_points": 256, "iterations": None, "cone": None}
    soft = perf_levers.model_config("soft", "Newton", **levers)
    default = ModelConfig()
    assert soft.sim.solver_loop == "unrolled" and soft.sim.timestep == 0.004
    assert soft.sim.max_contact_points == 256 and soft.floor.slots_per_link == 24
    assert soft.sim.iterations == default.sim.iterations and soft.sim.cone == default.sim.cone
    row = perf_levers.levers_of(soft)
    assert {name for name, *_ in perf_levers.LEVERS} | {"solver"} == set(row)
    assert row["solver_loop"] == "unrolled" and row["slots_per_link"] == 24
    assert row["iterations"] == default.sim.iterations  # the value it ran with
    # 0 is a value, not "the default": the cap's 0 is no cap
    assert perf_levers.model_config("soft", "Newton", max_contact_points=0).sim.max_contact_points == 0
    # the hard floor has no block slots: the lever is ignored there and recorded as 0
    hard = perf_levers.model_config("hard", "Newton", **levers)
    assert hard.floor.kind == "hard" and perf_levers.levers_of(hard)["slots_per_link"] == 0


def test_an_unknown_lever_is_an_error_not_a_silent_default():
    with pytest.raises(TypeError, match="solver_loops"):
        perf_levers.model_config("soft", "Newton", solver_loops="unrolled")


def test_no_mjx_times_the_c_pool_alone(tmp_path):
    """--no-mjx: a device call times the C pools before its gated MJX rows compile."""
    import json
    out = tmp_path / "c.json"
    bench.main(["--floors", "hard", "--no-mjx", "--batches", "64", "--c-steps", "20",
                "--processes", "1", "--out", str(out)])
    rows = json.loads(out.read_text())["results"]
    assert [r["engine"] for r in rows] == ["mujoco-c"] and rows[0]["env_steps_per_s"] > 0
    with pytest.raises(SystemExit):
        bench.main(["--no-mjx", "--no-c"])


def test_the_fair_soft_pool_times_whole_rollouts_and_what_share_is_mujoco():
    """bench's fair CPU baseline: the near-robot floor in plain MuJoCo with its pool on the host,
    a whole rollout (settling included) timed in a worker process, MuJoCo's own share of it."""
    from snake_mjx.perf.cpu_pool import bench_c_pool_rollout

    r = bench_c_pool_rollout(0.02, 1, "CG", 5)
    assert r["engine"] == "mujoco-c-pool-rollout" and r["model"] == "near-robot block pool"
    assert r["steps"] == 10 + 125  # T / dt plus the settling (0.25 s at 2 ms)
    assert 0.0 < r["mujoco_share"] < 1.0 and r["rollouts_per_s"] > 0


def test_the_fair_hard_pool_checks_each_setting_against_the_package_solver_and_times_whole_rollouts():
    """On the hard floor the fair pool steps the same MJCF: the package's own setting is its
    reference (no deviation at all), another solver is compared with it, and a whole rollout
    is timed with the vectorised sensors."""
    from snake_mjx.perf.cpu_pool import bench_c_pool_rollout, c_pool_fidelity

    own = c_pool_fidelity("Newton", 4, "hard")
    assert own["floor"] == "hard" and own["passes"]
    assert own["com_deviation_over_path"] == 0.0 and own["min_tactile_corr"] == pytest.approx(1.0)
    other = c_pool_fidelity("CG", 5, "hard")
    assert other["com_deviation_over_path"] > 0.0  # a different solver, compared for real
    r = bench_c_pool_rollout(0.02, 1, "CG", 5, floor="hard")
    assert r["engine"] == "mujoco-c-pool-rollout" and r["floor"] == "hard" and r["model"] == "same MJCF"
    assert r["steps"] == 10 + 125 and 0.0 < r["mujoco_share"] < 1.0


def test_the_soft_pool_steps_the_slots_of_the_mjx_rows():
    """--slots-per-link reaches the fair pool too: its model has that many block slots a link
    (a pool of other slots would be another model than the MJX rows beside it), and the JSON
    says so; the hard floor has no slots and records 0."""
    from snake_mjx.perf.cpu_pool import bench_c_pool_rollout, c_pool_config
    from snake_mjx.physics.model import build_model

    default = c_pool_config("CG", 5)
    wider = c_pool_config("CG", 5, slots_per_link=default.floor.slots_per_link + 12)
    assert wider.floor.slots_per_link == default.floor.slots_per_link + 12
    n_links = default.robot.n_links
    blocks = lambda cfg: build_model(cfg)[0].nv  # noqa: E731  (one slide dof per block slot)
    assert blocks(wider) - blocks(default) == 12 * n_links
    assert c_pool_config("CG", 10, "hard", slots_per_link=48).floor.kind == "hard"
    r = bench_c_pool_rollout(0.02, 1, "CG", 5, slots_per_link=wider.floor.slots_per_link)
    assert r["slots_per_link"] == wider.floor.slots_per_link and r["steps"] == 10 + 125
    assert r["nv"] == blocks(wider)  # the model the worker process stepped
    assert bench_c_pool_rollout(0.02, 1, "CG", 10, floor="hard", slots_per_link=48)["slots_per_link"] == 0
