"""One physics step of the robot on its floor, batched-friendly: servo -> block pool ->
`newton.step` (MJX's step with its Newton Hessian solved by the arrow split's Schur complement,
the default on both floors) or `mjx.step`.

`Simulator` holds what is static (the compiled MuJoCo model, its MJX copy, index layout, block
pool); `SimState` is the pytree that changes. Per-member floor numbers (`FloorParams`) enter
through `model_for(params)`, a pure function, so a batch can hold many floors in one program.
"""

from __future__ import annotations

import dataclasses
import warnings
from typing import NamedTuple, Optional

import jax
import jax.numpy as jnp
import numpy as np
from mujoco import mjx

from snake_mjx.solver import arrow, newton
from snake_mjx.solver.static_rows import set_rows
from snake_mjx.config import ModelConfig
from snake_mjx.physics.floor import FloorParams, Pool, PoolState, apply_floor_params, floor_params
from snake_mjx.physics.model import Layout, build_model
from snake_mjx.physics.sensors import link_contact_force, tactile


class SimState(NamedTuple):
    data: mjx.Data
    pool: Optional[PoolState]  # None on the hard floor
    # () int32: the most contacts pressing at once (dist below the pair's margin, so a row with
    # force) in one condim group, over every step so far (`pressing_contacts`): what a contact
    # cap must stay above to drop nothing (`Simulator.contact_overflow`); counted only where the
    # cap binds and is certified (Simulator.certifies), 0 elsewhere
    contact_peak: jax.Array


def candidate_contacts(mx: mjx.Model) -> dict[int, int]:
    """{condim: contacts its geom pairs can emit}, before any cap: what MJX 3.17.0's
    `collision_driver.make_condim` counts, without its `max_contact_points` minimum."""
    from mujoco.mjx._src import collision_driver

    counts: dict[int, int] = {}
    if mx.opt.disableflags & mjx.DisableBit.CONTACT:
        return counts
    for key, pairs in collision_driver._geom_groups(mx).items():
        ncon = collision_driver._COLLISION_FUNC[key.types].ncon
        counts[key.condim] = counts.get(key.condim, 0) + ncon * len(pairs)
    return counts


def _check_one_margin(m) -> None:
    """The certificate ranks contacts by depth (as the cap does) and counts those below their
    margin: sound when every contact has the same margin and gap, as the package's models have
    (0 and 0). A ValueError otherwise."""
    margins = np.concatenate([m.pair_margin - m.pair_gap, m.geom_margin - m.geom_gap])
    if margins.size and np.ptp(margins) > 0:
        raise ValueError("a contact cap's check needs one margin - gap for every contact; this model has "
                         f"{np.unique(margins)} (set sim.max_contact_points = 0, or cap_overflow = 'scored')")


def pressing_contacts(d: mjx.Data) -> jax.Array:
    """() int32: the most contacts of one condim group in `d` whose rows can carry force
    (dist < includemargin; MJX zeroes every other contact's rows).

    MJX's cap (`max_contact_points`) keeps a condim group's deepest contacts, so while fewer
    than the cap of the kept ones press, the deepest dropped one (shallower than every kept
    one) does not press either: the cap dropped no contact with force, and the step is the
    uncapped step's but for the contacts' order (float round-off)."""
    contact = d._impl.contact
    dims = np.asarray(contact.dim)
    if dims.size == 0:
        return jnp.zeros((), jnp.int32)
    pressing = contact.dist < contact.includemargin
    return jnp.max(jnp.stack([jnp.sum(pressing[dims == c]) for c in np.unique(dims)])).astype(jnp.int32)


# The largest timestep that passed the soft floor's fidelity check (experiments/lever_fidelity.py)
# and kept a found gait's power at T = 30 s; 12 ms failed the check (docs/design.md,
# "Timestep, solver, precision").
MAX_SOFT_TIMESTEP = 0.008
# The smallest contact cap above what a straight robot at rest presses on the softest floor
# measured (371 at E = 1e3 Pa, experiments/results/cap_static.json): SimConfig's default.
MIN_SOFT_CAP = 384


