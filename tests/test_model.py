"""The robot is the paper's (Sec. 2.1) and the servo keeps its limits; the warnings for settings
outside the soft floor's checked range."""

import jax.numpy as jnp
import mujoco
import numpy as np
import pytest

from snake_mjx.config import RobotConfig

ROBOT = RobotConfig()


def test_robot_geometry_mass_and_joints(hard):
    m, lay = hard.sim.mj_model, hard.sim.layout
    assert len(lay.link_body) == 15 and len(lay.joint_qpos) == 14
    assert m.body_mass[lay.link_body].sum() == pytest.approx(12.3, rel=1e-9)
    d = mujoco.MjData(m)
    mujoco.mj_forward(m, d)
    # joints 0.09 m apart along a straight robot
    anchors = d.xanchor[m.dof_jntid[lay.joint_dof]]
    np.testing.assert_allclose(np.linalg.norm(np.diff(anchors, axis=0), axis=1), 0.09, atol=1e-9)
    # total length 1.35 m and diameter 0.09 m: span of the capsule tube along x
    g = lay.link_geom
    radius = m.geom_size[g, 0]
    np.testing.assert_allclose(radius, 0.045)
    ends = []
    for i, gid in enumerate(g):
        half = m.geom_size[gid, 1]
        axis = d.geom_xmat[gid].reshape(3, 3)[:, 2]
        ends += [d.geom_xpos[gid] + s * (half + radius[i]) * axis for s in (-1, 1)]
    ends = np.array(ends)
    assert ends[:, 0].max() - ends[:, 0].min() == pytest.approx(1.35, abs=1e-6)
    # joint axes alternate pitch (even, joint 0 first) and yaw (odd), in the link frame
    jnt = m.dof_jntid[lay.joint_dof]
    for j, jid in enumerate(jnt):
        expected = [0, 1, 0] if j % 2 == 0 else [0, 0, 1]
        np.testing.assert_allclose(m.jnt_axis[jid], expected)
        np.testing.assert_allclose(m.jnt_range[jid], np.radians([-81.9, 81.9]), rtol=1e-6)
        assert m.jnt_limited[jid]
        # joint j joins link j and link j+1
        assert m.jnt_bodyid[jid] == lay.link_body[j + 1]
    # servos: torque bound 8.4 N m
    np.testing.assert_allclose(m.tendon_frictionloss[lay.servo_tendon], 8.4)


def _servo_run(bundle, targets, gravity=True):
    """Servo response; without gravity the robot floats 0.5 m above the floor (no load)."""
    mx, state = bundle.mx, None
    if not gravity:
        mx = mx.replace(opt=mx.opt.replace(gravity=jnp.zeros(3)))
        qpos = mx.qpos0.at[bundle.sim.layout.root_qpos + 2].add(0.5)
        state = bundle.sim.init(mx, qpos)
    _, tr = bundle.run(targets, mx=mx, state=state)
    assert gravity or np.abs(tr.support_force).max() == 0.0
    return tr


def test_servo_tracks_step_at_speed_limit(hard):
    """With little load (no gravity, robot floating), a 1 rad step on the tail joint runs at
    360 deg/s; a -1 rad step on the joint before it as well."""
    vmax = ROBOT.max_speed
    for j, sign in ((13, 1), (12, -1)):
        targets = np.zeros((200, 14), np.float32)
        targets[:, j] = sign
        tr = _servo_run(hard, targets, gravity=False)
        v = tr.joint_vel[:, j] * sign
        # reaches the limit within 20 ms and holds it while far from the target
        cruising = (tr.joint_pos[:, j] * sign < 0.8) & (np.arange(200) * 0.002 > 0.02)
        assert cruising.sum() > 50
        np.testing.assert_allclose(v[cruising], vmax, rtol=0.02)
        # then settles on the target
        assert tr.joint_pos[-1, j] == pytest.approx(sign * 1.0, abs=2e-3)
        assert np.abs(tr.joint_vel).max() <= vmax * 1.02
        assert np.abs(tr.torque).max() <= ROBOT.max_torque * (1 + 1e-5)


def test_servo_torque_never_exceeds_limit_under_load(hard):
    """Lifting half the body with a middle pitch joint needs more than 8.4 N m: it saturates."""
    targets = np.zeros((200, 14), np.float32)
    targets[:, 6] = 1.2  # pitch joint in the middle
    targets[:, 7] = 1.2  # and a yaw joint dragging the tail sideways on the floor
    tr = _servo_run(hard, targets)
    tau = np.abs(tr.torque)
    assert tau.max() <= ROBOT.max_torque * (1 + 1e-5)
    assert tau[:, 6].max() >= ROBOT.max_torque * 0.99  # the limit is reached, not avoided
    assert np.abs(tr.joint_vel).max() <= ROBOT.max_speed * 1.02
    # the floating robot's model (gravity replaced by a new array) and this one ran one program
    assert hard.runner._run._cache_size() == 1


def test_a_contact_cap_on_the_soft_floor_warns():
    """The cap drops support when more contacts press than it keeps (experiments/cap_static.py:
    the searches' 160 sinks a resting robot 50% deeper), so setting one on the soft floor says
    so; the hard floor's 30 contact slots never reach a cap of 160, and no cap is silent."""
    import warnings

    from snake_mjx.config import FloorConfig, ModelConfig, SimConfig
    from snake_mjx.physics.sim import Simulator

    with pytest.warns(UserWarning, match="max_contact_points = 160 on the soft floor"):
        Simulator(ModelConfig(sim=SimConfig(max_contact_points=160)))
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        Simulator(ModelConfig(floor=FloorConfig(kind="hard"), sim=SimConfig(max_contact_points=160)))
        Simulator(ModelConfig())


def test_a_timestep_past_the_soft_floors_checked_range_warns():
    """12 ms on the soft floor took the COM 24% of its path off plain MuJoCo's in 2 s
    (experiments/lever_fidelity.py), 8 ms 5%: a step above 8 ms says so, 8 ms does not."""
    import warnings

    from snake_mjx.config import ModelConfig, SimConfig
    from snake_mjx.physics.sim import Simulator

    with pytest.warns(UserWarning, match="timestep = 0.012 s on the soft floor"):
        Simulator(ModelConfig(sim=SimConfig(timestep=0.012)))
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        Simulator(ModelConfig(sim=SimConfig(timestep=0.008)))
