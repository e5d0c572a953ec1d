"""How far apart round-off-only solver settings take the same scripted rollouts.

Settings that give the same Newton iterates to float round-off (the line search's and the Schur
solve's implementations) still step a chaotic system: a contact that enters or leaves a step
earlier in one of them amplifies the round-off. This steps the scripted sidewinding pattern from
rest for each setting (one trajectory: every member of the batch starts straight and at rest, so
`--batch` changes only the batch's program) and prints the largest |qpos| difference from the
first setting up to a few steps, so that a new setting's divergence can be set beside that of
one already trusted (docs/performance.md, the A/B table's physics check).

    python experiments/roundoff_divergence.py soft                       # the three default settings
    python experiments/roundoff_divergence.py hard --batch 8 \\
        --settings line_search=exact line_search=exact_fused

Each setting is bench's levers as KEY=VALUE pairs joined by commas (snake_mjx.perf.levers.LEVERS,
each value of the lever's type), on top of `--base`; the first is the reference. Runs on
whatever JAX backend is present (minutes a setting for the soft floor on a 2-core CPU: one
compile each).
"""

from __future__ import annotations

import argparse
import time

import snake_mjx  # noqa: F401  (XLA flags before jax)

import jax
import jax.numpy as jnp
import numpy as np

from snake_mjx.control.scripted import sidewinding_targets
from snake_mjx.perf.levers import LEVERS, model_config
from snake_mjx.perf.throughput import rest_state
from snake_mjx.physics.sim import Simulator

DEFAULT_SETTINGS = ("line_search=exact,schur_solve=cholesky", "line_search=exact_fused,schur_solve=cholesky",
                    "line_search=exact,schur_solve=fused")
REPORT_STEPS = (10, 50, 100, 150, 200)


def parse_setting(text: str) -> dict:
    """'line_search=exact,iterations=3' -> {'line_search': 'exact', 'iterations': 3}: each value
    as its lever's type (an empty text: no levers)."""
    kinds = {name: kind for name, _, kind, _ in LEVERS}
    levers = {}
    for item in filter(None, text.split(",")):
        key, sep, value = item.partition("=")
        if not sep or key not in kinds:
            raise SystemExit(f"error: a setting is LEVER=VALUE[,...] with a lever of {sorted(kinds)}, "
                             f"got {item!r}")
        levers[key] = kinds[key](value)
    return levers


def qpos_path(floor: str, levers: dict, batch: int, steps: int) -> np.ndarray:
    """(steps, batch, nq): each step's qpos of `batch` robots driven from rest by the pattern."""
    sim = Simulator(model_config(floor, "Newton", **levers))
    mx = sim.model_for(sim.default_params)
    targets = jnp.asarray(sidewinding_targets(steps, sim.cfg.sim.timestep))

    def run(state, targets):
        def body(s, t):
            s = jax.vmap(lambda si: sim.step(mx, si, t))(s)
            return s, s.data.qpos
        return jax.lax.scan(body, state, targets)[1]

    return np.asarray(jax.jit(run)(rest_state(sim, mx, batch), targets))


def main(argv=None) -> int:
    p = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument("floor", choices=("soft", "hard"))
    p.add_argument("--batch", type=int, default=2)
    p.add_argument("--steps", type=int, default=max(REPORT_STEPS))
    p.add_argument("--base", default="solver_loop=unrolled", help="levers every setting shares")
    p.add_argument("--settings", nargs="+", default=list(DEFAULT_SETTINGS))
    a = p.parse_args(argv)
    base = parse_setting(a.base)
    paths = {}
    for setting in a.settings:
        t0 = time.perf_counter()
        paths[setting] = qpos_path(a.floor, {**base, **parse_setting(setting)}, a.batch, a.steps)
        print(f"{a.floor} {setting}: {time.perf_counter() - t0:.0f} s, finite "
              f"{bool(np.isfinite(paths[setting]).all())}", flush=True)
    reference, *others = a.settings
    shown = [s for s in REPORT_STEPS if s <= a.steps]
    for setting in others:  # the largest gap up to each shown step (qpos after step s: index s - 1)
        gap = np.maximum.accumulate(np.abs(paths[setting] - paths[reference]).max(axis=(1, 2)))
        print(f"{a.floor} {setting} vs {reference}: largest |dqpos| up to step "
              f"{'/'.join(map(str, shown))}: " + " ".join(f"{gap[s - 1]:.1e}" for s in shown), flush=True)
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
