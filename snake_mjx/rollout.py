"""The batched rollout: the whole population in one device call (Sec. 4, Figure 8).

Per control step, inside a jitted `lax.scan`: tactile sensors from the last contact forces ->
Matsuoka network update (RK4, Eq. 9) -> joint targets -> servo -> `mjx.step` -> power and
displacement accumulators. `jax.vmap` runs individuals (and, when given, their floors) side by
side. Only a `Score` per individual leaves the device unless a trace is asked for.
"""

from __future__ import annotations

from typing import NamedTuple, Optional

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

    def start(self, params: jax.Array, key: jax.Array, floor: Optional[FloorParams] = None):
        """(model, network, carry, com at t = 0) of one individual after settling."""
        sim, lay = self.sim, self.sim.layout
        mx = sim.model_for(sim.default_params if floor is None else floor)
        net = cpg.network(params, lay.n_joints, self.cpg_cfg)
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

        def body(c: Carry, _):
            c, tr = self.control_step(mx, net, feedback, c)
            return c, (tr if trace else None)  # unused trace fields are dropped by XLA

        carry, tr = jax.lax.scan(body, carry, None, length=self.n_steps)
        result = self.finish(mx, com0, carry)
        return (result, tr) if trace else result

    def finish(self, mx, com0: jax.Array, carry: Carry) -> Score:
        com1 = robot_com(self.sim.layout, mx, carry.sim.data)
        return score(com0, com1, carry.work, ~carry.finite, self.objective)

    def population(self, params: jax.Array, keys: jax.Array, floor: Optional[FloorParams] = None,
                   feedback: bool = True) -> Score:
        """Scores of a population (P, 10 or 15) with keys (P,); `floor` batched (P,) or shared."""
        floor_axis = None
        if floor is not None and jnp.ndim(floor.spring_constant) == 1:
            floor_axis = 0
        fn = lambda p, k, fl: self.single(p, k, fl, feedback)  # noqa: E731
        return jax.vmap(fn, in_axes=(0, 0, floor_axis))(params, keys, floor)
