"""snake_mjx: GPU-batched GA search of CPG gaits for a tactile snake robot (MuJoCo MJX).

Importing the package turns off XLA's CPU fusion emitters unless already set: with them on, MJX
kinematics of a 15-link chain compiles and runs exponentially slowly on CPU (DESIGN.md, measured
with jaxlib 0.9.2 and 0.10.2). The flag touches only the CPU backend, and it must be set before
jax is first imported, so import snake_mjx before jax (or export XLA_FLAGS yourself). jaxlib
0.11 no longer knows the flag and aborts on it (seen on the GPU machine, jaxlib 0.11.2), so it is
set only for older jaxlib.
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

__version__ = "0.1.0"
