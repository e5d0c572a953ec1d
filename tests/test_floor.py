"""The near-robot soft floor against plain MuJoCo on a full field: support, sinkage and footprint
at rest, 2 s of motion, a long tow, a link pressed onto the ground, and the timestep.

The reference (`snake_mjx.physics.reference`) is the same robot on a static field of real blocks, one per
2 cm cell, at least 1.6 m x 0.6 m, simulated by MuJoCo's C engine with its own collision search.
"""

import copy

import jax
import jax.numpy as jnp
import numpy as np
import pytest

from conftest import SETTLE_STEPS
from snake_mjx.config import GRAVITY, ModelConfig
from snake_mjx.physics.sim import trace_of
from snake_mjx.physics.reference import block_qpos, planar_path_length, planar_separation, servo_step_c
from snake_mjx.control.scripted import sidewinding_targets

CFG = ModelConfig()
WEIGHT = CFG.robot.total_mass * GRAVITY
START_Z = CFG.floor.surface_height + CFG.robot.radius  # robot axis height at first touch
PRESSED = 5e-4  # m: a block compressed more than this is in the footprint


def assert_no_contact_lost(sim, state):
    """Neither the default contact cap nor the block slots dropped a contact with force
    (`Simulator.contact_overflow`): in every step fewer contacts pressed than the cap keeps, and
    no link was touched at rest by more cells than it has slots."""
    cap = sim.cfg.sim.max_contact_points
    assert cap == CFG.sim.max_contact_points > 0 and sim.certifies  # the package default, a real cap
    peak = int(state.contact_peak)
    print(f"contacts pressing at most {peak} of the cap's {cap}")
    assert 0 < peak < cap and int(state.pool.lost) == 0 and not bool(sim.contact_overflow(state))


@pytest.fixture(scope="module")
def soft_static(soft):
    zeros = np.zeros((SETTLE_STEPS, 14), np.float32)
    return soft.run(zeros)


def test_static_support_force_equals_weight(soft, soft_static):
    state, tr = soft_static
    d, lay = state.data, soft.sim.layout
    # contact force carried by the robot, averaged over the last 0.1 s
    assert tr.support_force[-50:].mean() == pytest.approx(WEIGHT, rel=0.02)
    # and the springs: sum of K * compression over all blocks (their own weight is preloaded)
    q = np.asarray(d.qpos[lay.block_qpos])
    spring_total = -(CFG.floor.spring_constant * q).sum()
    assert spring_total == pytest.approx(WEIGHT, rel=0.02)
    assert int(state.pool.overflow) == 0
    assert_no_contact_lost(soft.sim, state)


def test_static_sinkage_and_footprint_match_full_field(soft, soft_static, reference_static):
    state, tr = soft_static
    com_ref, _, m_ref, d_ref, _ = reference_static
    sink = START_Z - tr.com[-1, 2]
    sink_ref = START_Z - com_ref[-1, 2]
    assert sink > 0.005  # it really sinks (about 1.4 cm)
    assert sink == pytest.approx(sink_ref, rel=0.10)

    q = np.asarray(state.data.qpos[soft.sim.layout.block_qpos])
    footprint = int(((q < -PRESSED) & np.asarray(state.pool.active)).sum())
    block_q = block_qpos(m_ref, d_ref)
    footprint_ref = int((block_q < -PRESSED).sum())
    assert footprint_ref > 100
    assert footprint == pytest.approx(footprint_ref, rel=0.10)
    # the full field carries the same weight (the reference itself is sane)
    assert -(CFG.floor.spring_constant * block_q).sum() == pytest.approx(WEIGHT, rel=0.02)


def test_scripted_motion_matches_full_field(soft, motion_targets, reference_motion):
    """2 s of the same sidewinding pattern: COM path within 10% of its length.

    Sensor metric: for every link, the Pearson correlation between the two simulators of s_i(t)
    smoothed over 40 ms (the gait-scale shape; the raw signals also carry the blocks' 12 ms
    contact chatter, which is not reproducible step by step) is at least 0.9, and its time
    average agrees within 10%.
    """
    state, tr = soft.run(motion_targets)
    com_ref, tac_ref, *_ = reference_motion
    path = planar_path_length(com_ref)
    assert path > 0.2  # the pattern really propels the robot
    deviation = planar_separation(tr.com, com_ref).max()
    assert deviation < 0.10 * path
    window = np.ones(20) / 20  # 40 ms at dt = 2 ms
    smooth = lambda x: np.convolve(x, window, mode="valid")  # noqa: E731
    corr = [np.corrcoef(smooth(tr.tactile[:, i]), smooth(tac_ref[:, i]))[0, 1] for i in range(15)]
    print("tactile correlation per link", np.round(corr, 3))
    for i in range(15):
        r = corr[i]
        assert r > 0.9, (i, r)
        assert tr.tactile[:, i].mean() == pytest.approx(tac_ref[:, i].mean(), rel=0.10)
    assert int(state.pool.overflow) == 0
    assert int(state.pool.entered_in_contact) == 0
    assert_no_contact_lost(soft.sim, state)


