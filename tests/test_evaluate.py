"""`python -m snake_mjx.evaluate` end to end (tiny horizon) and its input errors."""

import json
import subprocess
import sys
from pathlib import Path

import pytest

from snake_mjx.control.params import paper_set_path
from snake_mjx.evaluate import main

ROOT = Path(__file__).resolve().parents[1]
HARD = paper_set_path("table1_hard")


def test_evaluate_cli_writes_runs(tmp_path, capsys):
    out = tmp_path / "eval.json"
    assert main(["--floor", "hard", "--params", str(HARD), "--duration", "0.2", "--runs", "2",
                 "--seed", "3", "--out", str(out), "--progress-every", "0.15"]) == 0
    res = json.loads(out.read_text())
    assert len(res["runs"]) == 2 and res["floor"] == "hard" and res["feedback"] is True
    for r in res["runs"]:
        assert not r["diverged"] and r["f"] > 0 and r["P"] > 0
        assert r["f"] == pytest.approx(100 / r["V"] + r["P"], rel=1e-4)  # Eq. 4 with A=100, B=1
    assert res["runs"][0]["f"] != res["runs"][1]["f"]  # perturbed initial CPG states differ
    assert res["params"]["W_y-p"] == pytest.approx(1.40)
    printed = capsys.readouterr()
    assert "mean" in printed.out
    progress = [line for line in printed.err.splitlines() if "simulated" in line]
    # every 0.15 s of the 0.25 s of settling and T = 0.2 s: three segments of one compiled
    # program (a shorter last segment is tests/test_rollout.py's), the first with the compiles,
    # the later ones with the time left
    assert len(progress) == 3 and progress[-1].startswith("t =    0.45 / 0.45 s simulated")
    assert "compiles included" in progress[0] and all("s left" in line for line in progress[1:])
    assert "0.25 s of settling, then T = 0.2 s" in printed.err


def test_evaluate_rejects_bad_parameter_files(tmp_path):
    bad = tmp_path / "bad.json"
    bad.write_text(json.dumps({"W_t-p": 1.0, "W_x": 2.0}))
    proc = subprocess.run([sys.executable, "-m", "snake_mjx.evaluate", "--floor", "soft", "--params", str(bad)],
                          capture_output=True, text=True, cwd=ROOT)
    assert proc.returncode == 2
    assert "missing" in proc.stderr and "W_x" in proc.stderr
    proc = subprocess.run([sys.executable, "-m", "snake_mjx.evaluate", "--floor", "mud", "--params", str(HARD)],
                          capture_output=True, text=True, cwd=ROOT)
    assert proc.returncode == 2 and "invalid choice" in proc.stderr


def test_a_search_best_json_is_a_parameter_file():
    from snake_mjx.control.params import RECORD_KEYS, load_params, params_from_dict
    from snake_mjx.optim.search import best_record

    rec = best_record(load_params(HARD), 812.5, 0.2, 300.0, 7, seed=0, floor="hard")
    assert set(rec) - set(json.loads(HARD.read_text())) == RECORD_KEYS  # what the loader ignores
    assert (params_from_dict(rec) == load_params(HARD)).all()
    with pytest.raises(ValueError, match="missing"):  # record keys do not hide a missing parameter
        params_from_dict({k: v for k, v in rec.items() if k != "W_t-p"})


def test_parameter_files_with_internal_parameters():
    from snake_mjx.control.params import params_from_dict, params_to_dict

    base = json.loads(HARD.read_text())
    full = {**base, "beta": 5.0, "w_fe": 2.5, "tau": 0.25, "tau_prime": 0.5, "u0": 1.2}
    vec = params_from_dict(full)
    assert vec.shape == (15,) and params_to_dict(vec)["tau_prime"] == pytest.approx(0.5)
    with pytest.raises(ValueError, match="missing"):  # all five or none
        params_from_dict({**base, "beta": 5.0})
    with pytest.raises(ValueError, match="positive"):
        params_from_dict({**full, "tau": 0.0})


def test_evaluate_set_changes_the_model_and_rejects_what_is_not_the_model(capsys):
    from snake_mjx.rollout.evaluate import model_config
    from snake_mjx.physics.sim import Simulator

    cfg = model_config("hard", {"sim": {"timestep": 0.004, "iterations": 2}})
    assert (cfg.floor.kind, cfg.sim.timestep, cfg.sim.iterations) == ("hard", 0.004, 2)
    assert Simulator(cfg).mj_model.opt.timestep == pytest.approx(0.004)
    assert model_config("soft").floor.kind == "soft"
    for bad, message in [("ga.population=8", "model only"), ("floor.kind=hard", "--floor"),
                         ("sim.timestep=fast", "must be a number"), ("sim.dt=0.004", "unknown config key"),
                         ("timestep=0.004", "section.key=value")]:
        assert main(["--floor", "hard", "--params", str(HARD), "--set", bad]) == 2, bad
        assert message in capsys.readouterr().err, bad


def test_parameters_outside_the_search_ranges_are_named():
    """evaluate runs any finite set, but says which values no search could have found."""
    import numpy as np

    from snake_mjx.control.params import load_params
    from snake_mjx.evaluate import range_warnings

    assert range_warnings(load_params("table1_soft")) == []
    p = load_params("table1_soft").copy()
    p[0], p[9] = 1e9, -0.3  # W_t-p far above [0, 2], F_y-b below [-0.2, 0.2]
    lines = range_warnings(p)
    assert len(lines) == 2 and "W_t-p = 1e+09" in lines[0] and "[0, 2]" in lines[0]
    assert "F_y-b = -0.3" in lines[1] and "[-0.2, 0.2]" in lines[1]
    internal = np.concatenate([load_params("table1_soft"), [6.0, 3.0, 0.19, 0.38, 5.0]]).astype(np.float32)
    assert ["u0" in line for line in range_warnings(internal)] == [True]  # u0 above its 2.0
