"""What a benchmark row runs and reports: its ModelConfig from the speed levers it changes, and
the device it ran on."""

from __future__ import annotations


# The levers a benchmark row may change, one table for bench's flags, the row's ModelConfig and
# its JSON: (name, ModelConfig section, type, what it is). The flag is `--name-with-dashes`;
# leaving it out (None) keeps the config's default.
LEVERS = (
    ("max_contact_points", "sim", int, "MJX contact cap; 0 is no cap"),
    ("iterations", "sim", int, "solver iterations"),
    ("ls_iterations", "sim", int, "line-search iterations"),
    ("cone", "sim", str, "pyramidal or elliptic"),
    ("timestep", "sim", float, "physics step in s"),
    ("newton_hessian", "sim", str, "dense or arrow"),
    ("solver_loop", "sim", str, "while, unrolled_linesearch or unrolled"),
    ("line_search", "sim", str, "zoom, exact or exact_fused (the exact search in one Pallas kernel)"),
    ("schur_solve", "sim", str, "cholesky or fused (one Pallas kernel)"),
    ("slots_per_link", "floor", int, "soft-floor block slots per link (soft floor only)"),
)


def applies(section: str, floor: str) -> bool:
    """Whether a lever of this ModelConfig section changes a row on this floor: the floor's
    levers (its blocks) exist on the soft floor only."""
    return section != "floor" or floor == "soft"


def model_config(floor: str, solver: str, **levers):
    """ModelConfig of one benchmark row: defaults except the levers named (LEVERS; None keeps
    the default)."""
    from snake_mjx.config import FloorConfig, ModelConfig, SimConfig

    unknown = set(levers) - {name for name, *_ in LEVERS}
    if unknown:
        raise TypeError(f"unknown levers {sorted(unknown)}; perf.levers.LEVERS lists them")
    sections = {"sim": {}, "floor": {}}
    for name, section, _, _ in LEVERS:
        if levers.get(name) is not None and applies(section, floor):
            sections[section][name] = levers[name]
    return ModelConfig(floor=FloorConfig(kind=floor, **sections["floor"]),
                       sim=SimConfig(solver=solver, **sections["sim"]))


def levers_of(cfg) -> dict:
    """The row's levers as they ran (the config's values, defaults included; 0 for a floor lever
    on the hard floor, which has no blocks), for its JSON."""
    row = {"solver": cfg.sim.solver}
    for name, section, _, _ in LEVERS:
        row[name] = getattr(getattr(cfg, section), name) if applies(section, cfg.floor.kind) else 0
    return row



def device_info() -> dict:
    import jax

    dev = jax.devices()[0]
    return {"platform": dev.platform, "device": getattr(dev, "device_kind", str(dev)),
            "n_devices": jax.device_count(), "jax": jax.__version__}


def peak_bytes():
    """Peak device memory so far, where the backend reports it (None elsewhere)."""
    import jax

    try:
        return (jax.devices()[0].memory_stats() or {}).get("peak_bytes_in_use")
    except Exception:  # noqa: BLE001 - not every backend reports memory
        return None
