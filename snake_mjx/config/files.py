"""TOML files for `SearchConfig`: one table per section ([floor], [ga], ...), one key per field.

`load(path)` and `apply(cfg, {section: {key: value}})` reject unknown sections and keys and
wrongly typed values with one clear `ConfigError`; the dataclasses' own checks (e.g. k_t <=
population) run on the result. `dumps(cfg)` writes every resolved value, so a run's
`config.toml` alone reproduces it.
"""

from __future__ import annotations

import dataclasses
import math
import tomllib
from pathlib import Path
from typing import Any

from snake_mjx.config.schema import MJX_SOLVE, SearchConfig


RESOLVED_HEADER = "# snake_mjx search configuration (every value resolved)"

# The saved-config schema: each version lists the keys it added, with the value that every run
# saved before it ran with, so that an older run resumes as it ran. A saved config.toml states
# its version (`schema_version`); one without it is version 1. CHANGELOG.md says what each
# version changed in the defaults.
SCHEMA_VERSION = 10
ADDED_IN = {
    2: {("sim", "newton_hessian"): "dense"},  # the default became "arrow" (solver/newton.py)
    3: {("sim", "solver_loop"): "while",  # the defaults became "auto" (config.AUTO_SOLVE)
        ("sim", "line_search"): "zoom"},
    4: {("sim", "schur_solve"): "cholesky"},  # the default became "auto" (fused on the GPU)
    5: {("ga", "optimizer"): "ga",  # evosax strategies (optim/strategies.py)
        ("ga", "std_init"): 1.0},
    6: {("run", "evaluations"): 1},  # the mean of k draws per individual (optim/engine.py)
    7: {("run", "patience"): 0, ("run", "min_generations"): 0},  # early stop (optim/search.py)
    8: {("sim", "max_contact_points"): 0,  # the default became a cap of 384 (physics/sim.py),
        ("sim", "cap_overflow"): "scored"},  # and a run that reaches a cap counts as diverged
    9: {("floor", "slots_overflow"): "scored"},  # a run that loses a contact at the slots, too
    10: {},  # "auto"'s line search on the GPU became "exact_fused" (AUTO_BEFORE)
}
# What "auto" meant, per backend, before the version that changed it: a saved run of an older
# schema that says "auto" resumes with the choice it ran with on the backend that resumes it
# (`loads(..., backend=...)`). A choice "auto" never made on that backend is not listed.
AUTO_BEFORE = {
    10: {"gpu": {("sim", "line_search"): "exact"}},
}


class ConfigError(ValueError):
    """A configuration that cannot be used as it is (the message is one line for the user)."""


def to_dict(cfg) -> dict[str, dict[str, Any]]:
    """{section: {key: value}} of a SearchConfig (tuples become lists)."""
    out = {}
    for sec in dataclasses.fields(cfg):
        sub = getattr(cfg, sec.name)
        out[sec.name] = {f.name: _plain(getattr(sub, f.name)) for f in dataclasses.fields(sub)}
    return out


def _plain(v):
    return list(v) if isinstance(v, tuple) else v


def _coerce(section: str, key: str, value, current):
    """`value` as the type of the field's current value, or a ConfigError."""
    where = f"{section}.{key}"
    if isinstance(current, bool):
        if not isinstance(value, bool):
            raise ConfigError(f"{where} must be true or false, got {value!r}")
        return value
    if isinstance(current, int):
        if isinstance(value, bool) or not isinstance(value, int):
            raise ConfigError(f"{where} must be an integer, got {value!r}")
        return value
    if isinstance(current, float):
        if isinstance(value, bool) or not isinstance(value, (int, float)):
            raise ConfigError(f"{where} must be a number, got {value!r}")
        if not math.isfinite(value):
            raise ConfigError(f"{where} must be finite, got {value!r}")
        return float(value)
    if isinstance(current, str):
        if not isinstance(value, str):
            raise ConfigError(f"{where} must be a string, got {value!r}")
        return value
    if isinstance(current, tuple):
        if not isinstance(value, (list, tuple)):
            raise ConfigError(f"{where} must be a list, got {value!r}")
        items = tuple(value)
        if current and items:
            items = tuple(_coerce(section, key, x, current[0]) for x in items)
        return items
    raise ConfigError(f"{where}: unsupported field type {type(current).__name__}")


def apply(cfg: SearchConfig, overrides: dict[str, dict[str, Any]]) -> SearchConfig:
    """`cfg` with `overrides` ({section: {key: value}}) applied and validated."""
    sections = {f.name for f in dataclasses.fields(cfg)}
    changes = {}
    for section, values in overrides.items():
        if section not in sections:
            raise ConfigError(f"unknown config section [{section}]; known: {', '.join(sorted(sections))}")
        if not isinstance(values, dict):
            raise ConfigError(f"[{section}] must be a table of key = value")
        sub = getattr(cfg, section)
        keys = {f.name for f in dataclasses.fields(sub)}
        kw = {}
        for key, value in values.items():
            if key not in keys:
                raise ConfigError(f"unknown config key {section}.{key}; known in [{section}]: "
                                  f"{', '.join(sorted(keys))}")
            kw[key] = _coerce(section, key, value, getattr(sub, key))
        try:
            changes[section] = dataclasses.replace(sub, **kw)
        except ValueError as e:
            raise ConfigError(f"[{section}]: {e}") from None
    try:
        return dataclasses.replace(cfg, **changes)
    except ValueError as e:
        raise ConfigError(str(e)) from None


