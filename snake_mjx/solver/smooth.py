"""The smooth (constraint-free) part of the arrow step: `mjx.forward` up to the
constraint solve, as MJX 3.17.0 does it, except for how three things are computed (and the
constraint rows, which `snake_mjx.solver.arrow` builds in the arrow split). The values are MJX's to
float round-off (tests/test_newton.py, tests/test_treepass.py).

- The tree passes. MJX walks the body tree one depth level at a time in seven passes (the poses,
  subtree centres of mass, composite inertias, velocities, accelerations, forces, applied
  forces); `body_kinematics`, `com_pos`, `crb`, `com_vel`, `rne` and `xfrc_qfrc` take them from
  `snake_mjx.solver.treepass` (pointer jumping for the poses, 0/1 products for the sums).
- The applied forces: `mjx.fwd_acceleration` turns the bodies' applied forces (`xfrc_applied`)
  into generalised forces by building an (nv, 3) Jacobian pair per body, each behind its own tree
  scan (on the soft floor 570 bodies x 574 dofs), for a force that is zero outside tests;
  `xfrc_qfrc` sums it over the subtrees once.
- qacc_smooth = M^-1 qfrc_smooth: MJX factorises M through the tree (`factor_m`, in
  `fwd_position`) and back-substitutes (`solve_m`), each a sequence of passes over the robot's
  20 dof levels; M is block diagonal in the arrow split, so `arrow.solve_mass` does it with one
  dense 20 x 20 Cholesky, as the arrow Euler update does. MJX's qLD is never formed.

Why: a batched GPU step is bound by its count of small kernels, and a pass per tree level costs
a few kernels a level (docs/design.md, "Tree passes without a step per level", has the counts).

Used by the arrow step (`snake_mjx.solver.newton.step`, on both floors); MJX's own `mjx.step`
(dense Newton, CG, elliptic cones) is untouched.
"""

from __future__ import annotations

import jax
import jax.numpy as jnp
import mujoco
import numpy as np
from mujoco import mjx
from mujoco.mjx._src import math as mjx_math
from mujoco.mjx._src import passive as mjx_passive
from mujoco.mjx._src import scan as mjx_scan
from mujoco.mjx._src import smooth as mjx_smooth
from mujoco.mjx._src import support as mjx_support
from mujoco.mjx._src.types import DisableBit, JointType

from snake_mjx.solver.arrow import ArrowLayout, RowBlocks, constraint_rows, solve_mass
from snake_mjx.solver.treepass import TreePasses


def xfrc_qfrc(m: mjx.Model, d: mjx.Data, tree: TreePasses) -> jax.Array:
    """The generalised force of `xfrc_applied` (each body's world force at its centre of mass and
    torque), as `mjx._src.support.xfrc_accumulate`, in O(nbody + nv) instead of O(nbody * nv).

    Each body's force becomes a spatial force about its tree root's subtree centre of mass (MJX's
    frame for cdof: jacp = v + w x r), the forces are summed over each subtree (`tree`, as
    `rne` sums its body forces), and dof i takes cdof_i . (the sum over the subtree of its
    body)."""
    force, torque = d.xfrc_applied[:, :3], d.xfrc_applied[:, 3:]
    arm = d.xipos - d.subtree_com[np.asarray(m.body_rootid)]
    subtree = tree.subtree_sum(jnp.concatenate([torque + jnp.cross(arm, force), force], axis=1))
    return jax.vmap(jnp.dot)(d.cdof, subtree[np.asarray(m.dof_bodyid)])


