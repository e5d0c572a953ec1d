"""Throughput of the batched MJX step and of whole rollouts: env-steps/s of `vmap(Simulator.step)`
inside a jitted `lax.scan`, driven by the scripted sidewinding pattern so that contacts change as
in a real gait, and rollouts/s of random genomes over T (a search generation's work)."""

from __future__ import annotations

import time

from snake_mjx.perf.gate import NO_GATE, TimingGate
from snake_mjx.perf.levers import levers_of, model_config, peak_bytes


def bench_mjx(floor: str, batch: int, steps: int, solver: str = "CG", gate: TimingGate = NO_GATE,
              **levers) -> dict:
    import jax
    import jax.numpy as jnp

    from snake_mjx.control.scripted import sidewinding_targets
    from snake_mjx.physics.sim import Simulator

    cfg = model_config(floor, solver, **levers)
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
                "pool_lost_max": int(jnp.max(state.pool.lost)),
                "entered_in_contact_mean": float(jnp.mean(state.pool.entered_in_contact))}
    # the cap's certificate: fewer pressing than it keeps in every step, nothing with force dropped
    contacts = {"contact_peak_max": int(jnp.max(state.contact_peak)),
                "contact_overflow": int(jnp.sum(jax.vmap(sim.contact_overflow)(state)))}
    mem = peak_bytes()
    return {"engine": "mjx", "floor": floor, "batch": batch, "steps": steps, **levers_of(sim.cfg),
            "nv": int(sim.mj_model.nv), "nefc": int(state.data._impl.efc_J.shape[-2]),
            "compile_s": compile_s, "first_run_s": first_run_s,
            "first_call_s": compile_s + first_run_s, "run_s": run_s, "env_steps_per_s": batch * steps / run_s,
            "step_latency_ms": run_s / steps * 1e3, "peak_bytes": mem, "finite": finite,
            "gate_all_compiled": gate.all_ready, **pool, **contacts}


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
                  gate: TimingGate = NO_GATE, **levers) -> dict:
    """Full rollouts (CPG + physics + fitness) of a population in one device call."""
    import jax
    import jax.numpy as jnp

    from snake_mjx.config import ObjectiveConfig
    from snake_mjx.rollout.loop import Rollout
    from snake_mjx.physics.sim import Simulator

    cfg = model_config(floor, solver, **levers)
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
    mem = peak_bytes()
    n_steps = ro.n_steps + ro.n_settle
    return {"engine": "mjx-rollout", "floor": floor, **levers_of(sim.cfg), "population": population,
            "duration": duration, "first_call_s": first, "generation_s": run_s,
            "rollouts_per_s": population / run_s, "step_latency_ms": run_s / n_steps * 1e3,
            "peak_bytes": mem, "diverged": int(jnp.sum(score.nonfinite)),  # non-finite numbers
            "contact_overflow": int(jnp.sum(score.contact_overflow)),  # lost contacts: cap or slots
            "gate_all_compiled": gate.all_ready}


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
