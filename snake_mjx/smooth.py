"""The smooth (constraint-free) part of the soft floor's step: `mjx.forward` up to the
constraint solve, as MJX 3.17.0 does it, except for one term (and the constraint rows, which
`snake_mjx.arrow` builds in the arrow split).

Why: `mjx.fwd_acceleration` turns the bodies' applied forces (`xfrc_applied`) into generalised
forces by building an (nv, 3) Jacobian pair per body, each behind its own tree scan, and summing
them: on the soft floor, 570 bodies x 574 dofs, 6.2 ms of a CPU step that the arrow solve had
cut to ~43 ms (batch 4, cap 256), for a force that is zero outside tests. `xfrc_qfrc` gives the
same generalised force in one pass up the tree (docs/benchmarks.md, session 11). Used by the arrow
step (`snake_mjx.newton.step`); MJX's own `mjx.step` (hard floor, dense Newton, CG) is untouched.
"""

from __future__ import annotations

import jax
import jax.numpy as jnp
import numpy as np
from mujoco import mjx
from mujoco.mjx._src import scan as mjx_scan
from mujoco.mjx._src import smooth as mjx_smooth

from snake_mjx.arrow import ArrowLayout, RowBlocks, constraint_rows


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


def fwd_acceleration(m: mjx.Model, d: mjx.Data) -> mjx.Data:
    """`mjx.fwd_acceleration` (all non-constraint forces, then qacc_smooth = M^-1 qfrc_smooth)
    with the applied body forces accumulated by `xfrc_qfrc`."""
    qfrc_smooth = d.qfrc_passive - d.qfrc_bias + d.qfrc_actuator + d.qfrc_applied + xfrc_qfrc(m, d)
    return d.replace(qfrc_smooth=qfrc_smooth, qacc_smooth=mjx_smooth.solve_m(m, d, qfrc_smooth))


# `mjx.fwd_position`'s stages before collision, in its order (kinematics, inertia, factor M);
# `bench --profile` times them as one stage
KINEMATICS = (mjx.kinematics, mjx.com_pos, mjx.camlight, mjx.tendon, mjx.crb, mjx.tendon_armature,
              mjx.factor_m)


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
    return fwd_acceleration(m, d), rows
