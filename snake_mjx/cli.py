"""What the command-line tools share: one argument parser, the options that set config values,
and how a command line resolves to a `SearchConfig`.

Every tool (`python -m snake_mjx.search|evaluate|sweep|render|bench`) builds its parser with
`parser()`: a bad option or value is one `error:` line on stderr and exit status 2, never a
traceback.
"""

from __future__ import annotations

import argparse
import sys
from pathlib import Path
from typing import Optional

from snake_mjx.config import OPTIMIZERS, SearchConfig
from snake_mjx.config.files import ConfigError, apply, load, parse_assignments
from snake_mjx.optim.search import check_saved_config, load_saved


class Parser(argparse.ArgumentParser):
    """argparse with one-line errors: `error: ... (see --help)` and exit status 2."""

    def error(self, message):
        self.exit(2, f"error: {message} (see --help)\n")


def parser(prog: str, doc: str) -> Parser:
    """A tool's parser: `prog` is its `python -m` name, `doc` its module docstring (the --help)."""
    return Parser(prog=prog, description=doc, formatter_class=argparse.RawDescriptionHelpFormatter)


def fail(message: str) -> int:
    """Print one `error:` line for the user and return the exit status 2."""
    print(f"error: {message}", file=sys.stderr)
    return 2


def add_config_arguments(p: argparse.ArgumentParser) -> None:
    """The options that set SearchConfig values (search and sweep)."""
    p.add_argument("--config", help="TOML file with any of the sections of config.toml")
    p.add_argument("--optimizer", choices=OPTIMIZERS,
                   help="the paper's GA (default) or an evosax strategy (ga.optimizer)")
    p.add_argument("--population", type=int, help="individuals per generation (ga.population)")
    p.add_argument("--generations", type=int, help="generations to run in total (ga.generations)")
    p.add_argument("--duration", type=float, help="T in seconds (objective.duration)")
    p.add_argument("--seed", type=int, help="random seed (run.seed)")
    p.add_argument("--runs", type=int, help="independent runs side by side (run.runs)")
    p.add_argument("--patience", type=int, help="stop when no run's best improved in this many "
                                                "generations (run.patience; 0: never)")
    p.add_argument("--min-generations", type=int, help="generations before --patience may stop "
                                                       "(run.min_generations)")
    p.add_argument("--evaluations", type=int,
                   help="draws per individual, f their mean (run.evaluations; default 1)")
    p.add_argument("--no-feedback", action="store_true", help="cut the tactile feedback (run.feedback)")
    p.add_argument("--internal-genes", action="store_true",
                   help="also search the CPG's beta, w_fe, tau, tau', u0 (ga.internal_genes)")
    p.add_argument("--set", action="append", default=[], metavar="SECTION.KEY=VALUE",
                   help="set any config value, e.g. --set ga.mutation_rate=0.01 (repeatable)")
    p.add_argument("--resume", action="store_true",
                   help="continue the search in --out from its latest checkpoint (error if none)")


def resolve(a: argparse.Namespace, out: Optional[Path] = None, check: bool = True) -> SearchConfig:
    """The configuration of a command line: defaults <- --config <- flags (later wins); with
    --resume the base is the config saved in `out` (default --out), and with `check` it must
    match a config saved there. Raises ConfigError."""
    out = Path(a.out) if out is None else out
    saved_path = out / "config.toml"
    if a.resume and not saved_path.exists():
        raise ConfigError(f"--resume: {out} holds no search (no config.toml)")
    cfg = load_saved(saved_path) if a.resume else SearchConfig()
    if a.config:
        cfg = load(a.config, cfg)
    floors = getattr(a, "floors", None)
    if floors is not None:
        try:
            floors = [float(x) for x in floors.split(",") if x.strip()]
        except ValueError:
            raise ConfigError(f"--floors expects comma-separated numbers, got {a.floors!r}") from None
    flags: dict[str, dict] = {}
    for section, key, value in [
        ("floor", "kind", getattr(a, "floor", None)), ("run", "floor_E", floors),
        ("run", "aggregate", getattr(a, "aggregate", None)), ("ga", "population", a.population),
        ("ga", "generations", a.generations), ("objective", "duration", a.duration),
        ("run", "seed", a.seed), ("run", "runs", a.runs),
        ("run", "evaluations", getattr(a, "evaluations", None)),
        ("run", "patience", getattr(a, "patience", None)),
        ("run", "min_generations", getattr(a, "min_generations", None)),
        ("run", "feedback", False if a.no_feedback else None),
        ("ga", "internal_genes", True if a.internal_genes else None),
        ("ga", "optimizer", getattr(a, "optimizer", None)),
    ]:
        if value is not None:
            flags.setdefault(section, {})[key] = value
    parse_assignments(a.set, flags)
    if "population" in flags.get("ga", {}) and "truncation_rank" not in flags["ga"]:
        # k_t follows the population (half of it) unless it is set explicitly
        flags["ga"]["truncation_rank"] = max(1, flags["ga"]["population"] // 2)
    cfg = apply(cfg, flags)
    if cfg.run.floor_E and cfg.floor.kind != "soft":
        raise ConfigError("run.floor_E (--floors) needs the soft floor: the hard floor has no stiffness")
    if check:
        cfg = check_saved_config(out, cfg)
    return cfg
