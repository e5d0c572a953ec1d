"""The population over several devices, on CPU with 4 simulated host devices.

Each run is a subprocess, since the device count is fixed when JAX starts. The hard floor (its
step compiles several times faster than the soft floor's on the CPU; the sharding is the same
code), a short robot (conftest's SHORT_ROBOT, 6 links), feedback off and the horizon short, so
that the comparison is about sharding and padding, not about how a different batch layout's
float rounding grows through tactile feedback (tests/test_rollout.py).

What must be equal is the GA's trajectory: the genomes of every generation, bit for bit (a member
scored on the wrong device slot, or a padded copy kept, changes the selection). The scores agree
only to the rollout's conditioning, not to float rounding: even open loop, a 0.1 s hard-floor
rollout moves a member's P by 1.5e-3 and its f by 1.2e-4 when one weight moves by one float32
ulp (experiments/ulp_sensitivity.py), and two compiles of the same population (the whole
generation in one jit on one device, or the objective alone) gave one member's f 1.4% apart. So
the history's scores are compared at rtol 3e-2.
"""

from __future__ import annotations

import io
import json
import os
import subprocess
import sys

import numpy as np
import pytest

from snake_mjx.optim.checkpoint import Checkpoints
from snake_mjx.control.cpg import PARAM_NAMES
from snake_mjx.optim.engine import HISTORY_FIELDS
from conftest import SHORT_ROBOT

# 6 individuals on 4 devices: 2 padded members
ARGS = ["--floor", "hard", "--population", "6", "--duration", "0.1", "--no-feedback", "--no-top-view",
        "--set", "run.checkpoint_every=1", "--set", f"robot.n_links={SHORT_ROBOT.n_links}"]


def search(out, generations, devices, cache):
    env = dict(os.environ, JAX_COMPILATION_CACHE_DIR=str(cache))
    env["XLA_FLAGS"] = (env.get("XLA_FLAGS", "") + f" --xla_force_host_platform_device_count={devices}").strip()
    cmd = [sys.executable, "-m", "snake_mjx.search", *ARGS, "--generations", str(generations), "--out", str(out)]
    r = subprocess.run(cmd, capture_output=True, text=True, env=env, timeout=900)
    assert r.returncode == 0, r.stderr[-3000:]
    return r.stdout


@pytest.fixture(scope="module")
def runs(tmp_path_factory):
    base = tmp_path_factory.mktemp("sharding")
    cache = base / "jax_cache"
    one = search(base / "one", 3, 1, cache)
    four = search(base / "four", 2, 4, cache)  # compiles for 4 devices
    four_history = (base / "four" / "history.csv").read_text()
    resumed = search(base / "four", 3, 1, cache)  # the 4-device checkpoint, continued on 1
    return base, one, (four, four_history), resumed


SCORE_RTOL = 3e-2  # the rollout's conditioning, not float rounding (module docstring)
EXACT_COLUMNS = [HISTORY_FIELDS.index("generation"), HISTORY_FIELDS.index("diverged")]


def genomes(out, step):
    """The population's genomes after `step` generations (its checkpoint)."""
    ckpt = Checkpoints(out / "checkpoints", keep=10)
    try:
        return ckpt.restore(step)["genomes"]
    finally:
        ckpt.close()


def assert_same_history(h4, h1):
    assert h4.shape == h1.shape
    np.testing.assert_array_equal(h4[:, EXACT_COLUMNS], h1[:, EXACT_COLUMNS])
    np.testing.assert_allclose(h4, h1, rtol=SCORE_RTOL)


def test_sharded_search_gives_the_single_device_history(runs):
    base, one, (four, four_history), _ = runs
    assert "and 3 more devices" in four
    for step in (1, 2):  # the same GA choices: the same genomes after each generation
        g1, g4 = genomes(base / "one", step), genomes(base / "four", step)
        assert g1.shape == g4.shape and g1.shape[-2] == 6
        np.testing.assert_array_equal(g4, g1)
    h1 = np.loadtxt(base / "one" / "history.csv", delimiter=",", skiprows=1)
    h4 = np.loadtxt(io.StringIO(four_history), delimiter=",", skiprows=1)
    assert_same_history(h4, h1[:2])


def test_checkpoint_from_four_devices_resumes_on_one(runs):
    base, _, _, resumed = runs
    assert "resuming" in resumed
    np.testing.assert_array_equal(genomes(base / "four", 3), genomes(base / "one", 3))
    h1 = np.loadtxt(base / "one" / "history.csv", delimiter=",", skiprows=1)
    h4 = np.loadtxt(base / "four" / "history.csv", delimiter=",", skiprows=1)
    assert_same_history(h4, h1)
    b1, b4 = (json.loads((base / d / "best.json").read_text()) for d in ("one", "four"))
    assert {k: b4[k] for k in PARAM_NAMES} == {k: b1[k] for k in PARAM_NAMES}  # the same genome
    assert b4["generation"] == b1["generation"]
