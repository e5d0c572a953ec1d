"""The smooth (constraint-free) part of the soft floor's step: `mjx.forward` up to the
constraint solve, as MJX 3.17.0 does it, except for two terms (and the constraint rows, which
`snake_mjx.arrow` builds in the arrow split).

Why, the applied forces: `mjx.fwd_acceleration` turns the bodies' applied forces (`xfrc_applied`)
into generalised forces by building an (nv, 3) Jacobian pair per body, each behind its own tree
scan, and summing them: on the soft floor, 570 bodies x 574 dofs, 6.2 ms of a CPU step that the
arrow solve had cut to ~43 ms (batch 4, cap 256), for a force that is zero outside tests.
`xfrc_qfrc` gives the same generalised force in one pass up the tree (docs/benchmarks.md,
session 11).

Why, qacc_smooth = M^-1 qfrc_smooth: MJX factorises M through the tree (`factor_m`, in
`fwd_position`) and back-substitutes (`solve_m`), each a sequence of passes over the tree's 20
dof levels, a few small kernels a level (on the CPU 167 and 189 thunks alone, batch 4); M is block
diagonal in the arrow split, so `arrow.solve_mass` does it with one dense 34 x 34 Cholesky, as the
arrow Euler update already did (session 21). MJX's qLD is then never formed.

Used by the arrow step (`snake_mjx.newton.step`); MJX's own `mjx.step` (hard floor, dense Newton,
CG) is untouched.
"""
from __future__ import annotations

import jax
import jax.numpy as jnp
import numpy as np
from mujoco import mjx
from mujoco.mjx._src import scan as mjx_scan

from snake_mjx.arrow import ArrowLayout, RowBlocks, constraint_rows, solve_mass


def xfrc_qfrc(m: mjx.Model, d: mjx.Data) -> jax.Array:
    """The generalised force of `xfrc_applied` (each body's world force at its centre of mass and
    torque), as `mjx._src.support.xfrc_accumulate`, in O(nbody + nv) instead of O(nbody * nv).

    Each body's force becomes a spatial force about its tree root's subtree centre of mass (MJX's
    frame for cdof: jacp = v + w x r), the forces are summed up the tree once (as
    `mjx._src.smooth.rne` sums its body forces), and dof i takes cdof_i . (the sum over the
    subtree of its body)."""
    force, torque = d.xfrc_applied[:, :3], d.xfrc_applied[:, 3:]
    arm = d.xipos - d.subtree_com[np.asarray(m.body_rootid)]
    spatial = jnp.concatenate([torque + jnp.cross(arm, force), force], axis=1)
    subtree = mjx_scan.body_tree(m, lambda child, f: f if child is None else f + child, "b", "b",
                                 spatial, reverse=True)
    return jax.vmap(jnp.dot)(d.cdof, subtree[np.asarray(m.dof_bodyid)])


def fwd_acceleration(m: mjx.Model, d: mjx.Data, arrow: ArrowLayout) -> mjx.Data:
    """`mjx.fwd_acceleration` (all non-constraint forces, then qacc_smooth = M^-1 qfrc_smooth)
    with the applied body forces accumulated by `xfrc_qfrc` and M^-1 in the arrow split
    (`arrow.solve_mass`)."""
    qfrc_smooth = d.qfrc_passive - d.qfrc_bias + d.qfrc_actuator + d.qfrc_applied + xfrc_qfrc(m, d)
    return d.replace(qfrc_smooth=qfrc_smooth, qacc_smooth=solve_mass(m, d, arrow, qfrc_smooth))


# `mjx.fwd_position`'s stages before collision, in its order (kinematics, inertia), but for
# `mjx.factor_m`: the arrow step solves with M in the arrow split (`arrow.solve_mass`), so MJX's
# factorisation of M through the tree (qLD) is never read; `bench --profile` times them as one stage
KINEMATICS = (mjx.kinematics, mjx.com_pos, mjx.camlight, mjx.tendon, mjx.crb, mjx.tendon_armature)


def fwd_position(m: mjx.Model, d: mjx.Data, arrow: ArrowLayout) -> tuple[mjx.Data, RowBlocks]:
    """`mjx.fwd_position` (kinematics, inertia, collision, constraint rows, transmission) with the
    constraint rows in the arrow split (`arrow.constraint_rows`)."""
    for fn in KINEMATICS + (mjx.collision,):
        d = fn(m, d)
    d, rows = constraint_rows(m, d, arrow)
    return mjx.transmission(m, d), rows


def smooth_dynamics(m: mjx.Model, d: mjx.Data, arrow: ArrowLayout) -> tuple[mjx.Data, RowBlocks]:
    """`mjx.forward` up to the constraint solve: positions, contacts and constraint rows (in the
    arrow split), velocities, actuation, and the unconstrained acceleration (with their sensors)."""
    d, rows = fwd_position(m, d, arrow)
    d = mjx.sensor_pos(m, d)
    d = mjx.fwd_velocity(m, d)
    d = mjx.sensor_vel(m, d)
    d = mjx.fwd_actuation(m, d)
    return fwd_acceleration(m, d, arrow), rows
