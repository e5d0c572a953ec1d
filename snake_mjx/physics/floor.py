"""The soft floor near the robot: a pool of sprung blocks that follows the links (Sec. 2.2).

The paper generated blocks only in the vicinity of the robot (its Figure 5). We do the same with a
fixed pool of block slots per link, so every shape is static and the pool runs under `jax.vmap`.
The floor is an infinite 2 cm grid of world cells (cell (i, j) has its block at (i, j) * pitch);
each step, before `mjx.step`:

1. Every link looks at a `window x window` square of cells around its centre.
2. A cell belongs to the link whose axis segment is nearest to the cell's resting sphere centre
   (ties to the lower link index). Ownership is unique, so each world cell is at most one block.
   Since the robot's surface is the union of its capsules, the nearest segment is also the one
   whose capsule that sphere touches, so pairing a slot with its owner link alone loses no
   contact.
3. Owned cells within `R + r + capture_margin` of the axis are in reach; the nearest
   `slots_per_link` of them go into that link's slots: each slot's block body is moved to its
   cell by writing `body_pos` into the model used for this step (`Pool.place`). A block is a
   world child with one vertical slide joint, so moving its body is exact; MJX does not move the
   children of mocap bodies (its `kinematics` sets only the mocap body's own pose), so mocap
   carriers cannot be used.
4. A block keeps its slide-joint state while its cell stays in the pool, whichever link owns it
   now (found through the previous step's cell -> slot maps); a cell that enters the pool enters at
   rest. Slots with no cell are parked far below.

`PoolState` carries the maps and three diagnostics: `overflow` (in-reach cells that found no
slot, the capture margin's included), `lost` (cells that touch a link at rest and found no slot:
contacts with force the pool dropped, which `Simulator.contact_overflow` flags) and
`entered_in_contact` (cells that entered the pool already touched by the robot, which would start
at rest while compressed). Tests hold all three at zero on the default floors.
"""

from __future__ import annotations

import dataclasses

from typing import NamedTuple

import jax
import jax.numpy as jnp
import numpy as np
from mujoco import mjx

from snake_mjx.solver.static_rows import set_rows
from snake_mjx.config import GRAVITY, FloorConfig, RobotConfig
from snake_mjx.physics.model import PARK_HEIGHT, Layout


class FloorParams(NamedTuple):
    """Floor numbers that may differ per batch member without a recompile (scalars)."""

    spring_constant: jax.Array  # K, N/m (Eq. 1)
    damping: jax.Array  # C, N s/m
    block_mass: jax.Array  # M, kg
    friction: jax.Array  # robot-floor friction coefficient


def floor_params(floor: FloorConfig, robot: RobotConfig | None = None) -> FloorParams:
    """The per-member floor numbers of a FloorConfig (K and C derived as in Sec. 2.2)."""
    fr = floor.friction if robot is None else max(floor.friction, robot.friction)
    return FloorParams(
        spring_constant=jnp.asarray(floor.spring_constant, jnp.float32),
        damping=jnp.asarray(floor.damping, jnp.float32),
        block_mass=jnp.asarray(floor.block_mass, jnp.float32),
        friction=jnp.asarray(fr, jnp.float32),
    )


def floor_set(floor: FloorConfig, robot: RobotConfig | None = None, youngs_moduli=(),
              frictions=()) -> FloorParams:
    """(F,) FloorParams of floors that differ from `floor` only in E and/or friction.

    An empty sequence keeps `floor`'s value; two non-empty ones pair up element by element; a
    friction is the robot-floor contact coefficient itself. One
    compiled model serves them all (a sweep or a robust objective is a batch axis, Sec. 2.2).
    """
    youngs_moduli, frictions = tuple(youngs_moduli), tuple(frictions)
    if youngs_moduli and frictions and len(youngs_moduli) != len(frictions):
        raise ValueError("youngs_moduli and frictions must have the same length")
    if youngs_moduli and floor.kind != "soft":
        raise ValueError("Young's modulus only varies on the soft floor (the hard floor has no blocks)")
    n = max(len(youngs_moduli), len(frictions), 1)
    members = []
    for i in range(n):
        kw = {"youngs_modulus": float(youngs_moduli[i])} if youngs_moduli else {}
        member = floor_params(dataclasses.replace(floor, **kw), robot)
        if frictions:  # the robot-floor contact coefficient itself (not combined with the robot's)
            member = member._replace(friction=jnp.asarray(float(frictions[i]), jnp.float32))
        members.append(member)
    return jax.tree.map(lambda *x: jnp.stack(x), *members)


