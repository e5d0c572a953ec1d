"""How exact the arrow split's constraint rows are in float32, against MJX's own rows.

    python experiments/rows_exactness.py [--condim 3]

The 15-link robot on the default soft floor after 100 scripted sidewinding steps from rest (in
contact, sliding): its post-collision state, and from it every constraint row (the pyramidal
contacts and the few dozen servo and limit rows) of `arrow.constraint_rows` and of MJX's
`make_constraint` (split into the same robot columns and
block entries), both in float32. A second process with float64 enabled takes the same state and
model, cast up from the float32 ones, and forms MJX's rows in float64: the reference. Prints each
float32 version's largest and rms error against it, and how far apart the two formulas are in
float64 (the same rows in exact arithmetic: at float64 round-off). One compile of the 100 steps
and a few of the rows on a 2-core CPU: a few minutes.
"""

from __future__ import annotations

import argparse
import pickle
import subprocess
import sys
import tempfile
from pathlib import Path

import numpy as np


def _rows(m, d, arrow_layout):
    """Both formulas' rows of (m, d): (ours, MJX's), each as arrow.RowBlocks of numpy arrays."""
    import jax
    from mujoco import mjx

    from snake_mjx.solver import arrow

    ours = jax.jit(lambda m, d: arrow.constraint_rows(m, d, arrow_layout)[1])(m, d)
    theirs = arrow.split_rows(jax.jit(mjx.make_constraint)(m, d)._impl.efc_J, arrow_layout)
    return [jax.tree_util.tree_map(np.asarray, r) for r in (ours, theirs)]


def _simulator(condim: int):
    import dataclasses

    from snake_mjx.config import ModelConfig
    from snake_mjx.physics.sim import Simulator

    cfg = ModelConfig()
    return Simulator(dataclasses.replace(cfg, floor=dataclasses.replace(cfg.floor, condim=condim)))


def float32_side(condim: int, path: Path) -> None:
    import jax
    from mujoco import mjx

    from snake_mjx.perf.throughput import in_contact_state
    from snake_mjx.solver import smooth

    sim = _simulator(condim)
    mx = sim.model_for(sim.default_params)
    state = jax.tree_util.tree_map(lambda x: x[0], in_contact_state(sim, mx, 1))
    m = jax.jit(sim.pool.place)(mx, state.pool)
    d = jax.jit(lambda m, d: mjx.collision(m, smooth.kinematics(m, d, sim.arrow.tree)))(m, state.data)
    ours, theirs = _rows(m, d, sim.arrow)
    as_numpy = lambda t: jax.tree_util.tree_map(np.asarray, t)  # noqa: E731
    path.write_bytes(pickle.dumps({"m": as_numpy(m), "d": as_numpy(d), "ours": ours, "mjx": theirs}))


def float64_side(condim: int, path: Path) -> None:
    import jax

    jax.config.update("jax_enable_x64", True)
    import jax.numpy as jnp

    saved = pickle.loads(path.read_bytes())
    up = lambda t: jax.tree_util.tree_map(  # noqa: E731
        lambda x: jnp.asarray(x, jnp.float64) if np.asarray(x).dtype == np.float32 else jnp.asarray(x), t)
    sim = _simulator(condim)
    ours64, ref = _rows(up(saved["m"]), up(saved["d"]), sim.arrow)
    if ref.jac_robot_t.dtype != np.float64:
        raise SystemExit("error: the reference did not run in float64")
    print(f"condim {condim}: {ref.jac_robot_t.shape[1]} rows, largest |entry| {np.abs(ref.jac_robot_t).max():.2f}")
    print(f"  float64, arrow's rows against MJX's: largest gap {np.abs(ours64.jac_robot_t - ref.jac_robot_t).max():.1e}")
    for name, rows in (("MJX make_constraint", saved["mjx"]), ("arrow.constraint_rows", saved["ours"])):
        err = np.abs(rows.jac_robot_t.astype(np.float64) - ref.jac_robot_t)
        err_block = np.abs(rows.value.astype(np.float64) - ref.value).max()
        print(f"  float32 {name}: robot columns largest error {err.max():.2e}, rms {np.sqrt((err ** 2).mean()):.2e}; "
              f"block entries largest error {err_block:.2e}")


def main(argv=None) -> int:
    p = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument("--condim", type=int, default=3, choices=(3, 4, 6))
    p.add_argument("--float64-side", type=Path, help=argparse.SUPPRESS)  # the second process
    a = p.parse_args(argv)
    if a.float64_side:
        float64_side(a.condim, a.float64_side)
        return 0
    with tempfile.TemporaryDirectory() as tmp:
        path = Path(tmp) / "rows.pkl"
        float32_side(a.condim, path)
        return subprocess.call([sys.executable, __file__, "--condim", str(a.condim), "--float64-side", str(path)])


if __name__ == "__main__":
    raise SystemExit(main())