def _duplicate_cells(pool):
    """Number of active slots whose world cell is also held by another active slot."""
    key = pool.cell[..., 0].ravel() * 1_000_003 + pool.cell[..., 1].ravel()
    key = jnp.where(pool.active.ravel(), key, jnp.arange(key.size) + 2**30)
    key = jnp.sort(key)
    return jnp.sum(key[1:] == key[:-1])


def test_dragged_two_metres_stays_on_single_blocks(soft):
    """Towed 2 m diagonally across the floor at up to 2 m/s (4 mm a step): never falls through, never
    outruns its blocks, and every world cell it touches is one block."""
    sim, mx, lay = soft.sim, soft.mx, soft.sim.layout
    direction = jnp.asarray([np.cos(0.5), -np.sin(0.5), 0.0])
    speed, gain = 2.0, 40.0  # tow rope: F = gain * (v_target - v_root) per link, clipped
    limit = 3.0 * CFG.robot.link_mass * GRAVITY

    def body(s, _):
        v = s.data.qvel[lay.root_dof : lay.root_dof + 3]
        target = speed * jnp.minimum(s.data.time / 0.5, 1.0) * direction  # ramp up over 0.5 s
        tow = jnp.clip(gain * (target - v).at[2].set(0.0), -limit, limit)
        xfrc = s.data.xfrc_applied.at[lay.link_body, :3].set(tow)
        s = s._replace(data=s.data.replace(xfrc_applied=xfrc))
        s = sim.step(mx, s, jnp.zeros(14))
        tr = trace_of(sim, mx, s.data)
        return s, (tr.com, tr.support_force, _duplicate_cells(s.pool))

    run = jax.jit(lambda s: jax.lax.scan(body, s, None, length=250))
    state = jax.device_put(soft.runner.init(mx), jax.devices()[0])
    start = np.asarray(state.data.xipos[lay.link_body].mean(0))
    coms, support, dups = [], [], []
    for _ in range(20):
        state, (c, f, dup) = run(state)
        coms.append(c), support.append(f), dups.append(dup)
        if np.linalg.norm(np.asarray(c[-1, :2]) - start[:2]) > 2.0:
            break
    com, support, dups = (np.concatenate(x) for x in (coms, support, dups))
    assert np.isfinite(com).all()
    travelled = np.linalg.norm(com[-1, :2] - start[:2])
    assert travelled > 2.0
    heading = (com[-1, :2] - start[:2]) / travelled
    assert heading @ np.asarray(direction[:2]) > 0.95
    assert int(dups.max()) == 0
    assert int(state.pool.overflow) == 0
    assert int(state.pool.entered_in_contact) == 0
    assert_no_contact_lost(sim, state)
    # never falls through: the robot stays within a few cm of its resting height
    assert com[:, 2].min() > START_Z - 0.04
    # and it is carried by blocks all the way (after the first 50 ms of touch-down)
    assert support[25:].min() > 0.5 * WEIGHT


PRESS_N = 300.0  # N on one link: what its neighbours' servos can push with (8.4 N m / 0.03 m)


