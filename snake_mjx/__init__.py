"""snake_mjx: GPU-batched GA search of CPG gaits for a tactile snake robot (MuJoCo MJX).

Importing the package turns off XLA's CPU fusion emitters unless already set: with them on, MJX
kinematics of a 15-link chain compiles and runs exponentially slowly on CPU (jaxlib 0.9.2 and
0.10.2; docs/design.md, "Program-level choices"). The flag touches only the CPU backend, and it
must be set before jax is first imported, so import snake_mjx before jax (or export XLA_FLAGS
yourself). jaxlib 0.11 no longer knows the flag and aborts on it (jaxlib 0.11.2), so it is set
only for older jaxlib.

It also makes float32 matrix products full float32 (`jax_default_matmul_precision = "highest"`)
unless JAX_DEFAULT_MATMUL_PRECISION is set: JAX's default on NVIDIA GPUs since Ampere is
TensorFloat-32 (10-bit mantissa) inside MJX's dense mass-matrix and constraint algebra
(MuJoCo Playground sets the same; google-deepmind/mujoco_playground#86). CPU is float32 either
way. Under TensorFloat-32 the hard floor's rollouts diverged on an H100 (docs/design.md,
"Timestep, solver, precision").
"""

import os as _os
from importlib import metadata as _metadata

_FLAG = "--xla_cpu_use_fusion_emitters=false"


def _jaxlib_accepts_flag() -> bool:
    try:
        major, minor = (int(x) for x in _metadata.version("jaxlib").split(".")[:2])
    except (_metadata.PackageNotFoundError, ValueError):
        return False
    return (major, minor) < (0, 11)


if _jaxlib_accepts_flag() and _FLAG not in _os.environ.get("XLA_FLAGS", ""):
    _os.environ["XLA_FLAGS"] = (_os.environ.get("XLA_FLAGS", "") + " " + _FLAG).strip()

_PRECISION = "JAX_DEFAULT_MATMUL_PRECISION"
if _PRECISION not in _os.environ:
    _os.environ[_PRECISION] = "highest"  # read by jax when it is first imported
    import sys as _sys

    if "jax" in _sys.modules:  # imported before us: set it the other way
        _sys.modules["jax"].config.update("jax_default_matmul_precision", "highest")

__version__ = "0.3.0"
