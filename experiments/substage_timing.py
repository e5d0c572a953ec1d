"""Each MJX function of the soft step timed alone (diagnostic; not a `make bench` row).

`bench --profile` times prefixes of the step's stages; this times the functions inside those
stages one by one, each in a jitted scan of STEPS repetitions at BATCH on a state after 100
scripted steps (inputs nudged by 1e-9 per repetition so XLA cannot hoist them). It is how
session 11 found MJX's `xfrc_accumulate` at 6.2 ms of a ~43 ms CPU step (docs/benchmarks.md);
`xfrc_accumulate` here is MJX's, which the arrow step no longer calls (snake_mjx/smooth.py).

    python experiments/substage_timing.py [--cap 256] [--batch 4] [--steps 10]
"""

import snake_mjx  # noqa: F401  (XLA flags before jax)

import argparse
import time
import warnings

import jax
from mujoco import mjx
from mujoco.mjx._src import constraint, passive, smooth, support

from snake_mjx.perf.levers import model_config as _model_config
from snake_mjx.perf.throughput import in_contact_state
from snake_mjx.physics.sim import Simulator


def functions():
    def solve_m(m, d):
        qfrc = d.qfrc_passive - d.qfrc_bias + d.qfrc_actuator + d.qfrc_applied
        return d.replace(qacc_smooth=smooth.solve_m(m, d, qfrc))

    return {
        "kinematics": smooth.kinematics, "com_pos": smooth.com_pos, "crb": smooth.crb,
        "factor_m": smooth.factor_m, "collision": mjx.collision,
        "make_constraint": constraint.make_constraint, "transmission": smooth.transmission,
        "com_vel": smooth.com_vel, "passive": passive.passive, "rne": smooth.rne,
        "fwd_actuation": mjx.fwd_actuation, "solve_m": solve_m,
        "xfrc_accumulate (MJX's)": lambda m, d: d.replace(
            qfrc_applied=d.qfrc_applied + support.xfrc_accumulate(m, d)),
    }


def main(argv=None) -> int:
    p = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument("--cap", type=int, default=256, help="max_contact_points (0: none)")
    p.add_argument("--batch", type=int, default=4)
    p.add_argument("--steps", type=int, default=10)
    a = p.parse_args(argv)
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", UserWarning)  # the contact cap's warning
        cfg = _model_config("soft", "Newton", max_contact_points=a.cap, newton_hessian="arrow")
        sim = Simulator(cfg)
    mx = sim.model_for(sim.default_params)
    state = in_contact_state(sim, mx, a.batch)
    data = jax.jit(jax.vmap(lambda d: mjx.fwd_position(mx, d)))(state.data)
    print(f"soft floor, cap {a.cap}, nv {mx.nv}, nbody {mx.nbody}, batch {a.batch}, {jax.devices()[0]}")
    for name, fn in functions().items():
        def one(d, fn=fn):
            return fn(mx, d.replace(qpos=d.qpos + 1e-9, qvel=d.qvel + 1e-9))

        run = jax.jit(lambda d, one=one: jax.lax.scan(
            lambda s, _: (jax.vmap(one)(s), None), d, None, length=a.steps)[0])
        compiled = run.lower(data).compile()
        jax.block_until_ready(compiled(data))
        t0 = time.perf_counter()
        for _ in range(3):
            jax.block_until_ready(compiled(data))
        print(f"{name:26s} {(time.perf_counter() - t0) / 3 / a.steps * 1e3:8.2f} ms a step", flush=True)
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
