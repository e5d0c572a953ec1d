"""Where a step's time goes: each pipeline stage timed as a compiled prefix of the step, and a
device trace of the step attributed to its stages (`devicetrace`)."""

from __future__ import annotations

import contextlib
import time
from functools import partial

from snake_mjx.perf.gate import NO_GATE, TimingGate
from snake_mjx.perf.levers import levers_of, model_config
from snake_mjx.perf.throughput import in_contact_state, rest_state


def profile_stages(sim, mx):
    """The physics step cut into its stages, in order: each is (name, fn(mx, state, rows) -> (mx,
    state, rows)), `rows` the arrow step's constraint Jacobian rows (`arrow.RowBlocks`; None for
    MJX's own step), carried so that the solver's stage uses the rows stage's output. Their
    composition is `Simulator.step` with a fixed joint target (mjx.forward's order)."""
    from mujoco import mjx

    from snake_mjx.solver import arrow, newton, smooth
    from snake_mjx.physics.sim import SimState

    def on_data(*fns):
        def stage(m, s, rows):
            d = s.data
            for fn in fns:
                d = fn(m, d)
            return m, s._replace(data=d), rows
        return stage

    def pool(m, s, rows):
        if sim.pool is None:
            return m, s, rows
        d, p = sim.pool.update(s.data, s.pool)
        return sim.pool.place(m, p), SimState(d, p, s.contact_peak), rows

    def arrow_rows(m, s, rows):
        d, rows = arrow.constraint_rows(m, s.data, sim.arrow)
        return m, s._replace(data=mjx.transmission(m, d)), rows

    def arrow_solve(m, s, rows):
        sc = sim.cfg.sim
        return m, s._replace(data=newton.solve(m, s.data, sim.arrow, rows, sc.solver_loop,
                                                      sc.line_search, sc.schur_solve)), rows

    dense = sim.arrow is None
    return [
        ("block pool (update, place)", pool),
        ("kinematics, inertia, factor M", on_data(mjx.kinematics, mjx.com_pos, mjx.camlight, mjx.tendon,
                                                  mjx.crb, mjx.tendon_armature, mjx.factor_m)) if dense
        else ("kinematics, inertia", on_data(partial(smooth.kinematics, tree=sim.arrow.tree))),
        ("collision", on_data(mjx.collision)),
        ("constraint rows (make_constraint)" if dense else "constraint rows (arrow split)",
         on_data(mjx.make_constraint, mjx.transmission) if dense else arrow_rows),
        ("velocity, actuation, smooth accel.",
         on_data(mjx.fwd_velocity, mjx.fwd_actuation, mjx.fwd_acceleration) if dense else
         on_data(partial(smooth.fwd_velocity, tree=sim.arrow.tree), mjx.fwd_actuation,
                 partial(smooth.fwd_acceleration, arrow=sim.arrow))),
        ("constraint solver", on_data(mjx.solve) if dense else arrow_solve),
        ("integrator (Euler)", on_data(mjx.euler) if dense
         else on_data(lambda m, d: newton.euler(m, d, sim.arrow))),
    ]


def _rows_placeholder(sim, mx, state):
    """The arrow step's Jacobian rows before their stage has run (zeros of their shape), the
    initial carry of a program made of the step's stages; None for MJX's own step."""
    import jax

    if sim.arrow is None:
        return None
    from snake_mjx.solver.arrow import constraint_rows
    shapes = jax.eval_shape(jax.vmap(lambda s: constraint_rows(mx, s.data, sim.arrow)[1]), state)
    return jax.tree_util.tree_map(lambda x: jax.numpy.zeros(x.shape, x.dtype), shapes)


def _repeat_stages(mx, stages, steps: int, scoped: bool = False):
    """A jitted program that runs `stages` (`profile_stages`, or a prefix of them) on a batch
    `steps` times: carry (state, rows) -> (state, rows). Each repetition nudges qpos by 1e-9 rad:
    without it the stages' inputs are loop-invariant and XLA hoists them out of the loop
    (measured: collision "cost" 0.05 ms). `scoped` puts stage k under `jax.named_scope`
    'snake_stage_k' (`bench_trace` finds its kernels by it)."""
    import jax

    def one(carry):
        s, rows = carry
        s = s._replace(data=s.data.replace(qpos=s.data.qpos + 1e-9))
        m = mx
        for k, (_, fn) in enumerate(stages):
            with jax.named_scope(f"snake_stage_{k}") if scoped else contextlib.nullcontext():
                m, s, rows = fn(m, s, rows)
        return s, rows

    return jax.jit(lambda c: jax.lax.scan(lambda c, _: (jax.vmap(one)(c), None), c, None, length=steps)[0])