def _local_frame(jnt_types, jnt_pos, jnt_axis, qpos, qpos0, pos, quat):
    """MJX's kinematics body function with the parent's frame the identity: the body's frame in
    its parent's (body_pos and body_quat, then its joints in order), its joints' anchors and
    axes in that frame, and its normalised qpos."""
    anchors, axes = [], []
    qpos_i = 0
    for i, jnt_type in enumerate(jnt_types):
        if jnt_type == JointType.FREE:
            anchor, axis = qpos[qpos_i: qpos_i + 3], jnp.array([0.0, 0.0, 1.0])
        else:
            anchor = mjx_math.rotate(jnt_pos[i], quat) + pos
            axis = mjx_math.rotate(jnt_axis[i], quat)
        anchors, axes = anchors + [anchor], axes + [axis]
        if jnt_type == JointType.FREE:
            pos = qpos[qpos_i: qpos_i + 3]
            quat = mjx_math.normalize(qpos[qpos_i + 3: qpos_i + 7])
            qpos = qpos.at[qpos_i + 3: qpos_i + 7].set(quat)
            qpos_i += 7
        elif jnt_type == JointType.BALL:
            qloc = mjx_math.normalize(qpos[qpos_i: qpos_i + 4])
            qpos = qpos.at[qpos_i: qpos_i + 4].set(qloc)
            quat = mjx_math.quat_mul(quat, qloc)
            pos = anchor - mjx_math.rotate(jnt_pos[i], quat)  # off-centre rotation
            qpos_i += 4
        elif jnt_type == JointType.HINGE:
            quat = mjx_math.quat_mul(quat, mjx_math.axis_angle_to_quat(jnt_axis[i], qpos[qpos_i] - qpos0[qpos_i]))
            pos = anchor - mjx_math.rotate(jnt_pos[i], quat)
            qpos_i += 1
        else:  # slide
            pos += axis * (qpos[qpos_i] - qpos0[qpos_i])
            qpos_i += 1
    anchor = jnp.stack(anchors) if anchors else jnp.empty((0, 3))
    axis = jnp.stack(axes) if axes else jnp.empty((0, 3))
    return qpos, anchor, axis, pos, quat


def body_kinematics(m: mjx.Model, d: mjx.Data, tree: TreePasses) -> mjx.Data:
    """`mjx.kinematics` (body, joint, geom and site poses from qpos) with the bodies' frames
    composed by `tree` (`TreePasses.compose`, log2 of the depth in rounds) instead of one tree
    level at a time: every body's frame in its parent's comes first, all at once (MJX's body
    function from an identity parent), then the world frames, then the joints' anchors and axes
    through their parents' world frames. A free joint's anchor is already in the world's (its
    body is a world child)."""
    if m.nmocap:
        raise ValueError("body_kinematics does not handle mocap bodies (use mjx.kinematics)")
    qpos, anchor, axis, pos, quat = mjx_scan.flat(m, _local_frame, "jjjqqbb", "qjjbb", m.jnt_type, m.jnt_pos,
                                                  m.jnt_axis, d.qpos, m.qpos0, m.body_pos, m.body_quat)
    xpos, xquat = tree.compose(pos, quat)
    parent = np.asarray(m.body_parentid)[np.asarray(m.jnt_bodyid)]
    xanchor = xpos[parent] + jax.vmap(mjx_math.rotate)(anchor, xquat[parent])
    xaxis = jax.vmap(mjx_math.rotate)(axis, xquat[parent])
    xmat = jax.vmap(mjx_math.quat_to_mat)(xquat)
    local_to_global = jax.vmap(mjx_support.local_to_global)
    xipos, ximat = local_to_global(xpos, xquat, m.body_ipos, m.body_iquat)
    d = d.replace(qpos=qpos, xanchor=xanchor, xaxis=xaxis, xpos=xpos, xquat=xquat, xmat=xmat,
                  xipos=xipos, ximat=ximat)
    if m.ngeom:
        geom_xpos, geom_xmat = local_to_global(xpos[m.geom_bodyid], xquat[m.geom_bodyid], m.geom_pos, m.geom_quat)
        d = d.replace(geom_xpos=geom_xpos, geom_xmat=geom_xmat)
    if m.nsite:
        site_xpos, site_xmat = local_to_global(xpos[m.site_bodyid], xquat[m.site_bodyid], m.site_pos, m.site_quat)
        d = d.replace(site_xpos=site_xpos, site_xmat=site_xmat)
    return d


