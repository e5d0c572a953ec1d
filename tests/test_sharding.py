"""The population over several devices (issue 8), on CPU with 4 simulated host devices.

Each run is a subprocess, since the device count is fixed when JAX starts. The hard floor (its
step compiles in ~40 s on CPU against the soft floor's ~150 s; the sharding is the same code),
feedback off and the horizon short, so that the comparison is about sharding and padding, not about how a
different batch layout's float rounding grows through tactile feedback (tests/test_rollout.py).
"""

from __future__ import annotations

import io
import json
import os
import subprocess
import sys

import numpy as np
import pytest

from snake_mjx.cpg import PARAM_NAMES

ARGS = ["--floor", "hard", "--population", "6", "--duration", "0.1", "--no-feedback", "--no-top-view",
        "--set", "run.checkpoint_every=1"]  # 6 individuals on 4 devices: 2 padded members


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


def test_sharded_search_gives_the_single_device_history(runs):
    base, one, (four, four_history), _ = runs
    assert "and 3 more devices" in four
    h1 = np.loadtxt(base / "one" / "history.csv", delimiter=",", skiprows=1)
    h4 = np.loadtxt(io.StringIO(four_history), delimiter=",", skiprows=1)
    # per-device batches of 2 round differently from one batch of 6 (XLA vectorises them
    # differently), by ~1e-6; the GA's choices, and so its trajectory, are the same
    np.testing.assert_allclose(h4, h1[:2], rtol=1e-4)


def test_checkpoint_from_four_devices_resumes_on_one(runs):
    base, _, _, resumed = runs
    assert "resuming" in resumed
    h1 = np.loadtxt(base / "one" / "history.csv", delimiter=",", skiprows=1)
    h4 = np.loadtxt(base / "four" / "history.csv", delimiter=",", skiprows=1)
    np.testing.assert_allclose(h4, h1, rtol=1e-4)
    b1, b4 = (json.loads((base / d / "best.json").read_text()) for d in ("one", "four"))
    assert {k: b4[k] for k in PARAM_NAMES} == {k: b1[k] for k in PARAM_NAMES}  # the same genome
    assert b4["generation"] == b1["generation"]
