"""The batched rollout: the whole population in one device call (Sec. 4, Figure 8).

Per control step, inside a jitted `lax.scan`: tactile sensors from the last contact forces ->
Matsuoka network update (RK4, Eq. 9) -> joint targets -> servo -> `mjx.step` -> power and
displacement accumulators. `jax.vmap` runs individuals (and, when given, their floors) side by
side. Only a `Score` per individual leaves the device unless a trace is asked for.
"""

from __future__ import annotations

from typing import Callable, NamedTuple, Optional

import jax
import jax.numpy as jnp

from snake_mjx import cpg
from snake_mjx.config import CPGConfig, ObjectiveConfig
from snake_mjx.floor import FloorParams
from snake_mjx.objective import Score, power, score
from snake_mjx.sensors import tactile
from snake_mjx.sim import SimState, Simulator, applied_joint_torque, robot_com


class Trace(NamedTuple):
    """Per-step signals of a traced rollout (leading axis: time after settling)."""

    com: jax.Array  # (3,)
    link_pos: jax.Array  # (n_links, 3)
    joint_target: jax.Array  # (n_joints,)
    joint_pos: jax.Array  # (n_joints,)
    cpg_output: jax.Array  # (n_cpg,)
    tactile: jax.Array  # (n_links,)
    torque: jax.Array  # (n_joints,)
    power: jax.Array  # ()


class Carry(NamedTuple):
    sim: SimState
    cpg: cpg.CPGState
    work: jax.Array
    finite: jax.Array


