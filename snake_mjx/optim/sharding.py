"""The batch axis over every device: `shard_map` with padding, and multi-host start-up.

`over_devices(fn)` wraps a batched function `fn(*args) -> outputs` (every leaf with the batch
as its leading axis) so that each device runs `fn` on its slice: the batch is padded to a
multiple of the device count with copies of its first member and the padding is dropped from the
outputs, so results do not depend on the device count. One device: `fn` itself.

Multi-host: `initialize()` calls `jax.distributed.initialize()` when the usual variables are set
(JAX_COORDINATOR_ADDRESS with JAX_NUM_PROCESSES and JAX_PROCESS_ID, or a cluster that JAX detects
such as SLURM), before any other JAX call; `jax.devices()` then lists every host's devices, and
each host simulates its shard. See docs/scaling.md.
"""

from __future__ import annotations

import os

import jax
import jax.numpy as jnp
import numpy as np
from jax.sharding import Mesh, PartitionSpec

AXIS = "batch"
_CLUSTER_VARS = ("JAX_COORDINATOR_ADDRESS", "SLURM_JOB_ID", "OMPI_COMM_WORLD_SIZE")


def initialize() -> bool:
    """Start multi-host JAX when the environment describes a cluster; True if it did."""
    if not any(v in os.environ for v in _CLUSTER_VARS):
        return False
    if int(os.environ.get("JAX_NUM_PROCESSES", os.environ.get("SLURM_NTASKS", "2"))) < 2:
        return False
    jax.distributed.initialize()
    return True


def mesh() -> Mesh:
    return Mesh(np.array(jax.devices()), (AXIS,))


def over_devices(fn, n_devices: int | None = None):
    """`fn` with its leading (batch) axis split over the devices (see the module docstring)."""
    n = jax.device_count() if n_devices is None else n_devices
    if n == 1:
        return fn
    spec = PartitionSpec(AXIS)
    # check_vma=False: MJX's solver has lax.cond branches that mix per-device and replicated
    # values, which shard_map's varying-axis type check rejects; every output here is per-device.
    sharded = jax.shard_map(fn, mesh=mesh(), in_specs=spec, out_specs=spec, check_vma=False)

    def wrapped(*args):
        size = jax.tree.leaves(args)[0].shape[0]
        pad = -size % n
        if pad:
            args = jax.tree.map(lambda x: jnp.concatenate([x, jnp.repeat(x[:1], pad, 0)]), args)
        out = sharded(*args)
        return jax.tree.map(lambda x: x[:size], out)

    return wrapped


def replicate(tree):
    """`tree` committed to every device (one device: to it), so that jit sees the same placement
    for a fresh state and for its successors (no second compile) and shard_map can use it."""
    if jax.device_count() == 1:
        return jax.device_put(tree, jax.devices()[0])
    return jax.device_put(tree, jax.sharding.NamedSharding(mesh(), PartitionSpec()))
