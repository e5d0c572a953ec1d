"""Shared, compiled-once fixtures. Everything here runs on CPU and small but real models."""

import os
from pathlib import Path

# XLA's persistent compilation cache, in this checkout (a fresh clone starts cold): both xdist
# workers and every jit object of the same program share one compile. Set before jax starts.
os.environ.setdefault("JAX_COMPILATION_CACHE_DIR",
                      str(Path(__file__).resolve().parents[1] / ".pytest_cache" / "jax"))

import snake_mjx  # noqa: E402, F401  (sets XLA_FLAGS before jax is imported)

import copy  # noqa: E402

import numpy as np
import pytest

from snake_mjx.config import FloorConfig, ModelConfig, RobotConfig, SimConfig
from snake_mjx.physics.reference import MOTION_FIELD, run_targets_c
from snake_mjx.control.scripted import sidewinding_targets
from snake_mjx.physics.sim import ChunkRunner, Simulator

CHUNK = 200  # steps per jitted chunk (0.4 s at dt = 2 ms)
SETTLE_STEPS = 400  # 0.8 s: blocks (time constant 12 ms) and robot are at rest well before
MOTION_STEPS = 1000  # 2 s of the scripted sidewinding pattern
# The robot of the tests whose subject is the same code at any length (batching, segments,
# sharding, the sweeps' floor plumbing): MJX's passes compile per link, so a shorter robot
# compiles in about half the time (docs/design.md, "Program-level choices"). Its physics keeps
# the 15-link robot.
SHORT_ROBOT = RobotConfig(n_links=6)


class Bundle:
    def __init__(self, cfg: ModelConfig, chunk: int = CHUNK):
        self.cfg = cfg
        self.sim = Simulator(cfg)
        self.mx = self.sim.model_for(self.sim.default_params)
        self.runner = ChunkRunner(self.sim, chunk)

    def with_model(self, cfg: ModelConfig, mx) -> "Bundle":
        """This bundle's compiled runner on another model of the same structure (a different
        timestep, say: it is a traced model field, so nothing compiles again)."""
        other = copy.copy(self)
        other.cfg, other.mx = cfg, mx
        return other

    def run(self, targets, mx=None, state=None):
        mx = self.mx if mx is None else mx
        state = self.runner.init(mx) if state is None else state
        return self.runner.run(mx, state, targets)


@pytest.fixture(scope="session")
def soft():
    return Bundle(ModelConfig())


@pytest.fixture(scope="session")
def hard():
    return Bundle(ModelConfig(floor=FloorConfig(kind="hard")))


@pytest.fixture(scope="session")
def soft_fine(soft):
    """The soft floor at half the time step, for step-size convergence, run by `soft`'s
    compiled chunk (one soft compile fewer)."""
    cfg = ModelConfig(sim=SimConfig(timestep=0.001))
    fine = Simulator(cfg)
    return soft.with_model(cfg, fine.model_for(fine.default_params))


def _log_compiles(path: str) -> None:
    """Append one line per XLA compile, "seconds<TAB>function<TAB>test", to `path`
    (SNAKE_MJX_COMPILE_LOG=path pytest ...): where the suite's compile time goes. Compiles inside a
    test's subprocesses (the CLI tests) are not seen; their time is in the test's duration."""
    from jax import monitoring

    def listener(event, seconds, **kw):
        if event == "/jax/core/compile/backend_compile_duration":
            test = os.environ.get("PYTEST_CURRENT_TEST", "?").split(" ")[0]
            with open(path, "a") as f:
                f.write(f"{seconds:.2f}\t{kw.get('fun_name', '?')}\t{test}\n")

    monitoring.register_event_duration_secs_listener(listener)


if os.environ.get("SNAKE_MJX_COMPILE_LOG"):
    _log_compiles(os.environ["SNAKE_MJX_COMPILE_LOG"])


reference_run = run_targets_c  # plain MuJoCo (C) on the full static field (physics/reference.py)


@pytest.fixture(scope="session")
def motion_targets():
    return sidewinding_targets(MOTION_STEPS, ModelConfig().sim.timestep)


@pytest.fixture(scope="session")
def reference_static():
    cfg = ModelConfig()
    zeros = np.zeros((SETTLE_STEPS, cfg.robot.n_joints), np.float32)
    return reference_run(cfg, zeros)


@pytest.fixture(scope="session")
def reference_motion(motion_targets):
    return reference_run(ModelConfig(), motion_targets, **MOTION_FIELD)


# The longest files first: `make test` runs two xdist workers that take whole files (loadfile) in
# collection order (`--no-loadscope-reorder`: xdist would otherwise queue files by their number of
# tests, which put a few-test but long file such as test_sharding.py last), so a long file
# collected last cannot leave one worker idle at the end. The order is by each file's time on a
# 2-core host, longest first; the order inside a file is kept.
LONGEST_FIRST = ("test_newton.py",
                 "test_rollout.py",
                 "test_search.py",
                 "test_sweep.py",
                 "test_floor.py",
                 "test_treepass.py",
                 "test_sharding.py",
                 "test_devicetrace.py",
                 "test_render.py",
                 "test_evaluate.py", "test_model.py", "test_rolling.py", "test_sensors.py")


def pytest_collection_modifyitems(items):
    rank = {name: k for k, name in enumerate(LONGEST_FIRST)}
    items.sort(key=lambda item: rank.get(item.path.name, len(rank)))  # stable
