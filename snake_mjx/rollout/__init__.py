"""Closed-loop rollouts: CPG, servos, floor and sensors stepped together over T (`loop`), the
objective f = A/V + B P of Eqs. 4-8 (`objective`), and batched evaluation of parameter sets
(`evaluate`)."""

from snake_mjx.rollout.loop import Rollout  # noqa: F401
from snake_mjx.rollout.objective import Score, score  # noqa: F401