def com_pos(m: mjx.Model, d: mjx.Data, tree: TreePasses) -> mjx.Data:
    """`mjx.com_pos` (subtree centres of mass, inertias and motion dofs about each tree's root
    subtree centre of mass) with the subtree sums of `tree` (`TreePasses.subtree_sum`)."""
    pos = tree.subtree_sum(d.xipos * m.body_mass[:, None])
    mass = tree.subtree_sum(m.body_mass)
    subtree_com = pos / jnp.maximum(mass, mujoco.mjMINVAL)[:, None]
    subtree_com = jnp.where((mass < mujoco.mjMINVAL)[:, None], d.xipos, subtree_com)
    d = d.replace(subtree_com=subtree_com)

    @jax.vmap
    def inert_com(inert, ximat, off, mass):  # MJX's: cinert is triu(inertia), mass * off, mass
        h = jnp.cross(off, -jnp.eye(3))
        inert = mjx_math.matmul_unroll((ximat * inert), ximat.T)
        inert += mjx_math.matmul_unroll(h, h.T) * mass
        inert = inert[([0, 1, 2, 0, 0, 1], [0, 1, 2, 1, 2, 2])]
        return jnp.concatenate([inert, off * mass, mass[None]])

    root_com = subtree_com[np.asarray(m.body_rootid)]
    cinert = inert_com(m.body_inertia, d.ximat, d.xipos - root_com, m.body_mass)
    d = d.tree_replace({"_impl.cinert": cinert})

    def cdof_fn(jnt_types, root_com, xmat, xanchor, xaxis):  # MJX's, joint by joint
        cdofs = []
        dof_com = lambda a, o: jnp.concatenate([a, jnp.cross(a, o)])  # noqa: E731
        for i, jnt_type in enumerate(jnt_types):
            offset = root_com - xanchor[i]
            if jnt_type == JointType.FREE:
                cdofs.append(jnp.eye(3, 6, 3))
                cdofs.append(jax.vmap(dof_com, in_axes=(0, None))(xmat.T, offset))
            elif jnt_type == JointType.BALL:
                cdofs.append(jax.vmap(dof_com, in_axes=(0, None))(xmat.T, offset))
            elif jnt_type == JointType.HINGE:
                cdofs.append(dof_com(xaxis[i], offset)[None])
            else:  # slide
                cdofs.append(jnp.concatenate((jnp.zeros((3,)), xaxis[i]))[None])
        return jnp.concatenate(cdofs) if cdofs else jnp.empty((0, 6))

    cdof = mjx_scan.flat(m, cdof_fn, "jbbjj", "v", m.jnt_type, root_com, d.xmat, d.xanchor, d.xaxis)
    return d.replace(cdof=cdof)


def crb(m: mjx.Model, d: mjx.Data, tree: TreePasses) -> mjx.Data:
    """`mjx.crb` (composite rigid body inertias, then M) with the subtree sums of `tree`."""
    crb_body = tree.subtree_sum(d._impl.cinert).at[0].set(0.0)
    crb_cdof = jax.vmap(mjx_math.inert_mul)(crb_body[np.asarray(m.dof_bodyid)], d.cdof)
    return d.tree_replace({"_impl.crb": crb_body,
                           "_impl.M": mjx_support.make_m(m, crb_cdof, d.cdof, m.dof_armature)})


def com_vel(m: mjx.Model, d: mjx.Data, tree: TreePasses) -> mjx.Data:
    """`mjx.com_vel` (body velocities cvel, cdof_dot) with the sums of `tree`: a body's velocity
    is the sum of cdof * qvel over the dofs that move it, and cdof_dot crosses the velocity
    before the dof (`TreePasses.dof_before`: MuJoCo's order, ball and free rotations together)."""
    motion = d.cdof * d.qvel[:, None]
    cdof_dot = jax.vmap(mjx_math.motion_cross)(tree.before_dof(motion), d.cdof)
    return d.replace(cvel=tree.body_sum(motion), cdof_dot=cdof_dot)