def loads(text: str, base: SearchConfig = SearchConfig(), source: str = "config",
          backend: str | None = None) -> SearchConfig:
    """The config of TOML `text` over `base`. A run's saved config (its resolved header) of an
    older schema gets the keys it predates at the values it ran with (ADDED_IN) and, where
    `backend` (the JAX backend that will run it) is given, its "auto" choices pinned to what they
    meant there before a later version changed them (AUTO_BEFORE); a program that only reads the
    config, and runs nothing, may leave `backend` out."""
    try:
        data = tomllib.loads(text)
    except tomllib.TOMLDecodeError as e:
        raise ConfigError(f"{source} is not valid TOML: {e}") from None
    version = data.pop("schema_version", 1)
    if not isinstance(version, int) or not 1 <= version <= SCHEMA_VERSION:
        raise ConfigError(f"{source}: schema_version must be an integer in 1..{SCHEMA_VERSION} "
                          f"(this snake_mjx writes {SCHEMA_VERSION}), got {version!r}")
    if text.startswith(RESOLVED_HEADER):  # a run's saved config: fill in what it predates
        for added in range(version + 1, SCHEMA_VERSION + 1):
            for (section, key), value in ADDED_IN[added].items():
                if isinstance(data.get(section, {}), dict):
                    data.setdefault(section, {}).setdefault(key, value)
            for (section, key), value in AUTO_BEFORE.get(added, {}).get(backend, {}).items():
                table = data.get(section)
                if isinstance(table, dict) and table.get(key) == "auto":
                    table[key] = value
    return apply(base, data)


def continued(cfg: SearchConfig, saved: SearchConfig) -> SearchConfig:
    """`cfg` about to continue the search saved as `saved` (loaded for the backend that continues
    it): each solver choice that `cfg` leaves to "auto" takes the saved search's value, so that a
    re-run of the same command goes on as the search ran (an older schema's "auto" is pinned to
    what it ran by `loads`; a saved "auto" stays "auto"). A choice `cfg` makes explicitly is kept,
    and compared with the saved one like any other key."""
    left_to_auto = {key: getattr(saved.sim, key) for key in MJX_SOLVE if getattr(cfg.sim, key) == "auto"}
    return dataclasses.replace(cfg, sim=dataclasses.replace(cfg.sim, **left_to_auto))


def load(path: str | Path, base: SearchConfig = SearchConfig(), backend: str | None = None) -> SearchConfig:
    """`loads` of the file at `path`."""
    try:
        text = Path(path).read_text()
    except FileNotFoundError:
        raise ConfigError(f"no such config file: {path}") from None
    return loads(text, base, str(path), backend)


def parse_assignment(text: str) -> tuple[str, str, Any]:
    """'section.key=value' (value in TOML syntax; a bare word is a string) -> (section, key, value)."""
    if "=" not in text or "." not in text.split("=", 1)[0]:
        raise ConfigError(f"--set expects section.key=value, got {text!r}")
    name, raw = text.split("=", 1)
    section, key = name.strip().split(".", 1)
    try:
        value = tomllib.loads(f"v = {raw.strip()}")["v"]
    except tomllib.TOMLDecodeError:
        value = raw.strip()
    return section, key, value


def parse_assignments(texts, into: dict[str, dict[str, Any]] | None = None) -> dict[str, dict[str, Any]]:
    """`--set` options ('section.key=value' each, `parse_assignment`) added to `into` ({section:
    {key: value}}, a new one if None), later ones winning; returns it."""
    into = {} if into is None else into
    for text in texts:
        section, key, value = parse_assignment(text)
        into.setdefault(section, {})[key] = value
    return into


def _toml_value(v) -> str:
    if isinstance(v, bool):
        return "true" if v else "false"
    if isinstance(v, (int, float)):
        return repr(v)
    if isinstance(v, str):
        return '"' + v.replace("\\", "\\\\").replace('"', '\\"') + '"'
    if isinstance(v, (list, tuple)):
        return "[" + ", ".join(_toml_value(x) for x in v) + "]"
    raise TypeError(f"cannot write {type(v).__name__} to TOML")


def dumps(cfg: SearchConfig) -> str:
    """Every resolved value of `cfg` as TOML; `loads(dumps(cfg)) == cfg`."""
    lines = [RESOLVED_HEADER, f"schema_version = {SCHEMA_VERSION}"]
    for section, values in to_dict(cfg).items():
        lines += ["", f"[{section}]"] + [f"{k} = {_toml_value(v)}" for k, v in values.items()]
    return "\n".join(lines) + "\n"


def differences(a: SearchConfig, b: SearchConfig, ignore=()) -> list[str]:
    """'section.key' names whose values differ between a and b (except those in `ignore`)."""
    da, db = to_dict(a), to_dict(b)
    return [f"{s}.{k}" for s in da for k in da[s]
            if f"{s}.{k}" not in ignore and da[s][k] != db[s][k]]
