"""`python -m snake_mjx.bench`: physics throughput of the batched MJX step vs plain MuJoCo (C).

Prints a table and writes JSON. MJX: env-steps/s of `vmap(Simulator.step)` inside a jitted
`lax.scan`, for each floor and batch size, driven by the scripted sidewinding pattern so that
contacts change as in a real gait; peak device memory where the backend reports it. C: the same
robot and servo in plain MuJoCo, one process per CPU core: the fair pool (`--c-pool`, with
`--rollouts`), the MJX model's own MJCF with its block pool and sensors as vectorised host code,
each solver setting checked over 2 s and timed over whole rollouts (`--slots-per-link` sets its
slots as it does the MJX rows'); and beside it the steps of the hard floor's MJCF and of the soft
floor as a full static field of blocks (`physics.reference`).
"""

from __future__ import annotations

import snake_mjx  # noqa: F401  (XLA flags before jax)

import datetime
import json
import os
import platform

from snake_mjx import cli
from snake_mjx.perf.cpu_pool import bench_c, bench_c_pool_rollout, bench_c_rollout, c_pool_fidelity
from snake_mjx.perf.gate import TimingGate
from snake_mjx.perf.levers import LEVERS, device_info
from snake_mjx.perf.profile import bench_profile, bench_trace, print_trace
from snake_mjx.perf.throughput import bench_mjx, bench_rollout