class Simulator:
    """Static simulation context for one ModelConfig."""

    def __init__(self, cfg: ModelConfig):
        if cfg.floor.kind == "soft" and 0 < cfg.sim.max_contact_points < MIN_SOFT_CAP:
            warnings.warn(
                f"max_contact_points = {cfg.sim.max_contact_points} on the soft floor: MJX keeps only "
                "the deepest contacts, the ground's included, and a robot at rest presses more "
                "(201 at E = 8.75e3 Pa, 371 at 1e3; experiments/results/cap_static.json), so on "
                "these floors every rollout reaches the cap (Score.contact_overflow; with "
                "cap_overflow = 'diverged', the default, it scores f = inf). "
                f"{MIN_SOFT_CAP} or more keeps them; 0 keeps every contact.", UserWarning, stacklevel=2)
        if cfg.floor.kind == "soft" and cfg.sim.timestep > MAX_SOFT_TIMESTEP + 1e-12:
            warnings.warn(
                f"timestep = {cfg.sim.timestep} s on the soft floor: above {MAX_SOFT_TIMESTEP} s the "
                "block contacts fail the fidelity check against plain MuJoCo at 2 ms (in 2 s of "
                "sidewinding the COM leaves its path by 5% of the length at 8 ms, 24% at 12 ms, 81% "
                "at 16 ms; experiments/results/lever_fidelity.json).", UserWarning, stacklevel=2)
        # "auto" solver choices become the backend's (config.AUTO_SOLVE), so that cfg says what runs
        cfg = dataclasses.replace(cfg, sim=cfg.sim.resolved(jax.default_backend()))
        self.cfg = cfg
        self.mj_model, self.layout = build_model(cfg)
        self.mx = mjx.put_model(self.mj_model, impl="jax")
        self.pool: Optional[Pool] = (
            Pool(self.layout, cfg.floor, cfg.robot) if cfg.floor.kind == "soft" else None
        )
        self.default_params = floor_params(cfg.floor, cfg.robot)
        # whether the cap keeps fewer contacts than some condim group has: only then is there
        # anything to certify, and only then does a step count its pressing contacts (a step
        # whose program is otherwise unchanged keeps its bits: tests/test_render.py)
        self.cap_binds = 0 < cfg.sim.max_contact_points < max(candidate_contacts(self.mx).values(), default=0)
        # the certificate: counted where the cap binds, unless cap_overflow = "scored" (the
        # program, and the scores, of runs saved before the cap had one)
        self.certifies = self.cap_binds and cfg.sim.cap_overflow == "diverged"
        if self.certifies:
            _check_one_margin(self.mj_model)
        # the diagonal part of the arrow split: the block slots' slides (none on the hard floor)
        # and the servo references (world children too, each touched by its servo's row alone),
        # so that the dense part is the robot's own 20 dofs, not 34 (docs/design.md, "The arrow
        # split")
        self.arrow: Optional[arrow.ArrowLayout] = (
            arrow.arrow_layout(self.mj_model, np.append(self.layout.block_dof.ravel(),
                                                        self.layout.servo_ref_dof))
            if cfg.sim.uses_arrow() else None)

    # ---- pure functions -------------------------------------------------------------------
    def model_for(self, params: FloorParams) -> mjx.Model:
        """The MJX model with this member's floor numbers."""
        return apply_floor_params(self.mx, self.layout, params)

    def init(self, mx: mjx.Model, qpos: Optional[jax.Array] = None) -> SimState:
        """The straight robot at rest on the floor's resting surface (or at `qpos`)."""
        d = mjx.make_data(mx)
        if jax.config.jax_enable_x64:
            # MJX's make_data gives a few index fields (the tendon wraps') as int32 and its step
            # returns them as int64 under x64, which a scan's carry refuses
            d = jax.tree.map(lambda x: x.astype(jnp.int64) if x.dtype == jnp.int32 else x, d)
        if qpos is not None:
            d = d.replace(qpos=qpos)
        if self.arrow is not None:
            d = without_dense_jacobian(d)
        pool = None
        if self.pool is not None:
            d = mjx.kinematics(mx, d)
            d, pool = self.pool.update(d, self.pool.init())
            d = self.forward(self.pool.place(mx, pool), d)
        return SimState(d, pool, self._peak(jnp.zeros((), jnp.int32), d))

    def forward(self, mx: mjx.Model, d: mjx.Data) -> mjx.Data:
        """`mjx.forward` as `step` computes it: with the arrow step, its own forward dynamics
        (`newton.forward`), which leaves efc_J (empty: `without_dense_jacobian`) and make_data's
        zero qLD as they are. Not MJX's dense forward beside the arrow step: that would put a
        second copy of MJX's heavy passes in every soft program, for the same scores to the bit
        (docs/design.md, "Program-level choices")."""
        if self.arrow is None:
            return mjx.forward(mx, d)
        sc = self.cfg.sim
        return newton.forward(mx, d, self.arrow, sc.solver_loop, sc.line_search, sc.schur_solve)

    def servo_velocity(self, d: mjx.Data, joint_target: jax.Array) -> jax.Array:
        """CoppeliaSim's P-only position control: v = P * error / dyn_dt, clamped (Sec. 2.1.1)."""
        rob, servo = self.cfg.robot, self.cfg.servo
        target = jnp.clip(joint_target, -rob.joint_range, rob.joint_range)
        error = target - d.qpos[self.layout.joint_qpos]
        return jnp.clip(servo.p_gain * error / servo.control_dt, -rob.max_speed, rob.max_speed)

    def step(self, mx: mjx.Model, state: SimState, joint_target: jax.Array) -> SimState:
        """Advance one physics step with the servos driving towards `joint_target` (rad)."""
        d = state.data
        v_cmd = self.servo_velocity(d, joint_target)
        d = d.replace(qvel=set_rows(d.qvel, self.layout.servo_ref_dof, v_cmd))
        pool = state.pool
        if self.pool is not None:
            d, pool = self.pool.update(d, pool)
            mx = self.pool.place(mx, pool)
        if self.arrow is None:
            d = mjx.step(mx, d)
        else:
            sc = self.cfg.sim
            d = newton.step(mx, d, self.arrow, sc.solver_loop, sc.line_search, sc.schur_solve)
        return SimState(d, pool, self._peak(state.contact_peak, d))

    def _peak(self, peak: jax.Array, d: mjx.Data) -> jax.Array:
        """SimState.contact_peak after a step whose contacts `d` holds (counted where the cap
        binds and is certified; held at 0 elsewhere)."""
        return jnp.maximum(peak, pressing_contacts(d)) if self.certifies else peak

    def contact_overflow(self, state: SimState) -> jax.Array:
        """() bool: a contact with force may have been dropped in some step so far, by either of
        the soft floor's two caps (`cap_overflow`, `slots_overflow`; neither counts under its
        "scored": sim.cap_overflow, floor.slots_overflow). A rollout that overflows is scored
        like a diverged one (f = inf: `Rollout.finish`)."""
        return self.cap_overflow(state) | self.slots_overflow(state)

    def cap_overflow(self, state: SimState) -> jax.Array:
        """() bool: MJX's contact cap may have dropped a contact with force (as many pressed at
        once as it keeps: `pressing_contacts`). Never with no cap, with one that every condim
        group fits under (the hard floor's 30 contacts), or under cap_overflow = "scored"."""
        if not self.certifies:
            return jnp.zeros((), bool)
        return state.contact_peak >= self.cfg.sim.max_contact_points

    def slots_overflow(self, state: SimState) -> jax.Array:
        """() bool: a link's block slots dropped a contact with force (more cells touched it at
        rest than it has slots: `PoolState.lost`). Never on the hard floor or under
        floor.slots_overflow = "scored"."""
        if self.pool is None or self.cfg.floor.slots_overflow != "diverged":
            return jnp.zeros((), bool)
        return state.pool.lost > 0


