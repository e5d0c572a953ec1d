"""FloorConfig.condim: with condim 3 (the paper's ODE default) a straight body rolls about its axis
on the hard floor without losing speed; with condim 6 rolling friction brakes it, in MJX as in
plain MuJoCo (C), and never harder than the dry-friction bound mu_r m g allows.

The straight robot starts on the floor spinning at 2 rad/s about its own axis, rolling without
slip (v = -omega r sideways), joints held at 0 by the servos; 0.8 s later we read the spin.
"""

import mujoco
import numpy as np
import pytest

from snake_mjx.config import FloorConfig, ModelConfig
from snake_mjx.physics.reference import servo_step_c
from conftest import CHUNK, Bundle

SPIN = 2.0  # rad/s about the body axis (x)
STEPS = 2 * CHUNK  # 0.8 s
ROLLING = 1e-3  # m, rolling friction coefficient of the condim-6 floor


def rolling_start(lay, qvel, radius):
    qvel[lay.root_dof : lay.root_dof + 6] = [0.0, -SPIN * radius, 0.0, SPIN, 0.0, 0.0]
    return qvel


def spin_after_c(cfg: ModelConfig, m, lay) -> tuple[float, float]:
    """(spin, sideways COM travel) after STEPS in plain MuJoCo."""
    d = mujoco.MjData(m)
    rolling_start(lay, d.qvel, cfg.robot.radius)
    mujoco.mj_forward(m, d)
    mass = m.body_mass[lay.link_body]
    y0 = d.xipos[lay.link_body][:, 1] @ mass / mass.sum()
    for _ in range(STEPS):
        servo_step_c(cfg, lay, m, d, np.zeros(lay.n_joints))
    return float(d.qvel[lay.root_dof + 3]), float(d.xipos[lay.link_body][:, 1] @ mass / mass.sum() - y0)


def spin_after_mjx(bundle: Bundle) -> tuple[float, float]:
    lay = bundle.sim.layout
    state = bundle.sim.init(bundle.mx)
    qvel = rolling_start(lay, np.array(state.data.qvel), bundle.cfg.robot.radius)
    state = state._replace(data=state.data.replace(qvel=qvel))
    end, tr = bundle.run(np.zeros((STEPS, lay.n_joints), np.float32), state=state)
    return float(end.data.qvel[lay.root_dof + 3]), float(tr.com[-1, 1] - tr.com[0, 1])


@pytest.fixture(scope="module")
def rolling_floor():
    return Bundle(ModelConfig(floor=FloorConfig(kind="hard", condim=6, rolling_friction=ROLLING)))


def test_condim_3_rolls_for_free_condim_6_brakes(hard, rolling_floor):
    free_c, free_y_c = spin_after_c(hard.cfg, hard.sim.mj_model, hard.sim.layout)
    free, free_y = spin_after_mjx(hard)
    braked_c, braked_y_c = spin_after_c(rolling_floor.cfg, rolling_floor.sim.mj_model, rolling_floor.sim.layout)
    braked, braked_y = spin_after_mjx(rolling_floor)
    # condim 3: nothing resists the roll (the hard-found gait of docs/results.md lives on this)
    assert free_c == pytest.approx(SPIN, rel=0.02) and free == pytest.approx(SPIN, rel=0.02)
    # condim 6: the spin falls, MJX with C
    assert braked_c < 0.85 * SPIN
    assert braked == pytest.approx(braked_c, rel=0.05)
    assert braked_y == pytest.approx(braked_y_c, rel=0.05)
    assert abs(braked_y) < abs(free_y)
    # the brake cannot beat dry rolling friction: torque <= mu_r m g about the contact line
    m, lay = rolling_floor.sim.mj_model, rolling_floor.sim.layout
    mass, r = m.body_mass[lay.link_body], rolling_floor.cfg.robot.radius
    # (the smallest principal inertia of each link stands in for its axial one: a looser bound)
    inertia_about_contact = float(np.sum(m.body_inertia[lay.link_body].min(1) + mass * r**2))
    fastest_brake = ROLLING * mass.sum() * 9.81 / inertia_about_contact * STEPS * rolling_floor.cfg.sim.timestep
    assert SPIN - braked_c <= fastest_brake


def test_condim_6_sensors_read_the_same_weight(rolling_floor, hard):
    """The condim-6 pyramid has 10 rows per contact, not 4: the tactile decode must sum them all
    (a robot at rest reads its weight through the sensors' normal component either way)."""
    from snake_mjx.physics.sensors import link_contact_force

    for bundle in (hard, rolling_floor):
        state = bundle.sim.init(bundle.mx)
        end, _ = bundle.run(np.zeros((CHUNK, bundle.sim.layout.n_joints), np.float32), state=state)
        support = float(link_contact_force(bundle.mx, end.data, bundle.sim.layout)[:, 2].sum())
        assert support == pytest.approx(12.3 * 9.81, rel=0.01)


def test_condim_is_checked():
    with pytest.raises(ValueError, match="condim"):
        FloorConfig(condim=5)
    with pytest.raises(ValueError, match="rolling_friction"):
        FloorConfig(condim=6, rolling_friction=-1e-3)