def main(argv=None) -> None:
    p = cli.parser("python -m snake_mjx.bench", __doc__)
    p.add_argument("--floors", default="hard,soft")
    p.add_argument("--solvers", default="Newton,CG", help="the first also serves --rollouts")
    p.add_argument("--batches", default="64,256,1024,4096,8192", help="'' to skip step timing")
    p.add_argument("--steps", type=int, default=200, help="timed steps per MJX measurement")
    p.add_argument("--c-steps", type=int, default=2000, help="steps per C process")
    p.add_argument("--processes", type=int, default=os.cpu_count())
    p.add_argument("--no-c", action="store_true")
    p.add_argument("--no-mjx", action="store_true",
                   help="the C pools alone (a device call times them before its gated MJX rows, "
                        "whose compiles would otherwise share the host's cores with them)")
    for name, _, kind, what in LEVERS:
        p.add_argument("--" + name.replace("_", "-"), type=kind, default=None,
                       help=f"{what} (left out: the config's default)")
    p.add_argument("--rollouts", default="", help="populations for full-rollout timing, e.g. 64,256")
    p.add_argument("--duration", type=float, default=30.0, help="rollout length for --rollouts")
    p.add_argument("--c-duration", type=float, default=2.0,
                   help="full-field C rollout length (scaled to --duration)")
    p.add_argument("--c-pool", default="CG:5,CG:10,Newton:4", metavar="SOLVER:ITERATIONS,...",
                   help="with --rollouts: the fair CPU pool (the MJX model's own MJCF in plain MuJoCo, "
                        "on the soft floor the near-robot floor with its pool on the host) under each "
                        "solver setting, its 2 s check (soft: against the full field; hard: against "
                        "the package's Newton 4) and its rollouts of --duration s, timed whole ('' to skip)")
    p.add_argument("--profile", type=int, default=0,
                   help="batch at which to time the step's stages (0: skip)")
    p.add_argument("--trace", type=int, default=0,
                   help="batch at which to trace the step's device time by stage (0: skip)")
    p.add_argument("--trace-dir", default="bench_trace", help="where --trace writes its trace")
    p.add_argument("--gate", default=None, metavar="DIR:N:DEADLINE",
                   help="share one GPU with N-1 other bench processes (TimingGate): compile, wait "
                        "for all N or Unix time DEADLINE, then time under a lock in DIR")
    p.add_argument("--out", default="bench.json")
    a = p.parse_args(argv)
    if a.no_mjx and (a.no_c or a.profile or a.trace):
        p.error("--no-mjx times the C pools alone: not with --no-c, --profile or --trace")
    gate = TimingGate(a.gate)
    floors = a.floors.split(",")
    info = {"date": datetime.date.today().isoformat(), "host": platform.node(),
            "cpus": os.cpu_count(), **device_info(), "xla_flags": os.environ.get("XLA_FLAGS", "")}
    results = []
    print(f"# {info}", flush=True)
    levers = {name: getattr(a, name) for name, *_ in LEVERS}
    print(f"# levers {levers}")
    print(f"{'engine':9} {'floor':5} {'solver':6} {'batch':>6} {'env-steps/s':>12} {'step ms':>8} "
          f"{'first s':>8} {'peak GB':>8}")
    def keep():  # keep what is measured so far (a long call may be cut off)
        with open(a.out, "w") as f:
            json.dump({"info": info, "results": results}, f, indent=2)

    for floor in floors:
        if a.profile:
            def on_stage(r, floor=floor):
                if not results or results[-1] is not r:
                    results.append(r)
                keep()
                row = r["stages"][-1]
                print(f"profile   {floor:5} {a.profile:6d} {row['stage']:36} {row['stage_ms']:8.3f} ms "
                      f"(cumulative {row['prefix_ms']:.3f} ms, compile {row['compile_s']:.0f} s)",
                      flush=True)
            bench_profile(floor, a.profile, a.steps, a.solvers.split(",")[0], on_stage, gate,
                          **levers)
        if a.trace:
            r = bench_trace(floor, a.trace, a.steps, f"{a.trace_dir}/{floor}", a.solvers.split(",")[0],
                            gate, **levers)
            results.append(r)
            keep()
            print_trace(r)
        # the C pools first: seconds each, so a call cut off in a long MJX row still has them
        if a.rollouts and not a.no_c:
            r = bench_c_rollout(floor, a.c_duration, a.processes, a.duration)
            results.append(r)
            keep()
            print(f"c-rollout {floor:5} {a.processes}p {r['rollouts_per_s']:9.3f} rollouts/s "
                  f"({r['s_per_30s_rollout']:.1f} s per {a.duration:g} s rollout per process)", flush=True)
        if a.rollouts and a.c_pool and not a.no_c:
            timed = []
            for setting in a.c_pool.split(","):
                solver, iterations = setting.split(":")
                r = c_pool_fidelity(solver, int(iterations), floor, levers["slots_per_link"])
                results.append(r)
                keep()
                print(f"c-pool    {floor:5} {solver} {iterations}: 2 s check COM {r['com_deviation_over_path']:.3f} "
                      f"of the path, tactile corr {r['min_tactile_corr']:.3f}: "
                      f"{'passes' if r['passes'] else 'FAILS'}", flush=True)
                passes = r["passes"]
                r = bench_c_pool_rollout(a.duration, a.processes, solver, int(iterations), floor,
                                         levers["slots_per_link"])
                r["passes_2s_check"] = passes
                results.append(r)
                timed.append(r)
                keep()
                print(f"c-pool    {floor:5} {solver} {iterations}: {a.processes}p {r['rollouts_per_s']:9.3f} rollouts/s "
                      f"({r['s_per_rollout']:.1f} s per {a.duration:g} s rollout per process, "
                      f"{r['env_steps_per_s']:.0f} env-steps/s, MuJoCo {100 * r['mujoco_share']:.0f}% of it"
                      + (f", {r['slots_per_link']} block slots a link)" if floor == "soft" else ")"),
                      flush=True)
            fair = [r for r in timed if r["passes_2s_check"]]
            if fair:  # the baseline: the fastest setting that passes the check
                best = max(fair, key=lambda r: r["rollouts_per_s"])
                best["fair_baseline"] = True
                keep()
                print(f"c-pool    {floor:5} fair baseline: {best['solver']} {best['iterations']}, "
                      f"{best['rollouts_per_s']:.3f} rollouts/s of {a.duration:g} s", flush=True)
        if a.batches and not a.no_c:
            r = bench_c(floor, a.c_steps, a.processes)
            results.append(r)
            keep()
            print(f"{'mujoco-c':9} {floor:5} {a.processes:5d}p {r['env_steps_per_s']:12.0f} "
                  f"({r['steps_per_s_per_process']:.0f}/process, {r['model']})", flush=True)
        for pop in [int(x) for x in a.rollouts.split(",") if x and not a.no_mjx]:
            try:
                r = bench_rollout(floor, pop, a.duration, a.solvers.split(",")[0], gate, **levers)
                print(f"rollout   {floor:5} {r['solver']:6} {pop:6d} {r['rollouts_per_s']:9.2f} rollouts/s "
                      f"{r['generation_s']:8.2f} s/gen ({a.duration:g} s) step {r['step_latency_ms']:.2f} ms "
                      f"first {r['first_call_s']:.0f} s peak {(r['peak_bytes'] or 0) / 1e9:.1f} GB", flush=True)
            except Exception as e:  # noqa: BLE001
                r = {"engine": "mjx-rollout", "floor": floor, "population": pop, "error": f"{type(e).__name__}: {str(e)[:200]}"}
                print(f"rollout   {floor:5} {pop:6d} {r['error'][:80]}", flush=True)
            results.append(r)
            keep()
        for solver in a.solvers.split(","):
            for b in [int(x) for x in a.batches.split(",") if x and not a.no_mjx]:
                try:
                    r = bench_mjx(floor, b, a.steps, solver, gate, **levers)
                except Exception as e:  # noqa: BLE001 - e.g. out of memory at the largest batch
                    r = {"engine": "mjx", "floor": floor, "solver": solver, "batch": b,
                         "error": f"{type(e).__name__}: {str(e)[:200]}"}
                results.append(r)
                if "error" in r:
                    print(f"{'mjx':9} {floor:5} {solver:6} {b:6d} {r['error'][:60]}", flush=True)
                else:
                    gb = (r["peak_bytes"] or 0) / 1e9
                    print(f"{'mjx':9} {floor:5} {solver:6} {b:6d} {r['env_steps_per_s']:12.0f} "
                          f"{r['step_latency_ms']:8.2f} {r['first_call_s']:8.1f} {gb:8.2f}", flush=True)
                keep()
    keep()
    print(f"wrote {a.out}")


if __name__ == "__main__":
    main()