def rne(m: mjx.Model, d: mjx.Data, tree: TreePasses) -> mjx.Data:
    """`mjx.rne` without the inertial term (flg_acc False: qfrc_bias, the Coriolis, centrifugal
    and gravity forces) with the sums of `tree`: the bodies' accelerations down the tree and
    their forces up it."""
    gravity = jnp.zeros(6) if m.opt.disableflags & DisableBit.GRAVITY else jnp.concatenate(
        (jnp.zeros(3), -m.opt.gravity))
    cacc = gravity + tree.body_sum(d.cdof_dot * d.qvel[:, None])

    def body_force(cinert, cacc, cvel):
        return (mjx_math.inert_mul(cinert, cacc)
                + mjx_math.motion_cross_force(cvel, mjx_math.inert_mul(cinert, cvel)))

    cfrc = tree.subtree_sum(jax.vmap(body_force)(d._impl.cinert, cacc, d.cvel))
    return d.replace(qfrc_bias=jax.vmap(jnp.dot)(d.cdof, cfrc[np.asarray(m.dof_bodyid)]))


def fwd_velocity(m: mjx.Model, d: mjx.Data, tree: TreePasses) -> mjx.Data:
    """`mjx.fwd_velocity` with `com_vel` and `rne` of `tree`."""
    d = d.tree_replace({"_impl.actuator_velocity": d._impl.actuator_moment @ d.qvel,
                        "_impl.ten_velocity": d._impl.ten_J @ d.qvel})
    d = mjx_passive.passive(m, com_vel(m, d, tree))
    return mjx_smooth.tendon_bias(m, rne(m, d, tree))


def fwd_acceleration(m: mjx.Model, d: mjx.Data, arrow: ArrowLayout) -> mjx.Data:
    """`mjx.fwd_acceleration` (all non-constraint forces, then qacc_smooth = M^-1 qfrc_smooth)
    with the applied body forces accumulated by `xfrc_qfrc` and M^-1 in the arrow split
    (`arrow.solve_mass`)."""
    qfrc_smooth = d.qfrc_passive - d.qfrc_bias + d.qfrc_actuator + d.qfrc_applied + xfrc_qfrc(m, d, arrow.tree)
    return d.replace(qfrc_smooth=qfrc_smooth, qacc_smooth=solve_mass(m, d, arrow, qfrc_smooth))


def kinematics(m: mjx.Model, d: mjx.Data, tree: TreePasses) -> mjx.Data:
    """`mjx.fwd_position`'s stages before collision, in its order (body poses, inertias and M),
    with `com_pos` and `crb` of `tree`, and without `mjx.factor_m`: the arrow step solves with M
    in the arrow split (`arrow.solve_mass`), so MJX's factorisation of M (qLD) is never read."""
    d = com_pos(m, body_kinematics(m, d, tree), tree)
    d = crb(m, mjx.tendon(m, mjx.camlight(m, d)), tree)
    return mjx.tendon_armature(m, d)


def fwd_position(m: mjx.Model, d: mjx.Data, arrow: ArrowLayout) -> tuple[mjx.Data, RowBlocks]:
    """`mjx.fwd_position` (kinematics, inertia, collision, constraint rows, transmission) with the
    tree's sums (`kinematics`) and the constraint rows in the arrow split (`arrow.constraint_rows`)."""
    d, rows = constraint_rows(m, mjx.collision(m, kinematics(m, d, arrow.tree)), arrow)
    return mjx.transmission(m, d), rows


def smooth_dynamics(m: mjx.Model, d: mjx.Data, arrow: ArrowLayout) -> tuple[mjx.Data, RowBlocks]:
    """`mjx.forward` up to the constraint solve: positions, contacts and constraint rows (in the
    arrow split), velocities, actuation, and the unconstrained acceleration (with their sensors)."""
    d, rows = fwd_position(m, d, arrow)
    d = mjx.sensor_pos(m, d)
    d = fwd_velocity(m, d, arrow.tree)
    d = mjx.sensor_vel(m, d)
    d = mjx.fwd_actuation(m, d)
    return fwd_acceleration(m, d, arrow), rows
