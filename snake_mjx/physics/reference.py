"""The reference the near-robot floor is checked against: plain MuJoCo (C) on a static field.

The same robot, servos and numerics as `snake_mjx.physics.model`, on a large rectangle of real
blocks, one per world cell, with MuJoCo's own collision detection (robot geoms collide with the
blocks and the ground under them only). This is what the paper's simulator would do if it
generated the whole floor; the near-robot pool must agree with it in sinkage, support force and a
short rollout (tests/test_floor.py; docs/design.md, "Soft floor").
"""

from __future__ import annotations

import dataclasses

import mujoco
import numpy as np

from snake_mjx.config import ModelConfig
from snake_mjx.physics.model import (Layout, block_body_xml, ground_xml, make_layout, options_xml, robot_xml,
                             servo_tendons_xml)


def build_reference_mjcf(
    cfg: ModelConfig, x_range=(-0.9, 0.9), y_range=(-0.4, 0.4)
) -> str:
    """MJCF of the robot on a full field of blocks covering x_range x y_range (metres)."""
    if cfg.floor.kind != "soft":
        raise ValueError("the reference field is a soft floor")
    pitch, rest_z = cfg.floor.cell_size, cfg.floor.surface_height - cfg.floor.sphere_radius
    ix = np.arange(int(np.ceil(x_range[0] / pitch)), int(np.floor(x_range[1] / pitch)) + 1)
    iy = np.arange(int(np.ceil(y_range[0] / pitch)), int(np.floor(y_range[1] / pitch)) + 1)
    fr = max(cfg.robot.friction, cfg.floor.friction)
    out = ['<mujoco model="snake_mjx_reference">', *options_xml(cfg)]
    # robot: contype 1; blocks: conaffinity 1; so robot-block collide, block-block and robot-robot
    # do not (as in the MJX model, which has no self-collision).
    out.append(
        f'  <default><geom contype="0" conaffinity="1" condim="{cfg.floor.condim}" '
        f'friction="{fr} {cfg.floor.torsional_friction} {cfg.floor.rolling_friction}"/></default>'
    )
    out.append("  <worldbody>")
    out.append(ground_xml(cfg))  # conaffinity 1 (default): it stops the robot, not the blocks
    for i in ix:
        for j in iy:
            out.append(block_body_xml(cfg, f"{i}_{j}", (i * pitch, j * pitch, rest_z)))
    out += robot_xml(cfg, capsule_attrs='contype="1" conaffinity="0"')
    out.append("  </worldbody>")
    out += servo_tendons_xml(cfg)
    out.append("</mujoco>")
    return "\n".join(out)


def build_reference_model(cfg: ModelConfig, **extent) -> tuple[mujoco.MjModel, Layout]:
    m = mujoco.MjModel.from_xml_string(build_reference_mjcf(cfg, **extent))
    hard = dataclasses.replace(cfg, floor=dataclasses.replace(cfg.floor, kind="hard"))
    return m, make_layout(m, hard)  # robot indices only; the field is not a slot pool


def block_qpos(m: mujoco.MjModel, d: mujoco.MjData) -> np.ndarray:
    """Slide-joint positions (compression < 0) of every block of a reference field."""
    joints = [j for j in range(m.njnt) if m.joint(j).name.startswith("block_")]
    return d.qpos[m.jnt_qposadr[joints]]


def link_contact_force_c(m: mujoco.MjModel, d: mujoco.MjData, layout: Layout) -> np.ndarray:
    """(n_links, 3) resultant world-frame contact force on each link, from mj_contactForce."""
    out = np.zeros((layout.n_links, 3))
    link_of_geom = {int(g): i for i, g in enumerate(layout.link_geom)}
    f6 = np.zeros(6)
    for c in range(d.ncon):
        con = d.contact[c]
        mujoco.mj_contactForce(m, d, c, f6)
        world = con.frame.reshape(3, 3).T @ f6[:3]  # force on geom2, world frame
        if int(con.geom2) in link_of_geom:
            out[link_of_geom[int(con.geom2)]] += world
        elif int(con.geom1) in link_of_geom:
            out[link_of_geom[int(con.geom1)]] -= world
    return out


def tactile_c(m: mujoco.MjModel, d: mujoco.MjData, layout: Layout) -> np.ndarray:
    f = link_contact_force_c(m, d, layout)
    rot = d.xmat[layout.link_body].reshape(-1, 3, 3)
    local = np.einsum("nji,nj->ni", rot, f)
    return np.hypot(local[:, 1], local[:, 2])


_RESET_WARNINGS = {mujoco.mjtWarning.mjWARN_BADQPOS: "position", mujoco.mjtWarning.mjWARN_BADQVEL: "velocity",
                   mujoco.mjtWarning.mjWARN_BADQACC: "acceleration"}


class Diverged(RuntimeError):
    """Plain MuJoCo found a non-finite or huge position, velocity or acceleration and reset the
    simulation to its initial state (its automatic reset, warnings mjWARN_BADQPOS/QVEL/QACC).
    Going on would measure a run that silently restarted from the origin, so the reference stops
    instead (MJX's rollout flags the same event as `diverged`, f = inf)."""

    def __init__(self, time_s: float, what: str, dof: int):
        super().__init__(f"plain MuJoCo went unstable at t = {time_s:.3f} s (bad {what} at dof {dof}) "
                         f"and reset the simulation")
        self.time_s, self.what, self.dof = time_s, what, dof