def apply_floor_params(mx: mjx.Model, layout: Layout, params: FloorParams) -> mjx.Model:
    """Write `params` into the MJX model (pure; vmap it to give each member its own floor).

    Stiffness, damping and mass of every block slide joint, its spring reference (so that the
    floor stays L thick at rest under gravity), and the friction of every robot-floor pair.
    """
    friction = mx.pair_friction.at[layout.floor_pairs, 0:2].set(params.friction)
    mx = mx.replace(pair_friction=friction)
    if layout.floor_kind != "soft":
        return mx
    joints, dofs, bodies = (a.ravel() for a in (layout.block_joint, layout.block_dof, layout.block_body))
    qpos_adr = layout.block_qpos.ravel()
    k, c, m = params.spring_constant, params.damping, params.block_mass
    # A solid sphere's inertia scales with its mass; the slide joint only sees the mass.
    inertia_scale = m / mx.body_mass[bodies]
    return mx.replace(
        jnt_stiffness=mx.jnt_stiffness.at[joints].set(k),
        dof_damping=mx.dof_damping.at[dofs].set(c),
        body_mass=mx.body_mass.at[bodies].set(m),
        body_inertia=mx.body_inertia.at[bodies].multiply(inertia_scale[:, None]),
        qpos_spring=mx.qpos_spring.at[qpos_adr].set(m * GRAVITY / k),
        pair_friction=friction,
    )


class PoolState(NamedTuple):
    """Which world cell each block slot holds (int32 cell indices)."""

    anchor: jax.Array  # (n_links, 2) lowest cell index of each link's window
    slot_of_cell: jax.Array  # (n_links, W, W) slot holding that window cell, or -1
    cell: jax.Array  # (n_links, S, 2) world cell of each slot
    active: jax.Array  # (n_links, S) slot holds a cell
    overflow: jax.Array  # () most in-reach cells without a slot, over all steps
    lost: jax.Array  # () most cells touching a link at rest without a slot, over all steps
    entered_in_contact: jax.Array  # () cells that entered while already touched, summed
    block_pos: jax.Array  # (n_links, S, 3) body position of each slot's block (q = 0)


def link_segments(layout: Layout, d: mjx.Data) -> tuple[jax.Array, jax.Array]:
    """World end points (front, back) of each link's capsule axis, each (n_links, 3)."""
    pos = d.xpos[layout.link_body]
    axis = d.xmat[layout.link_body][:, :, 0]
    ext = jnp.asarray(layout.link_half_length, pos.dtype)
    return pos + axis * ext[:, :1], pos + axis * ext[:, 1:]


def point_segment_distance(p: jax.Array, a: jax.Array, b: jax.Array) -> jax.Array:
    """Distance from points p (..., 3) to segments a-b (3,), broadcasting."""
    ab = b - a
    t = jnp.clip(jnp.sum((p - a) * ab, -1) / jnp.maximum(jnp.sum(ab * ab), 1e-12), 0.0, 1.0)
    return jnp.linalg.norm(p - (a + t[..., None] * ab), axis=-1)


