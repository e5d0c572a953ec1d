"""Tactile sensors (Sec. 2.1.2): a CoP sensor on every link reads s_i = sqrt(Fy^2 + Fz^2).

F is the resultant contact force on link i expressed in the link's own frame (x along the body
axis, as in the paper's Figure 2), so a force along the axis reads zero. Everything runs on the
device from MJX's constraint forces; nothing leaves it.
"""

from __future__ import annotations

import jax
import jax.numpy as jnp
import numpy as np
from mujoco import mjx

from snake_mjx.physics.model import Layout


def contact_forces_world(m: mjx.Model, d: mjx.Data) -> jax.Array:
    """(ncon, 3) force that each contact applies to its second geom, in world coordinates.

    The contact frame's first row is the normal from geom1 to geom2, so a repulsive normal force
    pushes geom2 along +normal. Every robot-floor pair lists the floor geom first (MJX orders a
    pair by geom type: plane, sphere < capsule), so geom2 is always the robot's capsule.
    """
    contact = d._impl.contact
    addr = np.asarray(contact.efc_address)
    if addr.size == 0:
        return jnp.zeros((0, 3))
    efc_force = d._impl.efc_force
    if m.opt.cone == mjx.ConeType.PYRAMIDAL:
        # a condim-n pyramid has 2 (n - 1) rows, two per friction direction (sliding 1, 2,
        # then torsional and rolling); each row pushes along the normal, so the normal force is
        # their sum and the sliding forces are differences (mjx support._decode_pyramid).
        rows = 2 * (np.asarray(contact.dim) - 1)
        k = np.arange(rows.max())
        p = jnp.where(k[None] < rows[:, None], efc_force[addr[:, None] + np.minimum(k, rows[:, None] - 1)], 0.0)
        mu = contact.friction[:, :2]
        local = jnp.stack(
            [p.sum(-1), (p[:, 0] - p[:, 1]) * mu[:, 0], (p[:, 2] - p[:, 3]) * mu[:, 1]], -1
        )
    else:
        local = efc_force[addr[:, None] + np.arange(3)[None]]
    local = jnp.where((addr >= 0)[:, None], local, 0.0)
    return jnp.einsum("ci,cij->cj", local, contact.frame)


def link_contact_force(m: mjx.Model, d: mjx.Data, layout: Layout) -> jax.Array:
    """(n_links, 3) resultant contact force on each link, world frame."""
    link_of_geom = np.full(m.ngeom, layout.n_links, dtype=np.int32)  # n_links: not a link
    link_of_geom[layout.link_geom] = np.arange(layout.n_links)
    forces = contact_forces_world(m, d)
    if forces.shape[0] == 0:
        return jnp.zeros((layout.n_links, 3))
    link = jnp.asarray(link_of_geom)[d._impl.contact.geom[:, 1]]
    return jax.ops.segment_sum(forces, link, num_segments=layout.n_links + 1)[: layout.n_links]


def link_frame_force(m: mjx.Model, d: mjx.Data, layout: Layout) -> jax.Array:
    """(n_links, 3) resultant contact force on each link in that link's frame (Fx, Fy, Fz)."""
    rot = d.xmat[layout.link_body]  # (n, 3, 3), columns are the link axes in world
    return jnp.einsum("nji,nj->ni", rot, link_contact_force(m, d, layout))


def tactile(m: mjx.Model, d: mjx.Data, layout: Layout) -> jax.Array:
    """(n_links,) sensor outputs s_i = sqrt(Fy^2 + Fz^2) (Sec. 2.1.2), in newtons."""
    f = link_frame_force(m, d, layout)
    return jnp.sqrt(f[:, 1] ** 2 + f[:, 2] ** 2)