def bench_profile(floor: str, batch: int, steps: int, solver: str = "Newton", on_stage=None,
                  gate: TimingGate = NO_GATE, **levers) -> dict:
    """Where a batched step's time goes: each prefix of the step's stages (`profile_stages`) is
    timed on its own in a jitted scan of `steps` repetitions, after 100 scripted steps so that the
    robot stands in contact; a stage's cost is the difference between consecutive prefixes (so
    small negative values are noise; the solver's iteration count varies with the state).
    `on_stage(result_so_far)` is called after each stage, so that a caller can keep and print the
    stages measured before a long compile is cut off. With a shared `gate`, every prefix is
    compiled before the first is timed, so that timings run after all the processes' compiles."""
    import jax

    from snake_mjx.physics.sim import Simulator

    cfg = model_config(floor, solver, **levers)
    sim = Simulator(cfg)
    mx = sim.model_for(sim.default_params)
    state = in_contact_state(sim, mx, batch)
    stages = profile_stages(sim, mx)
    jac_rows0 = _rows_placeholder(sim, mx, state)
    rows, programs = [], []  # programs compiled so far; rows[i] times programs[i]
    result = {"engine": "mjx-profile", "floor": floor, "batch": batch, "steps": steps,
              **levers_of(sim.cfg), "stages": rows}

    def time_compiled():  # time every compiled prefix not yet timed, in order
        for program in programs[len(rows):]:
            prev_ms = rows[-1]["prefix_ms"] if rows else 0.0
            rows.append(_time_prefix(*program, (state, jac_rows0), steps, prev_ms, gate))
            if on_stage is not None:
                on_stage(result)

    for k in range(1, len(stages) + 1):
        run = _repeat_stages(mx, stages[:k], steps)
        t0 = time.perf_counter()
        programs.append((stages[k - 1][0], run.lower((state, jac_rows0)).compile(), time.perf_counter() - t0))
        if gate.dir is None:  # alone: time each prefix as soon as it is compiled
            time_compiled()
    time_compiled()
    return result


def bench_trace(floor: str, batch: int, steps: int, trace_dir: str, solver: str = "Newton",
                gate: TimingGate = NO_GATE, in_contact: bool = True, **levers) -> dict:
    """Where a batched step's device time goes, from one profiler trace of one compiled program
    (`snake_mjx.perf.devicetrace`): the step's stages (`profile_stages`, each under its own named
    scope) repeated `steps` times in a jitted scan, on `bench_profile`'s state (100 scripted
    sidewinding steps, the robot in contact; `in_contact=False`: the robot at rest, one compile
    less). Two compiles (that state's and the program's), where `bench_profile` needs one per
    stage, and it also measures the device's idle time between kernels (launches, loop
    predicates). The trace runs under the `gate`'s lock."""
    import jax

    from snake_mjx.solver import newton
    from snake_mjx.perf.devicetrace import trace_program
    from snake_mjx.physics.sim import Simulator

    cfg = model_config(floor, solver, **levers)
    sim = Simulator(cfg)
    mx = sim.model_for(sim.default_params)
    stages = profile_stages(sim, mx)
    scopes = {}
    for k, (name, _) in enumerate(stages):
        scopes[f"snake_stage_{k}"] = name
        if name == "constraint solver" and sim.arrow is not None:  # the arrow solve's parts
            scopes.update({scope: f"  solver: {label}" for scope, label in newton.SOLVER_PARTS.items()})
    state = in_contact_state(sim, mx, batch) if in_contact else rest_state(sim, mx, batch)
    jac_rows0 = _rows_placeholder(sim, mx, state)
    run = _repeat_stages(mx, stages, steps, scoped=True)
    t0 = time.perf_counter()
    compiled = run.lower((state, jac_rows0)).compile()
    compile_s = time.perf_counter() - t0
    print(f"# trace {floor} batch {batch}: compiled in {compile_s:.1f} s", flush=True)
    with gate.timing():
        result = trace_program(compiled, ((state, jac_rows0),), steps, trace_dir, scopes)
    return {"engine": "mjx-trace", "floor": floor, "batch": batch, "steps": steps, **levers_of(sim.cfg),
            "compile_s": compile_s, **result}


def _time_prefix(stage: str, compiled, compile_s: float, state, steps: int, prev_ms: float,
                 gate: TimingGate) -> dict:
    """One row of `bench_profile`: a compiled prefix's time per step, warm."""
    import jax

    with gate.timing():
        jax.block_until_ready(compiled(state))
        t0 = time.perf_counter()
        jax.block_until_ready(compiled(state))
        ms = (time.perf_counter() - t0) / steps * 1e3
    return {"stage": stage, "prefix_ms": ms, "stage_ms": ms - prev_ms, "compile_s": compile_s,
            "gate_all_compiled": gate.all_ready}


def print_trace(r: dict) -> None:
    """`bench_trace`'s table: per step, each stage's kernel time and count, busy, idle and wall."""
    print(f"trace     {r['floor']:5} batch {r['batch']}: {r['untraced_wall_ms']:.3f} ms a step untraced; "
          f"traced {r['wall_ms']:.3f} ms: kernels busy {r['busy_ms']:.3f} ms, idle {r['idle_ms']:.3f} ms, "
          f"{r['kernels_per_step']:.0f} kernels a step")
    for st in r["stages"]:
        print(f"trace       {st['stage']:36} {st['kernel_ms']:8.3f} ms {st['kernels']:8.1f} kernels", flush=True)
    heavy = sorted(((op, st["stage"]) for st in r["stages"] for op in st.get("ops", [])),
                   key=lambda o: -o[0]["kernel_ms"])[:12]
    for op, stage in heavy:  # the costliest operations of the step, whatever their stage
        print(f"trace heavy {op['kernel_ms']:8.3f} ms {op['kernels']:5.1f}x {op['kind'][:60]:60} "
              f"[{stage.strip()}] {op['op_name'][-70:]}", flush=True)
