"""`python -m snake_mjx.bench`: physics throughput of the batched MJX step vs plain MuJoCo (C).

Prints a table and writes JSON. MJX: env-steps/s of `vmap(Simulator.step)` inside a jitted
`lax.scan`, for each floor and batch size, driven by the scripted sidewinding pattern so that
contacts change as in a real gait; peak device memory where the backend reports it. C: the same
robot and servo in plain MuJoCo, one process per CPU core, on the hard floor (the same MJCF) and on
the soft floor as a CPU user would build it (a full static field of blocks, `reference.py`).
"""

from __future__ import annotations

import snake_mjx  # noqa: F401  (XLA flags before jax)

import argparse
import contextlib
import datetime
import fcntl
import json
import multiprocessing as mp
import os
import platform
import time
from functools import partial
from pathlib import Path

import numpy as np

# The paper's Table 1 hard-floor gait drives the CPU-baseline rollouts.
TABLE1_HARD = Path(__file__).resolve().parents[1] / "experiments" / "params" / "table1_hard.json"


def _device_info() -> dict:
    import jax

    dev = jax.devices()[0]
    return {"platform": dev.platform, "device": getattr(dev, "device_kind", str(dev)),
            "n_devices": jax.device_count(), "jax": jax.__version__}


def _peak_bytes():
    """Peak device memory so far, where the backend reports it (None elsewhere)."""
    import jax

    try:
        return (jax.devices()[0].memory_stats() or {}).get("peak_bytes_in_use")
    except Exception:  # noqa: BLE001 - not every backend reports memory
        return None


def _c_model(floor: str):
    """Plain-MuJoCo model for the CPU baseline: the same MJCF on the hard floor, the full static
    field of blocks (reference.py) on the soft floor. Returns (cfg, model, layout)."""
    from snake_mjx.config import FloorConfig, ModelConfig
    from snake_mjx.physics.model import build_model
    from snake_mjx.physics.reference import build_reference_model

    cfg = ModelConfig(floor=FloorConfig(kind=floor))
    m, lay = build_model(cfg) if floor == "hard" else build_reference_model(cfg)
    return cfg, m, lay


# The levers a benchmark row may change, one table for bench's flags, the row's ModelConfig and
# its JSON: (name, ModelConfig section, type, what it is). The flag is `--name-with-dashes`; 0 or
# '' keeps the config's default.
LEVERS = (
    ("max_contact_points", "sim", int, "MJX contact cap; the config's 0 is no cap"),
    ("iterations", "sim", int, "solver iterations"),
    ("ls_iterations", "sim", int, "line-search iterations"),
    ("cone", "sim", str, "pyramidal or elliptic"),
    ("timestep", "sim", float, "physics step in s"),
    ("newton_hessian", "sim", str, "dense or arrow"),
    ("solver_loop", "sim", str, "while, unrolled_linesearch or unrolled"),
    ("line_search", "sim", str, "zoom or exact"),
    ("schur_solve", "sim", str, "cholesky or fused (one Pallas kernel)"),
    ("slots_per_link", "floor", int, "soft-floor block slots per link (soft floor only)"),
)


def _applies(section: str, floor: str) -> bool:
    """Whether a lever of this ModelConfig section changes a row on this floor: the floor's
    levers (its blocks) exist on the soft floor only."""
    return section != "floor" or floor == "soft"


def _model_config(floor: str, solver: str, **levers):
    """ModelConfig of one benchmark row: defaults except the levers named (LEVERS; 0 or '' keeps
    the default)."""
    from snake_mjx.config import FloorConfig, ModelConfig, SimConfig

    unknown = set(levers) - {name for name, *_ in LEVERS}
    if unknown:
        raise TypeError(f"unknown levers {sorted(unknown)}; bench.LEVERS lists them")
    sections = {"sim": {}, "floor": {}}
    for name, section, _, _ in LEVERS:
        if levers.get(name) and _applies(section, floor):
            sections[section][name] = levers[name]
    return ModelConfig(floor=FloorConfig(kind=floor, **sections["floor"]),
                       sim=SimConfig(solver=solver, **sections["sim"]))


def _levers(cfg) -> dict:
    """The row's levers as they ran (the config's values, defaults included; 0 for a floor lever
    on the hard floor, which has no blocks), for its JSON."""
    row = {"solver": cfg.sim.solver}
    for name, section, _, _ in LEVERS:
        row[name] = getattr(getattr(cfg, section), name) if _applies(section, cfg.floor.kind) else 0
    return row