def without_dense_jacobian(d: mjx.Data) -> mjx.Data:
    """`d` with its dense constraint Jacobian efc_J (nefc x nv) as an empty (nefc x 0) array.

    The arrow step never reads or writes efc_J (its rows live in the arrow split,
    `snake_mjx.solver.arrow`), but make_data's zeros are 5.3 MB of the uncapped soft floor's
    5.8 MB of state per individual (0.49 MB without), held by every batch of states outside a
    program (at batch 8192: 47 GB, 4 GB without); inside a program XLA does not materialise
    them, and a population scores the same to the bit without them (docs/design.md,
    "Program-level choices"). MJX's dense step forms efc_J afresh from such a Data."""
    nefc = d._impl.efc_J.shape[0]
    return d.replace(_impl=d._impl.replace(efc_J=jnp.zeros((nefc, 0), d._impl.efc_J.dtype)))


def applied_joint_torque(layout: Layout, d: mjx.Data) -> jax.Array:
    """(n_joints,) torque each servo applied in the last step (the tau_i of Eq. 8).

    The servo is a fixed tendon `q_joint - q_ref` with bounded frictionloss; its constraint
    force acts as +f on the joint and -f on the reference DOF, which nothing else touches.
    """
    return -d.qfrc_constraint[layout.servo_ref_dof]


