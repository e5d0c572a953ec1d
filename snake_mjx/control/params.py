"""CPG parameter sets (Eq. 3) as JSON files keyed by the paper's names (Table 1)."""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np

from snake_mjx.control.cpg import INTERNAL_NAMES, PARAM_NAMES, has_internal


# What a search's best.json holds beside the parameters (search.best_record): such a file can be
# passed wherever a parameter file is asked for, as it is.
RECORD_KEYS = frozenset({"f", "V", "P", "generation", "seed", "floor"})


class ParamsError(ValueError):
    """A parameter file that cannot be used as it is."""


def params_from_dict(d: dict) -> np.ndarray:
    """(10,) float32 vector in Eq. 3 order, or (15,) when the 5 internal parameters
    (cpg.INTERNAL_NAMES) are there too. Keys starting with '_' are comments, and the record keys
    of a search's best.json (`RECORD_KEYS`) are ignored when all ten parameters are there."""
    keys = {k for k in d if not k.startswith("_")}
    if set(PARAM_NAMES) <= keys:
        keys -= RECORD_KEYS
    internal = [k for k in INTERNAL_NAMES if k in keys]
    names = PARAM_NAMES + (INTERNAL_NAMES if internal else ())
    missing = [k for k in names if k not in keys]
    unknown = sorted(keys - set(names))
    if missing or unknown:
        raise ParamsError(f"parameters: missing {missing or 'none'}, unknown {unknown or 'none'}; "
                          f"expected keys {', '.join(PARAM_NAMES)} (and optionally all of "
                          f"{', '.join(INTERNAL_NAMES)})")
    try:
        vec = np.array([float(d[k]) for k in names], np.float32)
    except (TypeError, ValueError) as e:
        raise ParamsError(f"parameters must be numbers: {e}") from None
    if not np.isfinite(vec).all():
        raise ParamsError("parameters must be finite")
    if internal and min(vec[names.index("tau")], vec[names.index("tau_prime")]) <= 0:
        raise ParamsError("the time constants tau and tau_prime must be positive")
    return vec


# The paper's Table 1 sets, shipped with the package: a name here is accepted wherever a
# parameter file is (`load_params("table1_soft")`).
PAPER_SETS = ("table1_soft", "table1_hard")


def paper_set_path(name: str) -> Path:
    """The file of one of `PAPER_SETS` inside the installed package."""
    if name not in PAPER_SETS:
        raise ParamsError(f"no parameter set named {name!r}; shipped sets: {', '.join(PAPER_SETS)}")
    return Path(__file__).with_name("data") / f"{name}.json"


def load_params(path: str | Path) -> np.ndarray:
    """The parameter vector of a JSON file (`params_from_dict`), or of a shipped set by name."""
    if str(path) in PAPER_SETS:
        path = paper_set_path(str(path))
    try:
        d = json.loads(Path(path).read_text())
    except FileNotFoundError:
        raise ParamsError(f"no such parameter file: {path}") from None
    except json.JSONDecodeError as e:
        raise ParamsError(f"{path} is not valid JSON: {e}") from None
    if not isinstance(d, dict):
        raise ParamsError(f"{path} must hold a JSON object of parameter names to values")
    return params_from_dict(d)


def with_internal(vec, cpg_cfg) -> np.ndarray:
    """The (15,) form of a parameter vector: a (10,) one gets `cpg_cfg`'s internal parameters
    appended, which gives the identical network (cpg.network); a (15,) one is returned as it is.
    Lets sets with and without searched internal genes share one batch."""
    vec = np.asarray(vec, np.float32)
    if has_internal(vec.shape[-1]):
        return vec
    return np.concatenate([vec, np.array([getattr(cpg_cfg, k) for k in INTERNAL_NAMES], np.float32)])


def params_to_dict(vec) -> dict:
    vec = np.asarray(vec, np.float64)
    has_internal(vec.shape[-1])  # raises on a bad length
    return {k: float(v) for k, v in zip(PARAM_NAMES + INTERNAL_NAMES, vec)}