class TimingGate:
    """Lets several benchmark processes share one GPU without timing each other.

    Each process compiles on its own (compiles are CPU-bound and take most of a soft-floor row's
    time, so running rows side by side fits more of them into a device call); `ready()` then waits
    until all `n` processes have compiled, or until the deadline (a Unix time), and `timing()`
    holds an exclusive file lock, so that no other process's kernels, nor its compiles (the host
    launches a scan's kernels step by step and shares the CPU), fall inside a measurement.
    `TimingGate(None)` does nothing: one process alone.
    """

    def __init__(self, spec: str | None):
        self.dir = None
        self.all_ready = None  # after ready(): whether every process had compiled (None: no gate)
        if spec:  # "DIR:N:DEADLINE"
            d, n, deadline = spec.rsplit(":", 2)
            self.dir, self.n, self.deadline = Path(d), int(n), float(deadline)
            self.dir.mkdir(parents=True, exist_ok=True)

    def ready(self) -> None:
        if self.dir is None or self.all_ready is not None:
            return
        (self.dir / f"ready.{os.getpid()}").touch()
        while len(list(self.dir.glob("ready.*"))) < self.n and time.time() < self.deadline:
            time.sleep(0.5)
        self.all_ready = len(list(self.dir.glob("ready.*"))) >= self.n

    @contextlib.contextmanager
    def timing(self):
        self.ready()
        if self.dir is None:
            yield
            return
        with open(self.dir / "lock", "w") as f:
            fcntl.flock(f, fcntl.LOCK_EX)
            try:
                yield
            finally:
                fcntl.flock(f, fcntl.LOCK_UN)


_NO_GATE = TimingGate(None)


def bench_mjx(floor: str, batch: int, steps: int, solver: str = "CG", gate: TimingGate = _NO_GATE,
              **levers) -> dict:
    import jax
    import jax.numpy as jnp

    from snake_mjx.control.scripted import sidewinding_targets
    from snake_mjx.physics.sim import Simulator

    cfg = _model_config(floor, solver, **levers)
    sim = Simulator(cfg)
    mx = sim.model_for(sim.default_params)
    targets = jnp.asarray(sidewinding_targets(2 * steps, cfg.sim.timestep))
    state = rest_state(sim, mx, batch)

    @jax.jit
    def run(state, targets):
        def body(s, t):
            return jax.vmap(lambda si: sim.step(mx, si, t))(s), None

        return jax.lax.scan(body, state, targets)[0]

    t0 = time.perf_counter()  # compile apart from the first run: they scale differently
    compiled = run.lower(state, targets[:steps]).compile()
    compile_s = time.perf_counter() - t0
    print(f"# mjx {floor} batch {batch}: compiled in {compile_s:.1f} s", flush=True)
    with gate.timing():
        t0 = time.perf_counter()
        state = jax.block_until_ready(compiled(state, targets[:steps]))
        first_run_s = time.perf_counter() - t0
        t0 = time.perf_counter()
        state = jax.block_until_ready(compiled(state, targets[steps:]))
        run_s = time.perf_counter() - t0
    finite = bool(jnp.all(jnp.isfinite(state.data.qpos)))
    pool = {}
    if state.pool is not None:  # what fewer slots cost: cells in reach without a block
        pool = {"pool_overflow_max": int(jnp.max(state.pool.overflow)),
                "entered_in_contact_mean": float(jnp.mean(state.pool.entered_in_contact))}
    mem = _peak_bytes()
    return {"engine": "mjx", "floor": floor, "batch": batch, "steps": steps, **_levers(sim.cfg),
            "nv": int(sim.mj_model.nv), "nefc": int(state.data._impl.efc_J.shape[-2]),
            "compile_s": compile_s, "first_run_s": first_run_s,
            "first_call_s": compile_s + first_run_s, "run_s": run_s, "env_steps_per_s": batch * steps / run_s,
            "step_latency_ms": run_s / steps * 1e3, "peak_bytes": mem, "finite": finite,
            "gate_all_compiled": gate.all_ready, **pool}


def random_genomes(population: int):
    """(params (population, 10), PRNG keys (population,)): the rollout benchmark's individuals,
    uniform in the GA's gene bounds from key 0, the same on every run and device (so that a
    row's diverged members can be looked at again: experiments/divergence_check.py)."""
    import jax

    from snake_mjx.optim.ga import GENE_HIGH, GENE_LOW

    key = jax.random.PRNGKey(0)
    params = GENE_LOW + (GENE_HIGH - GENE_LOW) * jax.random.uniform(key, (population, 10))
    return params, jax.random.split(key, population)


