"""The soft floor's block pool (`floor.Pool`) as host code, for the same model in plain MuJoCo.

The same rules, step for step, in float64 numpy on a `mujoco.MjModel`/`MjData` of
`model.build_model` (each link a window of world cells, a cell owned by the link whose axis is
nearest its resting sphere, the nearest in-reach owned cells in that link's slots, a block's
slide state carried with its cell, an entering cell at rest, slots without a cell parked): the
near-robot floor a CPU user of this model would step, one MuJoCo process per core, instead of a
full static field of blocks. `update(m, d)` runs before each `mj_step`, as `Simulator.step`
runs `Pool.update` and `Pool.place` before its physics step. It also gives the tactile signal
from `mj_rnePostConstraint`'s contact wrenches, without a loop over contacts.
"""

from __future__ import annotations

import mujoco
import numpy as np

from snake_mjx.config import FloorConfig, RobotConfig
from snake_mjx.physics.model import PARK_HEIGHT, Layout


def host_pool_for(layout: Layout, floor: FloorConfig, robot: RobotConfig) -> HostPool | None:
    """The floor's host pool: the near-robot block pool on the soft floor, None on the hard one."""
    return HostPool(layout, floor, robot) if floor.kind == "soft" else None


class HostPool:
    """`floor.Pool` on the host: `update(m, d)` moves the slots' blocks for the pose in `d`."""

    def __init__(self, layout: Layout, floor: FloorConfig, robot: RobotConfig):
        if layout.floor_kind != "soft":
            raise ValueError("the block pool exists only on the soft floor")
        self.layout = layout
        self.window, self.slots, self.pitch = floor.window, floor.slots_per_link, floor.cell_size
        self.rest_z = layout.block_rest_z
        self.contact_reach = robot.radius + floor.sphere_radius
        self.reach = self.contact_reach + floor.capture_margin
        w = np.arange(self.window)
        self.offsets = np.stack(np.meshgrid(w, w, indexing="ij"), -1).reshape(-1, 2)
        n, S = layout.n_links, self.slots
        self.cell = np.zeros((n, S, 2), np.int64)  # world cell of each slot
        self.active = np.zeros((n, S), bool)  # slot holds a cell
        self.overflow = 0  # most in-reach cells without a slot, over all steps (tests: 0)
        self.lost = 0  # most cells touching a link at rest without a slot, over all steps (tests: 0)
        self.entered_in_contact = 0  # cells that entered already touched, summed (tests: 0)
        self._qpos = layout.block_qpos.ravel()
        self._dof = layout.block_dof.ravel()
        self._body = layout.block_body.ravel()

    def start(self, m: mujoco.MjModel, d: mujoco.MjData) -> None:
        """Fill the empty pool under the robot of `d` and make `d` consistent with it, as
        `Simulator.init` does (kinematics, the first update, a forward pass)."""
        mujoco.mj_kinematics(m, d)
        self.update(m, d)
        mujoco.mj_forward(m, d)

    def segments(self, d: mujoco.MjData) -> tuple[np.ndarray, np.ndarray]:
        lay = self.layout
        pos = d.xpos[lay.link_body]
        axis = d.xmat[lay.link_body].reshape(-1, 3, 3)[:, :, 0]
        return pos + axis * lay.link_half_length[:, :1], pos + axis * lay.link_half_length[:, 1:]

    def update(self, m: mujoco.MjModel, d: mujoco.MjData) -> None:
        lay, W, S = self.layout, self.window, self.slots
        n = lay.n_links
        front, back = self.segments(d)
        centre = 0.5 * (front + back)
        anchor = np.round(centre[:, :2] / self.pitch).astype(np.int64) - W // 2
        cells = anchor[:, None, :] + self.offsets[None]  # (n, W*W, 2)
        pts = np.concatenate([cells * self.pitch, np.full(cells.shape[:-1] + (1,), self.rest_z)], -1)
        # squared distance of every candidate cell to every link's axis segment, (n, W*W, n),
        # through products (the segment a + t (b - a), t clipped to [0, 1])
        flat = pts.reshape(-1, 3)
        ab = back - front
        pa = flat @ ab.T - np.sum(front * ab, -1)  # (p - a) . ab
        ab2 = np.maximum(np.sum(ab * ab, -1), 1e-12)
        t = np.clip(pa / ab2, 0.0, 1.0)
        pa2 = np.sum(flat * flat, -1)[:, None] - 2.0 * flat @ front.T + np.sum(front * front, -1)
        dist2 = np.maximum(pa2 - 2.0 * t * pa + t * t * ab2, 0.0).reshape(n, W * W, n)
        owner = np.argmin(dist2, axis=-1)
        own_dist = np.sqrt(dist2[np.arange(n)[:, None], np.arange(W * W)[None], np.arange(n)[:, None]])
        in_reach = (owner == np.arange(n)[:, None]) & (own_dist < self.reach)
        score = np.where(in_reach, own_dist, np.inf)
        idx = np.argsort(score, axis=1, kind="stable")[:, :S]  # nearest first, ties by index
        active = np.isfinite(np.take_along_axis(score, idx, 1))
        self.overflow = max(self.overflow, int(np.maximum(in_reach.sum(1) - S, 0).max()))
        touching = in_reach & (own_dist < self.contact_reach)  # left out only past S (nearest first)
        self.lost = max(self.lost, int(np.maximum(touching.sum(1) - S, 0).max()))
        new_cell = np.take_along_axis(cells, idx[..., None], axis=1)  # (n, S, 2)

        # Carry block state with its world cell: each cell is in at most one slot (ownership is
        # unique), so last step's cells, as sorted integer keys, find a cell's old slot.
        q_old = d.qpos[self._qpos]
        v_old = d.qvel[self._dof]
        keys = self._key(new_cell).ravel()
        q_new, v_new = np.zeros(n * S), np.zeros(n * S)
        hit = np.zeros(n * S, bool)
        if self.active.any():
            old_keys = self._key(self.cell).ravel()[self.active.ravel()]
            old_flat = np.flatnonzero(self.active.ravel())
            order = np.argsort(old_keys)
            pos = np.clip(np.searchsorted(old_keys[order], keys), 0, order.size - 1)
            hit = (old_keys[order][pos] == keys) & active.ravel()
            src = old_flat[order[pos]]
            q_new = np.where(hit, q_old[src], 0.0)
            v_new = np.where(hit, v_old[src], 0.0)
            entered = active.ravel() & ~hit
            touched = np.take_along_axis(own_dist, idx, 1).ravel() < self.contact_reach
            self.entered_in_contact += int(np.sum(entered & touched))

        block_pos = np.concatenate([new_cell * self.pitch, np.full(new_cell.shape[:-1] + (1,), self.rest_z)], -1)
        block_pos[~active, 2] = PARK_HEIGHT
        m.body_pos[self._body] = block_pos.reshape(-1, 3)
        d.qpos[self._qpos] = q_new
        d.qvel[self._dof] = v_new
        self.cell, self.active = new_cell, active

    @staticmethod
    def _key(cell: np.ndarray) -> np.ndarray:
        """One integer per world cell (cells within +-2^20 of the origin: 21 km at 2 cm)."""
        return (cell[..., 0] + (1 << 20)) * (1 << 21) + (cell[..., 1] + (1 << 20))


def tactile_host(m: mujoco.MjModel, d: mujoco.MjData, layout: Layout) -> np.ndarray:
    """(n_links,) s_i = sqrt(Fy^2 + Fz^2) of each link's resultant contact force in its own frame
    (Sec. 2.1.2), from the contact wrenches `mj_rnePostConstraint` leaves in `cfrc_ext` (the
    links touch only the floor, so their external force is their contact force)."""
    mujoco.mj_rnePostConstraint(m, d)
    force = d.cfrc_ext[layout.link_body, 3:]
    rot = d.xmat[layout.link_body].reshape(-1, 3, 3)
    local = np.einsum("nji,nj->ni", rot, force)
    return np.hypot(local[:, 1], local[:, 2])
