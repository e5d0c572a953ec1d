"""The hard floor's arrow step (its diagonal the 14 servo references) against MJX's
own `mjx.step` on the CPU, and what it does to a rendered gait. Printed and written to --out:

1. The 15-link robot, straight on the plane, its servos driven to fixed targets, 500 steps in one
   jitted scan under each step (`newton_hessian` "dense" and "arrow"): compile-and-first-call and
   second-call seconds, and the largest |qpos| difference between the two after 1, 10, 100 and
   500 steps (float32 round-off, grown by the hard floor's chaos).
2. The Table 1 hard set's 1 s rollout under each step, through `render.rollout_frames` (the
   render's program) and `Rollout.single` (the search's): the largest link-position difference
   between the two programs at steps 1 .. 500 and their f (tests/test_render.py asks these to
   agree to 1e-5 m, which holds under MJX's step only).

    python experiments/hard_floor_arrow.py   # ~2 min on a 2-core CPU
"""

from __future__ import annotations

import snake_mjx  # noqa: F401  (XLA flags before jax)

import argparse
import dataclasses
import json
import time

import jax
import jax.numpy as jnp
import numpy as np
from mujoco import mjx

from snake_mjx.solver import newton
from snake_mjx.config import FloorConfig, ModelConfig, ObjectiveConfig, SearchConfig, SimConfig
from snake_mjx.control.params import load_params
from snake_mjx.viz.video import rollout_frames
from snake_mjx.physics.sim import Simulator

PARAMS = "table1_hard"
STEPS = 500
AT = (1, 10, 100, 500)
HESSIANS = ("dense", "arrow")


def scan_of_steps(sim: Simulator, mx: mjx.Model, target: jax.Array):
    """Jitted: `STEPS` servo-driven steps of `sim`'s own step from a Data, returning every qpos."""
    def body(d, _):
        d = d.replace(qvel=d.qvel.at[sim.layout.servo_ref_dof].set(sim.servo_velocity(d, target)))
        sc = sim.cfg.sim
        d = mjx.step(mx, d) if sim.arrow is None else newton.step(
            mx, d, sim.arrow, sc.solver_loop, sc.line_search, sc.schur_solve)
        return d, d.qpos
    return jax.jit(lambda d: jax.lax.scan(body, d, None, length=STEPS)[1])


def step_comparison() -> dict:
    out, qpos = {}, {}
    for hessian in HESSIANS:
        sim = Simulator(ModelConfig(floor=FloorConfig(kind="hard"), sim=SimConfig(newton_hessian=hessian)))
        mx = sim.model_for(sim.default_params)
        d = jax.jit(sim.init)(mx).data
        run = scan_of_steps(sim, mx, 0.3 * jnp.sin(jnp.arange(sim.layout.joint_qpos.size, dtype=jnp.float32)))
        t = time.perf_counter()
        jax.block_until_ready(run(d))
        first = time.perf_counter() - t
        t = time.perf_counter()
        qpos[hessian] = np.asarray(jax.block_until_ready(run(d)))
        again = time.perf_counter() - t
        out[hessian] = {"compile_and_first_s": first, "second_call_s": again}
        print(f"{hessian}: {STEPS} steps, compile and first call {first:.1f} s, again {again:.2f} s")
    diff = np.abs(qpos["arrow"] - qpos["dense"]).max(axis=1)
    out["max_abs_qpos_difference"] = {str(n): float(diff[n - 1]) for n in AT}
    print("largest |qpos| difference after " + ", ".join(f"{n} steps {diff[n - 1]:.2e}" for n in AT))
    return out


def render_comparison() -> dict:
    params = load_params(PARAMS)
    out = {}
    for hessian in HESSIANS:
        cfg = dataclasses.replace(SearchConfig(), objective=ObjectiveConfig(duration=1.0),
                                  sim=SimConfig(newton_hessian=hessian))
        _, trace, score, ro, _ = rollout_frames(cfg, params, seed=0, fps=10)
        single_score, single = jax.jit(lambda p, k: ro.single(p, k, trace=True))(
            jnp.asarray(params), jax.random.PRNGKey(0))
        a, b = np.asarray(trace.link_pos), np.asarray(single.link_pos)
        diff = np.abs(a - b).reshape(a.shape[0], -1).max(axis=1)
        out[hessian] = {"max_abs_link_pos_difference": {str(n): float(diff[n - 1]) for n in AT},
                        "f_render": float(score.f), "f_single": float(single_score.f)}
        print(f"{hessian}: render against single, link positions apart after "
              + ", ".join(f"{n} steps {diff[n - 1]:.2e} m" for n in AT)
              + f"; f {float(score.f):.2f} and {float(single_score.f):.2f}")
    return out


def main(argv=None) -> None:
    p = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument("--out", default="experiments/results/hard_floor_arrow_cpu.json")
    a = p.parse_args(argv)
    out = {"backend": jax.default_backend(), "steps": step_comparison(), "render": render_comparison()}
    with open(a.out, "w") as f:
        json.dump(out, f, indent=2)
    print(f"wrote {a.out}")


if __name__ == "__main__":
    main()