def bench_rollout(floor: str, population: int, duration: float, solver: str = "Newton",
                  gate: TimingGate = _NO_GATE, **levers) -> dict:
    """Full rollouts (CPG + physics + fitness) of a population in one device call."""
    import jax
    import jax.numpy as jnp

    from snake_mjx.config import ObjectiveConfig
    from snake_mjx.rollout.loop import Rollout
    from snake_mjx.physics.sim import Simulator

    cfg = _model_config(floor, solver, **levers)
    sim = Simulator(cfg)
    ro = Rollout(sim, objective=ObjectiveConfig(duration=duration))
    params, keys = random_genomes(population)
    t0 = time.perf_counter()  # compiled ahead of time, so one timed run suffices (T = 30 s is long)
    fn = jax.jit(lambda p, k: ro.population(p, k)).lower(params, keys).compile()
    first = time.perf_counter() - t0
    print(f"# rollout {floor} population {population}: compiled in {first:.1f} s", flush=True)
    with gate.timing():
        t0 = time.perf_counter()
        score = jax.block_until_ready(fn(params, keys))
        run_s = time.perf_counter() - t0
    mem = _peak_bytes()
    n_steps = ro.n_steps + ro.n_settle
    return {"engine": "mjx-rollout", "floor": floor, **_levers(sim.cfg), "population": population,
            "duration": duration, "first_call_s": first, "generation_s": run_s,
            "rollouts_per_s": population / run_s, "step_latency_ms": run_s / n_steps * 1e3,
            "peak_bytes": mem, "diverged": int(jnp.sum(score.diverged)),
            "gate_all_compiled": gate.all_ready}


