"""A fixed, CPG-free joint pattern for physics checks: a ramped sidewinding-like travelling wave.

theta_j(t) = ramp(t) * A_j * sin(2 pi f t - k j + phase_j), yaw joints (odd j) and pitch joints
(even j) a quarter period apart, as in sidewinding. Used where a check needs the same motion in
MJX and in plain MuJoCo, independent of the controller.
"""

from __future__ import annotations

import numpy as np


def sidewinding_targets(
    n_steps: int,
    dt: float,
    n_joints: int = 14,
    *,
    yaw_amplitude: float = 0.6,
    pitch_amplitude: float = 0.25,
    frequency: float = 1.0,
    lag_per_joint: float = 0.7,
    ramp_time: float = 0.5,
) -> np.ndarray:
    """(n_steps, n_joints) joint targets in radians, float32."""
    t = (np.arange(n_steps) + 1) * dt
    j = np.arange(n_joints)
    ramp = np.clip(t / ramp_time, 0.0, 1.0)[:, None]
    amp = np.where(j % 2 == 1, yaw_amplitude, pitch_amplitude)
    phase = np.where(j % 2 == 1, 0.0, np.pi / 2)
    wave = np.sin(2 * np.pi * frequency * t[:, None] - lag_per_joint * j[None] + phase[None])
    return (ramp * amp * wave).astype(np.float32)
