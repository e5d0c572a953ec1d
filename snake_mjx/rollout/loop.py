"""The batched rollout: the whole population in one device call (Sec. 4, Figure 8).

Per control step, inside a jitted `lax.scan`: tactile sensors from the last contact forces ->
Matsuoka network update (RK4, Eq. 9) -> joint targets -> servo -> `Simulator.step` -> power and
displacement accumulators. `jax.vmap` runs individuals (and, when given, their floors) side by
side. Only a `Score` per individual leaves the device unless a trace is asked for.

The settling before t = 0 (joints held straight, CPG held) runs in the same scan as the gait, its
steps told apart by a step counter: the physics step, the largest part of the program, is then
compiled once, not once for settling and once for the gait (about half the compile of two scans
on the CPU: docs/design.md, "Program-level choices").
"""

from __future__ import annotations

from typing import Any, Callable, NamedTuple, Optional

import jax
import jax.numpy as jnp
from mujoco import mjx

from snake_mjx.control import cpg
from snake_mjx.config import CPGConfig, ObjectiveConfig
from snake_mjx.physics.floor import FloorParams
from snake_mjx.rollout.objective import Score, power, score
from snake_mjx.physics.sensors import tactile
from snake_mjx.physics.sim import SimState, Simulator, applied_joint_torque, links_com, robot_com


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
    work: jax.Array  # () J since t = 0 (settling is not counted)
    finite: jax.Array  # () bool: every state so far finite
    steps: jax.Array  # () int32: steps taken, settling included
    # (n_links, 3) the links' COMs at t = 0 (the end of settling; the start while settling), kept
    # as positions, not summed in the loop: a sum there rounds differently at each batch size
    link_com_start: jax.Array