class Pool:
    """The block-pool update as a pure function of (data, PoolState) with static geometry."""

    def __init__(self, layout: Layout, floor: FloorConfig, robot: RobotConfig):
        if layout.floor_kind != "soft":
            raise ValueError("the block pool exists only on the soft floor")
        self.layout = layout
        self.window = floor.window
        self.slots = floor.slots_per_link
        self.pitch = floor.cell_size
        self.rest_z = layout.block_rest_z
        self.contact_reach = robot.radius + floor.sphere_radius
        self.reach = self.contact_reach + floor.capture_margin
        w = np.arange(self.window)
        self.offsets = np.stack(np.meshgrid(w, w, indexing="ij"), -1).reshape(-1, 2)  # (W*W, 2)

    def init(self) -> PoolState:
        n, W, S = self.layout.n_links, self.window, self.slots
        return PoolState(
            anchor=jnp.zeros((n, 2), jnp.int32),
            slot_of_cell=jnp.full((n, W, W), -1, jnp.int32),
            cell=jnp.zeros((n, S, 2), jnp.int32),
            active=jnp.zeros((n, S), bool),
            overflow=jnp.zeros((), jnp.int32),
            lost=jnp.zeros((), jnp.int32),
            entered_in_contact=jnp.zeros((), jnp.int32),
            block_pos=jnp.zeros((n, S, 3)).at[..., 2].set(PARK_HEIGHT),
        )

    def cell_centre(self, cell: jax.Array) -> jax.Array:
        """World position of the resting sphere centre of integer cells (..., 2)."""
        xy = cell.astype(jnp.float32) * self.pitch
        return jnp.concatenate([xy, jnp.full(xy.shape[:-1] + (1,), self.rest_z, xy.dtype)], -1)

    def update(self, d: mjx.Data, state: PoolState) -> tuple[mjx.Data, PoolState]:
        """Assign cells to slots for the robot pose in `d`; returns data ready for `mjx.step`."""
        lay, W, S = self.layout, self.window, self.slots
        n = lay.n_links
        front, back = link_segments(lay, d)
        centre = 0.5 * (front + back)
        anchor = jnp.round(centre[:, :2] / self.pitch).astype(jnp.int32) - W // 2
        cells = anchor[:, None, :] + jnp.asarray(self.offsets, jnp.int32)[None]  # (n, W*W, 2)
        pts = self.cell_centre(cells)  # (n, W*W, 3)
        # distance of every candidate cell to every link's axis: (n, W*W, n)
        dist = jax.vmap(point_segment_distance, in_axes=(None, 0, 0), out_axes=-1)(pts, front, back)
        owner = jnp.argmin(dist, axis=-1)
        own_dist = jnp.take_along_axis(dist, jnp.arange(n)[:, None, None], axis=-1)[..., 0]
        in_reach = (owner == jnp.arange(n)[:, None]) & (own_dist < self.reach)
        score = jnp.where(in_reach, own_dist, jnp.inf)
        neg_top, idx = jax.lax.top_k(-score, S)  # nearest first, (n, S)
        active = jnp.isfinite(neg_top)
        overflow = jnp.maximum(jnp.sum(in_reach, axis=1) - S, 0).max()
        # the slots take the nearest cells first, so a touching cell is left out only when more
        # cells touch the link than it has slots
        touching = in_reach & (own_dist < self.contact_reach)
        lost = jnp.maximum(jnp.sum(touching, axis=1) - S, 0).max()
        new_cell = jnp.take_along_axis(cells, idx[..., None], axis=1)  # (n, S, 2)
        slot_ids = jnp.broadcast_to(jnp.arange(S, dtype=jnp.int32), (n, S))
        flat_map = jnp.full((n, W * W), -1, jnp.int32)
        flat_map = flat_map.at[jnp.arange(n)[:, None], jnp.where(active, idx, W * W)].set(
            slot_ids, mode="drop"
        )

        # Carry block state over from whichever link held the cell last step.
        q_old = d.qpos[lay.block_qpos]
        v_old = d.qvel[lay.block_dof]
        local = new_cell[:, :, None, :] - state.anchor[None, None, :, :]  # (n, S, n_old, 2)
        inside = jnp.all((local >= 0) & (local < W), axis=-1)
        lc = jnp.clip(local, 0, W - 1)
        old_slot = state.slot_of_cell[jnp.arange(n)[None, None, :], lc[..., 0], lc[..., 1]]
        hit = inside & (old_slot >= 0) & active[:, :, None]  # (n, S, n_old)
        src = jnp.clip(old_slot, 0, S - 1)
        j_old = jnp.broadcast_to(jnp.arange(n)[None, None, :], hit.shape)
        q_new = jnp.sum(jnp.where(hit, q_old[j_old, src], 0.0), axis=-1)
        v_new = jnp.sum(jnp.where(hit, v_old[j_old, src], 0.0), axis=-1)
        entered = active & ~jnp.any(hit, axis=-1)
        new_pts = self.cell_centre(new_cell)
        touched = jnp.take_along_axis(own_dist, idx, axis=1) < self.contact_reach
        # The very first update fills an empty pool under a robot that rests on it: not counted.
        entered_in_contact = jnp.sum(entered & touched) * jnp.any(state.active)

        block_pos = jnp.where(active[..., None], new_pts, new_pts.at[..., 2].set(PARK_HEIGHT))
        d = d.replace(
            qpos=set_rows(d.qpos, lay.block_qpos.ravel(), q_new),
            qvel=set_rows(d.qvel, lay.block_dof.ravel(), v_new),
        )
        state = PoolState(
            anchor=anchor,
            slot_of_cell=flat_map.reshape(n, W, W),
            cell=new_cell,
            active=active,
            overflow=jnp.maximum(state.overflow, overflow.astype(jnp.int32)),
            lost=jnp.maximum(state.lost, lost.astype(jnp.int32)),
            entered_in_contact=state.entered_in_contact + entered_in_contact.astype(jnp.int32),
            block_pos=block_pos,
        )
        return d, state

    def place(self, mx: mjx.Model, state: PoolState) -> mjx.Model:
        """The model with every block body at its slot's cell (or parked)."""
        bodies = self.layout.block_body.ravel()
        return mx.replace(body_pos=set_rows(mx.body_pos, bodies, state.block_pos))
