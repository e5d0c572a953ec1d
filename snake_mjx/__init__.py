"""snake_mjx: GPU-batched GA search of CPG gaits for a tactile snake robot (MuJoCo MJX).

Importing the package turns off XLA's CPU fusion emitters unless already set: with them on, MJX
kinematics of a 15-link chain compiles and runs exponentially slowly on CPU (DESIGN.md). The
flag touches only the CPU backend. It must be set before jax is first imported, so import
snake_mjx before jax (or export XLA_FLAGS yourself).
"""

import os as _os

_FLAG = "--xla_cpu_use_fusion_emitters=false"
if _FLAG not in _os.environ.get("XLA_FLAGS", ""):
    _os.environ["XLA_FLAGS"] = (_os.environ.get("XLA_FLAGS", "") + " " + _FLAG).strip()

__version__ = "0.1.0"