class Rollout:
    """Evaluates parameter vectors (Eq. 3) on a Simulator's floor for `objective.duration`."""

    def __init__(self, sim: Simulator, cpg_cfg: CPGConfig = CPGConfig(),
                 objective: ObjectiveConfig = ObjectiveConfig()):
        self.sim, self.cpg_cfg, self.objective = sim, cpg_cfg, objective
        dt = sim.cfg.sim.timestep
        self.dt = dt
        self.n_steps = int(round(objective.duration / dt))
        self.n_settle = int(round(objective.settle_time / dt))
        self._segment_programs = {}  # population_in_segments' jitted programs (_segment_program)

    def model_and_network(self, params: jax.Array, floor: Optional[FloorParams] = None):
        """The floor's model and the individual's Matsuoka network (both cheap to rebuild)."""
        sim = self.sim
        mx = sim.model_for(sim.default_params if floor is None else floor)
        return mx, cpg.network(params, sim.layout.n_joints, self.cpg_cfg)

    def begin(self, params: jax.Array, key: jax.Array, floor: Optional[FloorParams] = None):
        """(model, network, carry) of one individual at t = -settle_time: the straight robot
        placed on the floor, before settling."""
        lay = self.sim.layout
        mx, net = self.model_and_network(params, floor)
        state0 = self.sim.init(mx)
        carry = Carry(state0, cpg.init_state(key, lay.n_joints + 1, self.cpg_cfg), jnp.zeros(()),
                      jnp.array(True), jnp.zeros((), jnp.int32), state0.data.xipos[lay.link_body])
        return mx, net, carry

    def start(self, params: jax.Array, key: jax.Array, floor: Optional[FloorParams] = None,
              feedback: bool | jax.Array = True):
        """(model, network, carry) of one individual at t = 0, after `n_settle` steps of settling,
        for callers that scan the gait in their own frames (render, validate). `single` settles
        inside its one scan instead."""
        mx, net, carry = self.begin(params, key, floor)
        return mx, net, self.advance(mx, net, feedback, carry, self.n_settle)[0]

    def control_step(self, mx, net, feedback, c: Carry) -> tuple[Carry, Trace]:
        """One step of Figure 8: sensors -> CPG (RK4) -> targets -> servo -> physics step -> power.

        While `c.steps < n_settle` it is a settling step instead: the same physics step with the
        joints held at 0, the CPG held at its initial state and no work counted; the COM after
        the last one is the rollout's start (Eq. 5's d is measured from it)."""
        sim, lay = self.sim, self.sim.layout
        settling = c.steps < self.n_settle
        s = tactile(mx, c.sim.data, lay)
        feed = cpg.feedback_input(net, s, feedback)
        moved = cpg.rk4_step(c.cpg, net, feed, self.dt)
        cs = jax.tree.map(lambda held, new: jnp.where(settling, held, new), c.cpg, moved)
        target = jnp.where(settling, 0.0, cpg.joint_targets(cs))
        st = sim.step(mx, c.sim, target)
        tau = applied_joint_torque(lay, st.data)
        p = jnp.where(settling, 0.0, power(tau, self.objective))
        finite = c.finite & jnp.all(jnp.isfinite(st.data.qpos)) & jnp.isfinite(p)
        steps = c.steps + 1
        link_com = st.data.xipos[lay.link_body]
        link_com_start = jnp.where(steps == self.n_settle, link_com, c.link_com_start)
        tr = Trace(robot_com(lay, mx, st.data), st.data.xpos[lay.link_body], target,
                   st.data.qpos[lay.joint_qpos], cpg.output(cs), s, tau, p)
        return Carry(st, cs, c.work + p * self.dt, finite, steps, link_com_start), tr

    def single(self, params: jax.Array, key: jax.Array, floor: Optional[FloorParams] = None,
               feedback: bool | jax.Array = True, trace: bool = False):
        """Score (and optionally the Trace from t = 0) of one individual: settling and the gait
        in one scan. Pure; vmap it for a population."""
        mx, net, carry = self.begin(params, key, floor)
        carry, tr = self.advance(mx, net, feedback, carry, self.n_settle + self.n_steps, trace)
        result = self.finish(mx, carry)
        return (result, jax.tree.map(lambda x: x[self.n_settle:], tr)) if trace else result

    def snapshots(self, params: jax.Array, key: jax.Array, every: int,
                  take: Callable[[mjx.Model, Carry], Any], feedback: bool | jax.Array = True,
                  floor: Optional[FloorParams] = None, trace: bool = False):
        """`single`, with `take(model, carry)` kept after every `every` steps from t = 0 (the
        video's frames, the top views' link positions): (Score, snapshots with a leading axis of
        n_steps // every, Trace from t = 0 or None). The same one scan as `single`, the
        snapshots written into a buffer in its carry, so the physics step compiles once."""
        if every < 1:
            raise ValueError(f"every must be at least 1, got {every}")
        mx, net, carry = self.begin(params, key, floor)
        n_shots = self.n_steps // every
        blank = jax.tree.map(lambda x: jnp.zeros((n_shots, *jnp.shape(x)), jnp.result_type(x)),
                             jax.eval_shape(take, mx, carry))

        def body(c_shots, _):
            c, shots = c_shots
            c, tr = self.control_step(mx, net, feedback, c)
            since_start = c.steps - self.n_settle
            index = jnp.clip(since_start // every - 1, 0, max(n_shots - 1, 0))
            due = (since_start > 0) & (since_start % every == 0) & (since_start // every <= n_shots)
            if n_shots:
                shots = jax.tree.map(lambda buf, x: buf.at[index].set(jnp.where(due, x, buf[index])),
                                     shots, take(mx, c))
            return (c, shots), (tr if trace else None)

        (carry, shots), tr = jax.lax.scan(body, (carry, blank), None, length=self.n_settle + self.n_steps)
        tr = jax.tree.map(lambda x: x[self.n_settle:], tr) if trace else None
        return self.finish(mx, carry), shots, tr

    def advance(self, mx, net, feedback, carry: Carry, n_steps: int, trace: bool = False):
        """`n_steps` steps (settling first while `carry.steps < n_settle`) in a `lax.scan`:
        (carry, Trace or None)."""

        def body(c: Carry, _):
            c, tr = self.control_step(mx, net, feedback, c)
            return c, (tr if trace else None)  # unused trace fields are dropped by XLA

        return jax.lax.scan(body, carry, None, length=n_steps)

    def finish(self, mx, carry: Carry) -> Score:
        lay = self.sim.layout
        com_start = links_com(lay, mx, carry.link_com_start)
        # a run that lost contacts at the cap or the block slots scores as diverged: its physics
        # is not the floor's
        return score(com_start, robot_com(lay, mx, carry.sim.data), carry.work, ~carry.finite, self.objective,
                     self.sim.contact_overflow(carry.sim))

    def population(self, params: jax.Array, keys: jax.Array, floor: Optional[FloorParams] = None,
                   feedback: bool = True) -> Score:
        """Scores of a population (P, 10 or 15) with keys (P,); `floor` batched (P,) or shared."""
        fn = lambda p, k, fl: self.single(p, k, fl, feedback)  # noqa: E731
        return jax.vmap(fn, in_axes=(0, 0, _floor_axis(floor)))(params, keys, floor)

    def population_in_segments(self, params: jax.Array, keys: jax.Array,
                               floor: Optional[FloorParams] = None, feedback: bool = True,
                               segment_steps: int = 500,
                               on_segment: Optional[Callable[[int, int], None]] = None) -> Score:
        """`population`, run as several device calls of `segment_steps` steps each (settling
        included), with `on_segment(steps_done, n_settle + n_steps)` called on the host after
        each, so a long rollout can report progress (the searches report per generation; five
        30 s soft rollouts run for minutes on a CPU). The same steps in the same order:
        the same Score as `population` to float rounding. Compiles a start, a segment (and a
        shorter last one when `segment_steps` does not divide the steps) and a finish program,
        once per Rollout (`_segment_program`)."""
        if segment_steps < 1:
            raise ValueError(f"segment_steps must be at least 1, got {segment_steps}")
        axis = _floor_axis(floor)
        begin, end = self._segment_program("begin", axis), self._segment_program("end", axis)
        carry = begin(params, keys, floor)
        done, total = 0, self.n_settle + self.n_steps
        while done < total:
            n = min(segment_steps, total - done)
            carry = jax.block_until_ready(self._segment_program(("advance", n, feedback), axis)(params, floor, carry))
            done += n
            if on_segment is not None:
                on_segment(done, total)
        return end(params, floor, carry)

    def _segment_program(self, what, floor_axis: Optional[int]):
        """population_in_segments' jitted programs, built once per Rollout: "begin", "end" or
        ("advance", n_steps, feedback), vmapped over individuals (and floors on `floor_axis`).
        A later call, or a run whose last segment is shorter, reuses what was compiled."""
        programs = self._segment_programs
        if (what, floor_axis) not in programs:
            if what == "begin":
                fn = lambda p, k, fl: self.begin(p, k, fl)[2]  # noqa: E731
                axes = (0, 0, floor_axis)
            elif what == "end":
                fn = lambda p, fl, c: self.finish(self.model_and_network(p, fl)[0], c)  # noqa: E731
                axes = (0, floor_axis, 0)
            else:
                _, n, feedback = what

                def fn(p, fl, c):
                    mx, net = self.model_and_network(p, fl)
                    return self.advance(mx, net, feedback, c, n)[0]
                axes = (0, floor_axis, 0)
            programs[(what, floor_axis)] = jax.jit(jax.vmap(fn, in_axes=axes))
        return programs[(what, floor_axis)]


def _floor_axis(floor: Optional[FloorParams]) -> Optional[int]:
    """vmap axis of a floor: 0 when its parameters are batched (one floor per individual)."""
    if floor is not None and jnp.ndim(floor.spring_constant) == 1:
        return 0
    return None