def _profile_stages(sim, mx):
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
            return m, SimState(d, s.pool), rows
        return stage

    def pool(m, s, rows):
        if sim.pool is None:
            return m, s, rows
        d, p = sim.pool.update(s.data, s.pool)
        return sim.pool.place(m, p), SimState(d, p), rows

    def arrow_rows(m, s, rows):
        d, rows = arrow.constraint_rows(m, s.data, sim.arrow)
        return m, SimState(mjx.transmission(m, d), s.pool), rows

    def arrow_solve(m, s, rows):
        sc = sim.cfg.sim
        return m, SimState(newton.solve(m, s.data, sim.arrow, rows, sc.solver_loop, sc.line_search,
                                        sc.schur_solve), s.pool), rows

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
    """A jitted program that runs `stages` (`_profile_stages`, or a prefix of them) on a batch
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


def rest_state(sim, mx, batch: int):
    """A batch of `batch` straight robots at rest on the floor (`Simulator.init`), on the device;
    jitted, since MJX run eagerly goes op by op (minutes on the soft floor, sim.ChunkRunner)."""
    import jax
    import jax.numpy as jnp

    return jax.device_put(jax.jit(jax.vmap(lambda _: sim.init(mx)))(jnp.arange(batch)), jax.devices()[0])


def in_contact_state(sim, mx, batch: int):
    """A batch of `batch` robots after 100 scripted sidewinding steps from rest, so that they
    stand and slide in contact (the state that the profiles time their stages on)."""
    import jax
    import jax.numpy as jnp

    from snake_mjx.control.scripted import sidewinding_targets

    targets = jnp.asarray(sidewinding_targets(100, sim.cfg.sim.timestep))
    state = rest_state(sim, mx, batch)
    return jax.jit(lambda st: jax.lax.scan(
        lambda s, t: (jax.vmap(lambda si: sim.step(mx, si, t))(s), None), st, targets)[0])(state)


def bench_profile(floor: str, batch: int, steps: int, solver: str = "Newton", on_stage=None,
                  gate: TimingGate = _NO_GATE, **levers) -> dict:
    """Where a batched step's time goes: each prefix of the step's stages (`_profile_stages`) is
    timed on its own in a jitted scan of `steps` repetitions, after 100 scripted steps so that the
    robot stands in contact; a stage's cost is the difference between consecutive prefixes (so
    small negative values are noise; the solver's iteration count varies with the state).
    `on_stage(result_so_far)` is called after each stage, so that a caller can keep and print the
    stages measured before a long compile is cut off. With a shared `gate`, every prefix is
    compiled before the first is timed, so that timings run after all the processes' compiles."""
    import jax

    from snake_mjx.physics.sim import Simulator

    cfg = _model_config(floor, solver, **levers)
    sim = Simulator(cfg)
    mx = sim.model_for(sim.default_params)
    state = in_contact_state(sim, mx, batch)
    stages = _profile_stages(sim, mx)
    jac_rows0 = _rows_placeholder(sim, mx, state)
    rows, programs = [], []  # programs compiled so far; rows[i] times programs[i]
    result = {"engine": "mjx-profile", "floor": floor, "batch": batch, "steps": steps,
              **_levers(sim.cfg), "stages": rows}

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
                gate: TimingGate = _NO_GATE, in_contact: bool = True, **levers) -> dict:
    """Where a batched step's device time goes, from one profiler trace of one compiled program
    (`snake_mjx.perf.devicetrace`): the step's stages (`_profile_stages`, each under its own named
    scope) repeated `steps` times in a jitted scan, on `bench_profile`'s state (100 scripted
    sidewinding steps, the robot in contact; `in_contact=False`: the robot at rest, one compile
    less). Two compiles (that state's and the program's), where `bench_profile` needs one per
    stage, and it also measures the device's idle time between kernels (launches, loop
    predicates). The trace runs under the `gate`'s lock."""
    import jax

    from snake_mjx.solver import newton
    from snake_mjx.perf.devicetrace import trace_program
    from snake_mjx.physics.sim import Simulator

    cfg = _model_config(floor, solver, **levers)
    sim = Simulator(cfg)
    mx = sim.model_for(sim.default_params)
    stages = _profile_stages(sim, mx)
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
    return {"engine": "mjx-trace", "floor": floor, "batch": batch, "steps": steps, **_levers(sim.cfg),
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


def _c_rollout_worker(args) -> float:
    floor, duration = args
    import jax

    from snake_mjx.config import CPGConfig
    from snake_mjx.control.params import load_params
    from snake_mjx.physics.reference import cpg_rollout_c

    jax.config.update("jax_platforms", "cpu")
    cfg, m, lay = _c_model(floor)
    n = int(round(duration / cfg.sim.timestep))
    params = load_params(TABLE1_HARD)
    t0 = time.perf_counter()
    cpg_rollout_c(cfg, m, lay, params, jax.random.PRNGKey(0), CPGConfig(), 0, n)
    return time.perf_counter() - t0


def bench_c_rollout(floor: str, duration: float, processes: int, full_duration: float = 30.0) -> dict:
    """The same controller in plain MuJoCo, one process per core; scaled to T = full_duration."""
    ctx = mp.get_context("spawn")
    with ctx.Pool(processes) as pool:
        secs = pool.map(_c_rollout_worker, [(floor, duration)] * processes)
    per_rollout = float(np.mean(secs)) * full_duration / duration
    return {"engine": "mujoco-c-rollout", "floor": floor, "processes": processes,
            "measured_duration": duration, "s_per_30s_rollout": per_rollout,
            "rollouts_per_s": processes / per_rollout}


def _c_worker(args) -> tuple[int, float]:
    floor, steps = args
    import mujoco

    from snake_mjx.physics.reference import servo_step_c
    from snake_mjx.control.scripted import sidewinding_targets

    cfg, m, lay = _c_model(floor)
    d = mujoco.MjData(m)
    targets = sidewinding_targets(steps, cfg.sim.timestep)
    t0 = time.perf_counter()
    for t in targets:
        servo_step_c(cfg, lay, m, d, t)
    return steps, time.perf_counter() - t0


def bench_c(floor: str, steps: int, processes: int) -> dict:
    ctx = mp.get_context("spawn")
    t0 = time.perf_counter()
    with ctx.Pool(processes) as pool:
        res = pool.map(_c_worker, [(floor, steps)] * processes)
    wall = time.perf_counter() - t0
    per_proc = [s / t for s, t in res]
    return {"engine": "mujoco-c", "floor": floor, "processes": processes, "steps": steps,
            "steps_per_s_per_process": float(np.mean(per_proc)),
            "env_steps_per_s": float(np.sum(per_proc)), "wall_s_incl_startup": wall,
            "model": "same MJCF" if floor == "hard" else "full static field 1.8 m x 0.8 m"}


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


def main(argv=None) -> None:
    p = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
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
        p.add_argument("--" + name.replace("_", "-"), type=kind, default=kind(),
                       help=f"{what} ({kind()!r}: config default)")
    p.add_argument("--rollouts", default="", help="populations for full-rollout timing, e.g. 64,256")
    p.add_argument("--duration", type=float, default=30.0, help="rollout length for --rollouts")
    p.add_argument("--c-duration", type=float, default=2.0, help="C rollout length (scaled to 30 s)")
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
            "cpus": os.cpu_count(), **_device_info(), "xla_flags": os.environ.get("XLA_FLAGS", "")}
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