def servo_step_c(cfg: ModelConfig, layout: Layout, m: mujoco.MjModel, d: mujoco.MjData,
                 joint_target: np.ndarray) -> None:
    """The same servo law as `Simulator.servo_velocity`, then one mj_step; raises `Diverged`
    where MuJoCo reset an unstable simulation in that step."""
    rob, servo = cfg.robot, cfg.servo
    target = np.clip(joint_target, -rob.joint_range, rob.joint_range)
    err = target - d.qpos[layout.joint_qpos]
    d.qvel[layout.servo_ref_dof] = np.clip(servo.p_gain * err / servo.control_dt,
                                           -rob.max_speed, rob.max_speed)
    time_s, before = d.time, {w: d.warning[w].number for w in _RESET_WARNINGS}
    mujoco.mj_step(m, d)
    for w, what in _RESET_WARNINGS.items():
        if d.warning[w].number > before[w]:
            raise Diverged(time_s, what, int(d.warning[w].lastinfo))


def planar_path_length(com) -> float:
    """The length in the ground plane of a COM trace (T, 3): what every comparison with plain
    MuJoCo measures the separation against ("within 10% of its length": tests/test_floor.py,
    tests/test_rollout.py)."""
    return float(np.linalg.norm(np.diff(np.asarray(com)[:, :2], axis=0), axis=1).sum())


def planar_separation(com, com_ref) -> np.ndarray:
    """The distance in the ground plane between two COM traces (T, 3), at every step."""
    return np.linalg.norm(np.asarray(com)[:, :2] - np.asarray(com_ref)[:, :2], axis=1)


def run_targets_c(cfg: ModelConfig, targets, **extent):
    """Joint targets (T, n_joints) stepped in plain MuJoCo on the full static field; returns
    (com (T, 3), tactile (T, n_links), model, data, layout) after every step."""
    m, lay = build_reference_model(cfg, **extent)
    return _run_targets(cfg, m, lay, mujoco.MjData(m), targets, tactile_c)


def _run_targets(cfg: ModelConfig, m, lay: Layout, d, targets, sensor, pool=None):
    """Step `targets` with the servo law (the pool, if any, updated before each step); returns
    (com (T, 3), tactile (T, n_links) by `sensor`, m, d, layout) after every step."""
    mass = m.body_mass[lay.link_body]
    com, tac = [], []
    for target in targets:
        if pool is not None:
            pool.update(m, d)
        servo_step_c(cfg, lay, m, d, target)
        com.append(d.xipos[lay.link_body].T @ mass / mass.sum())
        tac.append(sensor(m, d, lay))
    return np.array(com), np.array(tac), m, d, lay


# The full field that the 2 s scripted sidewinding motion (control.scripted) stays on: the
# check of tests/test_floor.py, experiments/lever_fidelity.py and the fair CPU pool's gate.
MOTION_FIELD = {"x_range": (-1.0, 1.0), "y_range": (-0.9, 0.5)}


def run_targets_pool_c(cfg: ModelConfig, targets, pool_out: list | None = None):
    """Joint targets (T, n_joints) stepped in plain MuJoCo on the MJX model's own MJCF: on the
    soft floor the near-robot floor, its block pool as host code (`host_pool.HostPool`); on the
    hard floor the same model as MJX's. Returns (com (T, 3), tactile (T, n_links), model, data,
    layout) after every step, as `run_targets_c`, the sensors vectorised (`tactile_host`). The
    pool (its diagnostics) is appended to `pool_out` if given."""
    from snake_mjx.physics.host_pool import host_pool_for, tactile_host
    from snake_mjx.physics.model import build_model

    m, lay = build_model(cfg)
    d = mujoco.MjData(m)
    pool = host_pool_for(lay, cfg.floor, cfg.robot)
    if pool is not None:
        pool.start(m, d)
        if pool_out is not None:
            pool_out.append(pool)
    return _run_targets(cfg, m, lay, d, targets, tactile_host, pool)


def motion_fidelity(com, tac, com_ref, tac_ref, every: int = 1) -> dict:
    """How far a 2 s scripted motion is from the full static field's (the check of
    tests/test_floor.py): the largest COM separation over the reference's path length (the test
    asks < 0.10), the worst per-link correlation of 40 ms-smoothed tactile signals (>= 0.9) and
    the worst error of a link's mean s_i (< 0.10). `every`: the motion's steps are every k-th of
    the reference's (a k times longer timestep)."""
    com_ref, tac_ref = np.asarray(com_ref)[every - 1::every], np.asarray(tac_ref)[every - 1::every]
    com, tac = np.asarray(com), np.asarray(tac)
    window = np.ones(max(1, 20 // every)) / max(1, 20 // every)  # 40 ms at dt 2 ms
    smooth = lambda x: np.convolve(x, window, mode="valid")  # noqa: E731
    corr = [np.corrcoef(smooth(tac[:, i]), smooth(tac_ref[:, i]))[0, 1] for i in range(tac.shape[1])]
    return {"com_deviation_over_path": float(planar_separation(com, com_ref).max() / planar_path_length(com_ref)),
            "min_tactile_corr": float(np.min(corr)),
            "max_mean_tactile_error": float(np.abs(tac.mean(0) / tac_ref.mean(0) - 1).max())}
