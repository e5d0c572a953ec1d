"""Configuration: every setting of a search in frozen dataclasses (`schema`), read from and
written to TOML with `--set` overrides (`files`). The bottom layer: it imports nothing else of
the package."""

from snake_mjx.config.files import (ConfigError, apply, differences, dumps, load, loads,  # noqa: F401
                                    parse_assignments)
from snake_mjx.config.schema import (AUTO_SOLVE, GRAVITY, LINE_SEARCHES, MJX_SOLVE,  # noqa: F401
                                     OPTIMIZERS, SCHUR_SOLVES, SOLVER_LOOPS, CPGConfig, FloorConfig, GAConfig,
                                     ModelConfig, ObjectiveConfig, RobotConfig, RunConfig,
                                     SearchConfig, ServoConfig, SimConfig)