def robot_com(layout: Layout, m: mjx.Model, d: mjx.Data) -> jax.Array:
    """Centre of mass of the robot's links (world, (3,))."""
    return links_com(layout, m, d.xipos[layout.link_body])


def links_com(layout: Layout, m: mjx.Model, link_xipos: jax.Array) -> jax.Array:
    """Centre of mass (3,) of the links whose own centres of mass are `link_xipos` (n_links, 3)."""
    mass = m.body_mass[layout.link_body]
    return jnp.sum(link_xipos * mass[:, None], 0) / jnp.sum(mass)


class StepTrace(NamedTuple):
    """Per-step signals recorded by `Simulator.run` (each with a leading time axis)."""

    com: jax.Array  # (3,) robot centre of mass
    link_pos: jax.Array  # (n_links, 3)
    tactile: jax.Array  # (n_links,) s_i
    joint_pos: jax.Array  # (n_joints,)
    joint_vel: jax.Array  # (n_joints,)
    torque: jax.Array  # (n_joints,) applied servo torque
    support_force: jax.Array  # () total vertical contact force on the robot


def trace_of(sim: "Simulator", mx: mjx.Model, d: mjx.Data) -> StepTrace:
    lay = sim.layout
    return StepTrace(
        com=robot_com(lay, mx, d),
        link_pos=d.xpos[lay.link_body],
        tactile=tactile(mx, d, lay),
        joint_pos=d.qpos[lay.joint_qpos],
        joint_vel=d.qvel[lay.joint_dof],
        torque=applied_joint_torque(lay, d),
        support_force=link_contact_force(mx, d, lay)[:, 2].sum(),
    )


def run_targets(sim: "Simulator", mx: mjx.Model, state: SimState, targets: jax.Array):
    """Step through joint targets (T, n_joints) with `lax.scan`; returns (state, StepTrace)."""

    def body(s, target):
        s = sim.step(mx, s, target)
        return s, trace_of(sim, mx, s.data)

    return jax.lax.scan(body, state, targets)


class ChunkRunner:
    """A jitted `run_targets` over fixed-length chunks, so one compilation serves any horizon.

    `run(mx, state, targets)` splits targets (T, n_joints) into chunks of `chunk` steps (T must
    be a multiple of `chunk`) and concatenates the traces on the host. `init(mx)` is
    `Simulator.init` jitted: called eagerly, MJX runs op by op, which on the soft floor takes a
    minute or more a call on a CPU, against one compile (docs/design.md, "Program-level choices").
    """

    def __init__(self, sim: "Simulator", chunk: int):
        self.sim, self.chunk = sim, chunk
        self._run = jax.jit(lambda mx, s, t: run_targets(sim, mx, s, t))
        self.init = jax.jit(sim.init)

    def run(self, mx: mjx.Model, state: SimState, targets) -> tuple[SimState, StepTrace]:
        targets = jnp.asarray(targets, jnp.float32)
        # Commit the state and the model's arrays to the device: jit keys its cache on
        # committed-ness, so a fresh (uncommitted) state would compile the chunk twice, once for it
        # and once for its output, and so did a model with one field replaced by a new array
        # (put_model's are committed). The model's numpy fields stay numpy (MJX reads them on the
        # host while tracing).
        device = jax.devices()[0]
        state = jax.device_put(state, device)
        mx = jax.tree.map(lambda x: jax.device_put(x, device) if isinstance(x, jax.Array) else x, mx)
        if targets.shape[0] % self.chunk:
            raise ValueError(f"{targets.shape[0]} steps is not a multiple of chunk {self.chunk}")
        traces = []
        for k in range(0, targets.shape[0], self.chunk):
            state, tr = self._run(mx, state, targets[k : k + self.chunk])
            traces.append(jax.device_get(tr))
        return state, jax.tree.map(lambda *x: np.concatenate(x), *traces)