def test_link_pressed_into_the_floor_stops_on_the_ground(soft, soft_static, reference_static):
    """A link pushed down far harder than its ~10 blocks can carry (58 N/m each, 6 cm deep) ends
    on the rigid ground under the soft floor, in MJX as in plain MuJoCo on the full field; it
    does not go through (without the ground a searched gait left a link 16 m down)."""
    state, _ = soft_static
    lay, link = soft.sim.layout, 7
    force = np.zeros((soft.mx.nbody, 6), np.float32)
    force[lay.link_body[link], 2] = -PRESS_N
    state = state._replace(data=state.data.replace(xfrc_applied=jnp.asarray(force)))
    state, tr = soft.run(np.zeros((200, 14), np.float32), state=state)  # 0.4 s
    z = float(state.data.xipos[lay.link_body[link], 2])
    on_ground = CFG.floor.ground_height + CFG.robot.radius
    assert np.isfinite(np.asarray(state.data.qpos)).all() and int(state.pool.overflow) == 0
    assert_no_contact_lost(soft.sim, state)
    assert on_ground - 0.005 < z < on_ground + 0.005  # on the ground, not in or above it

    _, _, m_ref, d_ref, lay_ref = reference_static
    d_ref = copy.deepcopy(d_ref)
    d_ref.xfrc_applied[lay_ref.link_body[link], 2] = -PRESS_N
    for _ in range(200):
        servo_step_c(CFG, lay_ref, m_ref, d_ref, np.zeros(14))
    assert float(d_ref.xipos[lay_ref.link_body[link], 2]) == pytest.approx(z, abs=0.003)


def test_step_size_convergence(soft, soft_fine):
    """Halving dt (2 ms -> 1 ms) changes sinkage and a 0.8 s rollout's displacement by < 5%."""
    results = {}
    for name, bundle in (("coarse", soft), ("fine", soft_fine)):
        dt = bundle.cfg.sim.timestep
        n_settle = int(round(0.4 / dt))  # the blocks' time constant is 12 ms: at rest long before
        _, tr = bundle.run(np.zeros((n_settle, 14), np.float32))
        sink = START_Z - tr.com[-1, 2]
        n_move = int(round(0.8 / dt))
        _, tr = bundle.run(sidewinding_targets(n_move, dt))
        disp = np.linalg.norm(tr.com[-1, :2] - tr.com[0, :2])
        results[name] = (sink, disp)
    (s1, d1), (s2, d2) = results["coarse"], results["fine"]
    print(f"sinkage {s1:.5f} / {s2:.5f} m, displacement {d1:.4f} / {d2:.4f} m (dt 2 / 1 ms)")
    assert d1 > 0.1
    assert float(soft_fine.mx.opt.timestep) == pytest.approx(0.001)  # the fine model, same compiled chunk
    assert soft.runner._run._cache_size() == 1
    assert s1 == pytest.approx(s2, rel=0.05)
    assert d1 == pytest.approx(d2, rel=0.05)


def test_host_pool_fills_the_same_slots_as_the_device_pool(soft):
    """physics/host_pool.py is floor.Pool in numpy: on the resting straight robot it puts the
    same world cells into the same links' slots."""
    import mujoco

    from snake_mjx.physics.host_pool import HostPool

    state = soft.runner.init(soft.mx)
    m, d = soft.sim.mj_model, mujoco.MjData(soft.sim.mj_model)
    pool = HostPool(soft.sim.layout, soft.cfg.floor, soft.cfg.robot)
    mujoco.mj_kinematics(m, d)
    pool.update(m, d)
    active = np.asarray(state.pool.active)
    assert np.array_equal(pool.active, active) and active.sum() > 100
    cells_dev = np.asarray(state.pool.cell)
    for link in range(active.shape[0]):
        assert {tuple(c) for c in cells_dev[link][active[link]]} == {
            tuple(c) for c in (m.body_pos[soft.sim.layout.block_body[link]][pool.active[link], :2]
                               / soft.cfg.floor.cell_size).round().astype(int)}


def test_the_near_robot_floor_in_plain_mujoco_matches_the_full_field(motion_targets, reference_motion):
    """The fair CPU baseline's model (the near-robot floor, its pool as host code, in plain
    MuJoCo) passes the 2 s check against the full static field, and its pool never overflows."""
    from snake_mjx.physics.reference import motion_fidelity, run_targets_pool_c

    pools = []
    com, tac, *_ = run_targets_pool_c(ModelConfig(), motion_targets, pools)
    com_ref, tac_ref, *_ = reference_motion
    fid = motion_fidelity(com, tac, com_ref, tac_ref)
    print("near-robot floor in C against the full field:", fid)
    assert fid["com_deviation_over_path"] < 0.10
    assert fid["min_tactile_corr"] >= 0.9 and fid["max_mean_tactile_error"] < 0.10
    assert pools[0].overflow == 0 and pools[0].lost == 0 and pools[0].entered_in_contact == 0
