"""Why the hard-floor CPG rollout in MJX (float32) leaves plain MuJoCo (C) by 2 s.

The Table 1 hard parameters, open loop, 2 s after the settling, on the 15-link robot. Three
measurements, printed and written to --out as JSON:

1. C alone, float64: the COM's separation when every parameter is scaled by 1 + eps (eps from
   1e-12 to 1e-5; 2^-23 is one float32 ulp): how fast the gait itself grows a perturbation.
2. C's Newton at the package's 4 iterations and run to convergence: the share of steps that end
   at the iteration cap.
3. MJX against C on the same model, in float32 and float64 (`jax.enable_x64`), each at the
   package's solver settings (4 iterations, tolerance 1e-10) and run to convergence (50
   iterations, 30 line-search steps, tolerance 1e-14): the separation at 0.1 .. 2 s.

    python experiments/hard_floor_chaos.py   # ~3 min on a 2-core CPU
"""

from __future__ import annotations

import snake_mjx  # noqa: F401  (XLA flags before jax)

import argparse
import json
import time

import jax
import jax.numpy as jnp
import numpy as np

from snake_mjx.config import CPGConfig, FloorConfig, ModelConfig, ObjectiveConfig, SimConfig
from snake_mjx.control.params import load_params
from snake_mjx.physics.reference import planar_path_length, planar_separation
from snake_mjx.rollout.reference import cpg_rollout_c
from snake_mjx.rollout.loop import Rollout
from snake_mjx.physics.sim import Simulator

PARAMS = "table1_hard"
SOLVERS = {"package": dict(iterations=4, ls_iterations=6, tolerance=1e-10),
           "converged": dict(iterations=50, ls_iterations=30, tolerance=1e-14)}
TIMES = (0.1, 0.25, 0.5, 1.0, 1.5, 2.0)  # s after the settling
EPS = (1e-12, 1e-9, 2.0 ** -23, 1e-5)


def setup(solver: str, duration: float) -> Rollout:
    sim = Simulator(ModelConfig(floor=FloorConfig(kind="hard"), sim=SimConfig(**SOLVERS[solver])))
    return Rollout(sim, objective=ObjectiveConfig(duration=duration))


def c_run(ro: Rollout, params, key, on_step=None) -> np.ndarray:
    """The COM per step of `ro`'s open-loop rollout in plain MuJoCo."""
    sim = ro.sim
    return cpg_rollout_c(sim.cfg, sim.mj_model, sim.layout, params, key, CPGConfig(),
                         ro.n_settle, ro.n_steps, feedback=False, on_step=on_step)[0]


def at_times(sep: np.ndarray, dt: float) -> dict:
    return {f"{t:g}": float(sep[int(round(t / dt)) - 1]) for t in TIMES if int(round(t / dt)) <= sep.size}


def main(argv=None) -> None:
    p = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument("--duration", type=float, default=2.0)
    p.add_argument("--out", default="experiments/results/hard_floor_chaos.json")
    a = p.parse_args(argv)
    out = {"params": PARAMS, "duration": a.duration, "c_sensitivity": {}, "c_convergence": {}, "mjx_vs_c": {}}

    with jax.enable_x64(True):  # the C runs' CPG state and parameters in float64
        key = jax.random.PRNGKey(0)
        params = np.asarray(load_params(PARAMS), np.float64)
        ro = setup("package", a.duration)
        base = c_run(ro, params, key)
        for eps in EPS:
            sep = planar_separation(c_run(ro, params * (1 + eps), key), base)
            out["c_sensitivity"][f"{eps:.3g}"] = at_times(sep, ro.dt)
            print(f"C, params x (1 + {eps:.2g}): " + ", ".join(f"{t} s {s:.2e} m" for t, s in
                                                              out["c_sensitivity"][f"{eps:.3g}"].items()))
        for solver, kw in SOLVERS.items():
            ro = setup(solver, a.duration)
            niter = []
            c_run(ro, params, key, on_step=lambda d: niter.append(int(d.solver_niter[0])))
            niter = np.array(niter)
            out["c_convergence"][solver] = {"mean_iterations": float(niter.mean()), "max": int(niter.max()),
                                            "share_at_cap": float(np.mean(niter >= kw["iterations"]))}
            print(f"C's Newton, {solver} ({kw['iterations']} iterations): {out['c_convergence'][solver]}")

    for x64 in (False, True):
        for solver in SOLVERS:
            with jax.enable_x64(x64):
                ro = setup(solver, a.duration)
                params = jnp.asarray(load_params(PARAMS))
                key = jax.random.PRNGKey(0)
                t0 = time.time()
                _, tr = jax.jit(lambda pr, k: ro.single(pr, k, feedback=False, trace=True))(params, key)
                com = np.asarray(tr.com)
                com_c = c_run(ro, params, key)
            sep, path = planar_separation(com, com_c), planar_path_length(com_c)
            name = f"{'float64' if x64 else 'float32'}_{solver}"
            out["mjx_vs_c"][name] = {"c_path_m": path, "max_over_path": float(sep.max() / path),
                                     "separation_m": at_times(sep, ro.dt), "wall_s": time.time() - t0}
            r = out["mjx_vs_c"][name]
            print(f"MJX {name} vs C: path {r['c_path_m']:.3f} m, max/path {r['max_over_path']:.2e}; "
                  + ", ".join(f"{t} s {s:.2e}" for t, s in r["separation_m"].items()))
    with open(a.out, "w") as fh:
        json.dump(out, fh, indent=1)
    print(f"wrote {a.out}")


if __name__ == "__main__":
    main()
