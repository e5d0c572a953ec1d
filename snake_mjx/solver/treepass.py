"""The kinematic tree's passes in a few dense steps, where MJX walks the tree one depth level
at a time.

Why: MJX's `scan.body_tree` runs a pass as one small step per depth level of the body tree (a
gather from the parents or children, the body function, a scatter, per level and joint-type
group). On the soft floor the robot is a chain 15 bodies deep, and the step makes seven such
passes. Six are plain sums: the subtree masses and centres of mass (`com_pos`), the composite
inertias (`crb`), the bodies' velocities (`com_vel`), accelerations and forces (`rne`), and the
applied forces (`smooth.xfrc_qfrc`). In MJX's frame (every spatial quantity about its tree's
root subtree centre of mass) they need no transform between levels, so each is a product with a
constant 0/1 matrix. The seventh, the bodies' poses (`kinematics`), composes frames: each body's
frame in its parent's is computed for all bodies at once, then composed by pointer jumping,
ceil(log2(depth)) rounds (4 for 15) of one gather and one composition (`TreePasses.compose`).

The bodies split in two. A leaf is a world child without children and with at most one dof
(the floor's 540 blocks and the robot's 14 servo references): its subtree is itself and its
only ancestor is the world. The rest (the world and the robot's links, 16 bodies) is the tree,
whose sums are (nt x nt) and (nt x ndt) products; with leaves alone the products are empty.
What this saves a step is in docs/design.md ("Tree passes without a step per level").
"""
from __future__ import annotations

from typing import NamedTuple

import jax
import jax.numpy as jnp
import mujoco
import numpy as np
from mujoco.mjx._src import math as mjx_math

from snake_mjx.solver.static_rows import place, set_rows


class TreePasses(NamedTuple):
    """Static index arrays and 0/1 matrices (numpy) for the tree's passes (module doc)."""

    tree_body: np.ndarray  # (nt,) the bodies that are not leaves, the world (0) first
    leaf_body: np.ndarray  # (nl,) world children without children and with at most one dof
    leaf_dof: np.ndarray  # (nl,) each leaf's dof, -1 for none
    subtree: np.ndarray  # (nt, nt): tree_body[j] is in the subtree of tree_body[i] (itself too)
    tree_dof: np.ndarray  # (ndt,) the dofs of the tree's bodies
    body_dof: np.ndarray  # (nt, ndt): tree dof j moves tree body i (a dof of it or of an ancestor)
    dof_before: np.ndarray  # (ndt, ndt): tree dof j is in the velocity that dof i's cdof_dot crosses
    jumps: np.ndarray  # (rounds, nt): the tree position of body i's 2^k-th ancestor (at most the world)

    def compose(self, local_pos: jax.Array, local_quat: jax.Array) -> tuple[jax.Array, jax.Array]:
        """(nbody, 3), (nbody, 4) frames of the bodies in their parents' frames -> in the world's
        (MJX's forward `body_tree` of `parent frame . local frame`), by pointer jumping: after
        round k a tree body holds its frame in its 2^(k+1)-th ancestor's, so ceil(log2(depth))
        rounds of one gather and one composition each, where MJX takes one step per level. A
        leaf's frame is its local one (its parent is the world). The world's local frame must
        be the identity (MJX's body_pos and body_quat of body 0 are)."""
        pos, quat = local_pos[self.tree_body], local_quat[self.tree_body]
        for up in self.jumps:
            pos = pos[up] + jax.vmap(mjx_math.rotate)(pos, quat[up])
            quat = jax.vmap(mjx_math.quat_mul)(quat[up], quat)
        return set_rows(local_pos, self.tree_body, pos), set_rows(local_quat, self.tree_body, quat)

    def subtree_sum(self, x: jax.Array) -> jax.Array:
        """(nbody, ...) -> the sum of x over each body's subtree (MJX's reverse `body_tree` of
        `carry + x`): a leaf's is its own, the world's that of every body."""
        flat = x.reshape(x.shape[0], -1)
        tree = jnp.asarray(self.subtree, x.dtype) @ flat[self.tree_body]
        tree = tree.at[0].add(flat[self.leaf_body].sum(0))
        return place(flat.shape[0], (self.tree_body, tree), (self.leaf_body, flat[self.leaf_body])).reshape(x.shape)

    def body_sum(self, per_dof: jax.Array) -> jax.Array:
        """(nv, 6) -> (nbody, 6): for each body the sum over the dofs that move it (MJX's forward
        `body_tree` of `parent + sum over the body's dofs`, from zero at the world)."""
        tree = jnp.asarray(self.body_dof, per_dof.dtype) @ per_dof[self.tree_dof]
        has_dof = self.leaf_dof >= 0
        leaf = jnp.where(has_dof[:, None], per_dof[np.maximum(self.leaf_dof, 0)], 0.0)
        return place(self.tree_body.size + self.leaf_body.size, (self.tree_body, tree), (self.leaf_body, leaf))

    def before_dof(self, per_dof: jax.Array) -> jax.Array:
        """(nv, 6) -> (nv, 6): for each dof the sum over the dofs before it (`dof_before`; zero
        for a leaf's one dof)."""
        tree = jnp.asarray(self.dof_before, per_dof.dtype) @ per_dof[self.tree_dof]
        return place(per_dof.shape[0], (self.tree_dof, tree))