class Rollout:
    """Evaluates parameter vectors (Eq. 3) on a Simulator's floor for `objective.duration`."""

    def __init__(self, sim: Simulator, cpg_cfg: CPGConfig = CPGConfig(),
                 objective: ObjectiveConfig = ObjectiveConfig()):
        self.sim, self.cpg_cfg, self.objective = sim, cpg_cfg, objective
        dt = sim.cfg.sim.timestep
        self.dt = dt
        self.n_steps = int(round(objective.duration / dt))
        self.n_settle = int(round(objective.settle_time / dt))

    def settle(self, mx) -> SimState:
        """The straight robot resting on the floor: `n_settle` steps with the joints held at 0."""
        state = self.sim.init(mx)
        zeros = jnp.zeros(self.sim.layout.n_joints)
        return jax.lax.fori_loop(0, self.n_settle, lambda _, s: self.sim.step(mx, s, zeros), state)

    def model_and_network(self, params: jax.Array, floor: Optional[FloorParams] = None):
        """The floor's model and the individual's Matsuoka network (both cheap to rebuild)."""
        sim = self.sim
        mx = sim.model_for(sim.default_params if floor is None else floor)
        return mx, cpg.network(params, sim.layout.n_joints, self.cpg_cfg)

    def start(self, params: jax.Array, key: jax.Array, floor: Optional[FloorParams] = None):
        """(model, network, carry, com at t = 0) of one individual after settling."""
        lay = self.sim.layout
        mx, net = self.model_and_network(params, floor)
        state0 = self.settle(mx)
        carry = Carry(state0, cpg.init_state(key, lay.n_joints + 1, self.cpg_cfg),
                      jnp.zeros(()), jnp.array(True))
        return mx, net, carry, robot_com(lay, mx, state0.data)

    def control_step(self, mx, net, feedback, c: Carry) -> tuple[Carry, Trace]:
        """One step of Figure 8: sensors -> CPG (RK4) -> targets -> servo -> mjx.step -> power."""
        sim, lay = self.sim, self.sim.layout
        s = tactile(mx, c.sim.data, lay)
        feed = cpg.feedback_input(net, s, feedback)
        cs = cpg.rk4_step(c.cpg, net, feed, self.dt)
        target = cpg.joint_targets(cs)
        st = sim.step(mx, c.sim, target)
        tau = applied_joint_torque(lay, st.data)
        p = power(tau, self.objective)
        finite = c.finite & jnp.all(jnp.isfinite(st.data.qpos)) & jnp.isfinite(p)
        tr = Trace(robot_com(lay, mx, st.data), st.data.xpos[lay.link_body], target,
                   st.data.qpos[lay.joint_qpos], cpg.output(cs), s, tau, p)
        return Carry(st, cs, c.work + p * self.dt, finite), tr

    def single(self, params: jax.Array, key: jax.Array, floor: Optional[FloorParams] = None,
               feedback: bool | jax.Array = True, trace: bool = False):
        """Score (and optionally Trace) of one individual. Pure; vmap it for a population."""
        mx, net, carry, com0 = self.start(params, key, floor)
        carry, tr = self.advance(mx, net, feedback, carry, self.n_steps, trace)
        result = self.finish(mx, com0, carry)
        return (result, tr) if trace else result

    def advance(self, mx, net, feedback, carry: Carry, n_steps: int, trace: bool = False):
        """`n_steps` control steps in a `lax.scan`: (carry, Trace or None)."""

        def body(c: Carry, _):
            c, tr = self.control_step(mx, net, feedback, c)
            return c, (tr if trace else None)  # unused trace fields are dropped by XLA

        return jax.lax.scan(body, carry, None, length=n_steps)

    def finish(self, mx, com0: jax.Array, carry: Carry) -> Score:
        com1 = robot_com(self.sim.layout, mx, carry.sim.data)
        return score(com0, com1, carry.work, ~carry.finite, self.objective)

    def population(self, params: jax.Array, keys: jax.Array, floor: Optional[FloorParams] = None,
                   feedback: bool = True) -> Score:
        """Scores of a population (P, 10 or 15) with keys (P,); `floor` batched (P,) or shared."""
        fn = lambda p, k, fl: self.single(p, k, fl, feedback)  # noqa: E731
        return jax.vmap(fn, in_axes=(0, 0, _floor_axis(floor)))(params, keys, floor)

    def population_in_segments(self, params: jax.Array, keys: jax.Array,
                               floor: Optional[FloorParams] = None, feedback: bool = True,
                               segment_steps: int = 500,
                               on_segment: Optional[Callable[[int, int], None]] = None) -> Score:
        """`population`, run as several device calls of `segment_steps` control steps each, with
        `on_segment(steps_done, n_steps)` called on the host after each, so a long rollout can
        report progress (the searches report per generation; five 30 s soft rollouts on a 2-core
        CPU run for ~7 minutes). The same control step in the same order: the same Score as
        `population` to float rounding. Compiles a settle, a segment (and a shorter last one
        when `segment_steps` does not divide the horizon) and a finish program."""
        if segment_steps < 1:
            raise ValueError(f"segment_steps must be at least 1, got {segment_steps}")
        axes = (0, 0, _floor_axis(floor))

        def begin(p, k, fl):
            _, _, carry, com0 = self.start(p, k, fl)
            return carry, com0

        def segment(n):
            def one(p, fl, c):
                mx, net = self.model_and_network(p, fl)
                return self.advance(mx, net, feedback, c, n)[0]
            return jax.jit(jax.vmap(one, in_axes=(0, axes[2], 0)))

        def end(p, fl, com0, c):
            return self.finish(self.model_and_network(p, fl)[0], com0, c)

        carry, com0 = jax.jit(jax.vmap(begin, in_axes=axes))(params, keys, floor)
        programs, done = {}, 0
        while done < self.n_steps:
            n = min(segment_steps, self.n_steps - done)
            if n not in programs:
                programs[n] = segment(n)
            carry = jax.block_until_ready(programs[n](params, floor, carry))
            done += n
            if on_segment is not None:
                on_segment(done, self.n_steps)
        return jax.jit(jax.vmap(end, in_axes=(0, axes[2], 0, 0)))(params, floor, com0, carry)


def _floor_axis(floor: Optional[FloorParams]) -> Optional[int]:
    """vmap axis of a floor: 0 when its parameters are batched (one floor per individual)."""
    if floor is not None and jnp.ndim(floor.spring_constant) == 1:
        return 0
    return None
