"""The objective of Sec. 4.1.2: f = A / V + B * P (Eq. 4), with V = |d| / T (Eq. 5),
P = W / T (Eq. 6), W = sum_i int |E_v I_i| dt (Eq. 7) and I_i = lambda tau_i (Eq. 8)."""

from __future__ import annotations

from typing import NamedTuple

import jax
import jax.numpy as jnp

from snake_mjx.config import ObjectiveConfig


class Score(NamedTuple):
    displacement: jax.Array  # |d|, m: horizontal travel of the centre of mass from 0 to T
    V: jax.Array  # m/s, Eq. 5
    W: jax.Array  # J, Eq. 7
    P: jax.Array  # W, Eq. 6
    f: jax.Array  # Eq. 4 (inf for a diverged simulation)
    # bool: scored as lost (f = inf): non-finite numbers (`nonfinite`), or contacts lost at the
    # cap or the block slots (`contact_overflow`) under sim.cap_overflow or floor.slots_overflow
    # = "diverged", the defaults
    diverged: jax.Array
    com_start: jax.Array  # (3,) centre of mass at t = 0 (after settling)
    com_end: jax.Array  # (3,) centre of mass at t = T
    # bool: the contact cap or the block slots may have dropped a contact with force
    # (`Simulator.contact_overflow`)
    contact_overflow: jax.Array
    nonfinite: jax.Array  # bool: the simulation produced non-finite numbers


def power(torque: jax.Array, cfg: ObjectiveConfig) -> jax.Array:
    """Instantaneous electrical power sum_i |E_v * lambda * tau_i| (Eqs. 7-8), watts."""
    return jnp.sum(jnp.abs(cfg.supply_voltage * cfg.current_per_torque * torque), axis=-1)


def score(com_start: jax.Array, com_end: jax.Array, work: jax.Array, nonfinite: jax.Array,
          cfg: ObjectiveConfig, contact_overflow: jax.Array = False) -> Score:
    """Eqs. 4-6 from the centre of mass at 0 and T and the work W; f = inf when diverged: when
    the simulation went non-finite (`nonfinite`, or non-finite travel or work), or when the
    contact cap or the block slots overflowed (`Simulator.contact_overflow`, which reports one
    only under sim.cap_overflow or floor.slots_overflow = "diverged").

    |d| is the horizontal travel (the paper's Figure 9 measures it on the floor plane), so the
    robot's sinkage into a soft floor does not count as movement.
    """
    T = cfg.duration
    displacement = jnp.linalg.norm((com_end - com_start)[:2])
    nonfinite = nonfinite | ~jnp.isfinite(displacement) | ~jnp.isfinite(work)
    contact_overflow = jnp.asarray(contact_overflow, bool)
    diverged = nonfinite | contact_overflow
    displacement = jnp.where(diverged, 0.0, displacement)
    work = jnp.where(diverged, jnp.inf, work)
    V = displacement / T
    P = work / T
    f = cfg.A / V + cfg.B * P
    return Score(displacement, V, work, P, jnp.where(diverged, jnp.inf, f), diverged, com_start, com_end,
                 contact_overflow, nonfinite)