def tree_passes(mj_model: mujoco.MjModel) -> TreePasses:
    """The split of `mj_model`'s bodies into leaves and tree, and the tree's sum matrices.

    `dof_before` is MuJoCo's `mj_comVel` order: a dof's cdof_dot crosses the body's velocity
    summed over the dofs before it along the tree, except that the three rotational dofs of a
    ball or free joint all cross the velocity before the first of them."""
    m = mj_model
    parent = np.asarray(m.body_parentid)
    n_children = np.bincount(parent[1:], minlength=m.nbody)
    leaf = (np.arange(m.nbody) > 0) & (parent == 0) & (n_children == 0) & (m.body_dofnum <= 1)
    leaf_body, tree_body = np.flatnonzero(leaf), np.flatnonzero(~leaf)
    pos = np.full(m.nbody, -1)
    pos[tree_body] = np.arange(tree_body.size)
    subtree = np.zeros((tree_body.size, tree_body.size))
    for j, b in enumerate(tree_body):  # b and its ancestors contain b
        while True:
            subtree[pos[b], j] = 1.0
            if b == 0:
                break
            b = parent[b]
    dof_body = np.asarray(m.dof_bodyid)
    tree_dof = np.flatnonzero(~leaf[dof_body])
    dpos = np.full(m.nv, -1)
    dpos[tree_dof] = np.arange(tree_dof.size)
    body_dof = subtree.T[:, pos[dof_body[tree_dof]]]  # dof j moves body i: i in the subtree of j's body
    # a dof's ancestors along the dof tree, the rotational siblings of a ball (free) joint left out
    rotational_first = np.full(m.nv, -1)
    free, ball = int(mujoco.mjtJoint.mjJNT_FREE), int(mujoco.mjtJoint.mjJNT_BALL)
    for adr, kind in zip(m.jnt_dofadr, m.jnt_type):
        if kind in (free, ball):
            first = adr + 3 if kind == free else adr
            rotational_first[first:first + 3] = first
    dof_before = np.zeros((tree_dof.size, tree_dof.size))
    for i, dof in enumerate(tree_dof):
        j = m.dof_parentid[dof] if rotational_first[dof] < 0 else m.dof_parentid[rotational_first[dof]]
        while j >= 0:
            dof_before[i, dpos[j]] = 1.0
            j = m.dof_parentid[j]
    leaf_dof = np.where(m.body_dofnum[leaf_body] > 0, m.body_dofadr[leaf_body], -1)
    up = pos[parent[tree_body]]  # the parent's tree position (the world's own: 0)
    up[0] = 0
    depth = np.zeros(tree_body.size, int)
    for i in range(1, tree_body.size):  # tree_body is in body order: a parent comes first
        depth[i] = depth[up[i]] + 1
    jumps = []  # a depth-1 body's frame is in the world's already: ceil(log2(depth)) rounds
    while (1 << len(jumps)) < depth.max():
        jumps.append(up)
        up = up[up]
    return TreePasses(tree_body, leaf_body, leaf_dof, subtree, tree_dof, body_dof, dof_before,
                      np.array(jumps, np.int64).reshape(-1, tree_body.size))
