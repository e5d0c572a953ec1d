"""MJX's contact cap with its certificate (`physics.sim.pressing_contacts`,
`Simulator.cap_overflow`): above the most contacts that press at once it changes nothing but
the contacts' order, and at or below it the run is flagged and scored like a diverged one; and
the block slots' (`PoolState.lost`, `Simulator.slots_overflow`).

A 4-link robot with 12 block slots a link (56 candidate contacts) keeps the three programs
small. Its slots are too few for its gait (in 60 steps up to 25 cells touch a link), which the
slots' certificate flags; the cap's tests compare it with itself uncapped, so that does not
matter to them. The 15-link robot at the package's defaults is checked against plain MuJoCo in
tests/test_floor.py, which also asserts that neither the cap nor the slots drop anything there."""

import dataclasses
import warnings

import jax
import jax.numpy as jnp
import numpy as np
import pytest

from snake_mjx.config import FloorConfig, ModelConfig, RobotConfig
from snake_mjx.control.scripted import sidewinding_targets
from snake_mjx.physics.sim import Simulator, pressing_contacts, trace_of
from snake_mjx.rollout.loop import Carry, Rollout

STEPS = 60  # 0.12 s from the straight robot's first touch: its contacts settle and slide
BASE = ModelConfig(robot=RobotConfig(n_links=4), floor=FloorConfig(slots_per_link=12))


def _run(cap: int):
    """(sim, final state, StepTrace, contacts pressing after each step) of STEPS scripted steps."""
    cfg = dataclasses.replace(BASE, sim=dataclasses.replace(BASE.sim, max_contact_points=cap))
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", UserWarning)  # a cap this small warns on the soft floor
        sim = Simulator(cfg)
    mx = sim.model_for(sim.default_params)
    targets = jnp.asarray(sidewinding_targets(STEPS, cfg.sim.timestep, sim.layout.n_joints))

    def body(s, target):
        s = sim.step(mx, s, target)
        return s, (trace_of(sim, mx, s.data), pressing_contacts(s.data))

    state, (trace, pressing) = jax.jit(lambda s: jax.lax.scan(body, s, targets))(jax.jit(sim.init)(mx))
    return sim, state, trace, np.asarray(pressing)


@pytest.fixture(scope="module")
def uncapped():
    return _run(0)


def test_a_cap_above_the_pressing_contacts_changes_only_their_order(uncapped):
    sim, state, trace, pressing = uncapped
    candidates = state.data._impl.contact.dist.shape[0]
    peak = int(pressing.max())
    assert 0 < peak < candidates - 4  # room for a cap that binds and still drops nothing
    assert not sim.cap_binds and not bool(sim.cap_overflow(state))  # no cap, no overflow
    # but this robot's 12 slots a link are too few for its gait: flagged, the run scored as lost
    assert int(state.pool.lost) > 0 and bool(sim.slots_overflow(state)) and bool(sim.contact_overflow(state))
    cap = peak + 2
    capped_sim, capped, capped_trace, capped_pressing = _run(cap)
    assert capped_sim.cap_binds and capped.data._impl.contact.dist.shape[0] == cap < candidates
    assert int(capped.contact_peak) == int(capped_pressing.max())  # the state's peak is the steps' most
    assert abs(int(capped.contact_peak) - peak) <= 1  # a contact at its margin may round either way
    assert not bool(capped_sim.cap_overflow(capped))
    # The two programs hold the contacts in different orders and counts, so they sum the rows in
    # different orders. A chain lying on many contacts makes that a visible difference of the
    # trajectory, as large as the precision's own. Measured on this run: the same two programs in
    # float64 differ by 4.2e-5 m of the COM (so the gap is the 4-iteration solve's sensitivity to
    # the rows' order, not float32's round-off); float32 against
    # float64 by 2.7e-5 m uncapped and 4.1e-5 m capped (8.0e-5 m with the Schur complement formed
    # through the block coupling B); and by 1.7% of the peak support in one step. The tolerances
    # are about twice that band. How the support splits among
    # the links is nearly indeterminate (4 Newton iterations from a reordered sum land elsewhere in
    # that near-null space, up to 19% of one link's s_i in one step), so each link's signal is
    # compared over the run.
    np.testing.assert_allclose(capped_trace.com, trace.com, atol=1e-4)
    np.testing.assert_allclose(capped_trace.joint_pos, trace.joint_pos, atol=1e-4)
    weight = float(np.abs(trace.support_force).max())
    np.testing.assert_allclose(capped_trace.support_force, trace.support_force, atol=0.03 * weight)
    mean = np.asarray(trace.tactile).mean(0)
    print("per-link mean s_i, relative change", np.round(np.asarray(capped_trace.tactile).mean(0) / mean - 1, 4))
    np.testing.assert_allclose(np.asarray(capped_trace.tactile).mean(0), mean, rtol=0.02)


def test_a_cap_the_contacts_reach_is_flagged_and_scored_as_lost(uncapped):
    """Reached, the cap is flagged; the rollout's score counts it as diverged (f = inf) under
    the default cap_overflow, and under "scored" (runs of schema 7 and older) nothing is counted
    and the run is scored as simulated."""
    cap = int(uncapped[3].max()) - 10
    sim, capped, _, _ = _run(cap)
    assert int(capped.contact_peak) >= cap and bool(sim.cap_overflow(capped))
    link_com = capped.data.xipos[sim.layout.link_body]
    carry = Carry(capped, None, jnp.asarray(5.0), jnp.asarray(True), jnp.asarray(STEPS), link_com - 0.1)
    lost = Rollout(sim).finish(sim.model_for(sim.default_params), carry)
    assert bool(lost.contact_overflow) and bool(lost.diverged) and float(lost.f) == np.inf
    assert not bool(lost.nonfinite)  # lost at the cap, not a numerical divergence
    # as a run of schema 7 or older resumes: neither the cap nor the slots (which this small robot
    # overflows) counted
    scored_cfg = dataclasses.replace(sim.cfg, sim=dataclasses.replace(sim.cfg.sim, cap_overflow="scored"),
                                     floor=dataclasses.replace(sim.cfg.floor, slots_overflow="scored"))
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", UserWarning)
        scored_sim = Simulator(scored_cfg)
    assert scored_sim.cap_binds and not scored_sim.certifies
    kept = Rollout(scored_sim).finish(scored_sim.model_for(scored_sim.default_params), carry)
    assert not bool(kept.contact_overflow) and not bool(kept.diverged) and np.isfinite(float(kept.f))


def test_a_link_touched_by_more_cells_than_its_slots_is_flagged():
    """The block slots are a cap too: a link that more cells touch at rest than it has slots
    loses contacts with force (`PoolState.lost`), which the device pool and the host pool count
    alike and `Simulator.contact_overflow` flags under the default floor.slots_overflow (not
    under "scored", as runs of schema 8 and older resume; sim.cap_overflow is the cap's alone).
    Only the pool's update runs here (no physics step)."""
    import mujoco
    from mujoco import mjx

    from snake_mjx.physics.host_pool import HostPool
    from snake_mjx.physics.sim import SimState

    lost = {}
    for slots in (2, 12):
        cfg = dataclasses.replace(BASE, floor=dataclasses.replace(BASE.floor, slots_per_link=slots))
        sim = Simulator(cfg)
        mx = sim.model_for(sim.default_params)
        d, pool = jax.jit(lambda mx: sim.pool.update(mjx.kinematics(mx, mjx.make_data(mx)), sim.pool.init()))(mx)
        host = HostPool(sim.layout, cfg.floor, cfg.robot)
        m, d_host = sim.mj_model, mujoco.MjData(sim.mj_model)
        mujoco.mj_kinematics(m, d_host)
        host.update(m, d_host)
        assert host.lost == int(pool.lost)
        state = SimState(d, pool, jnp.zeros((), jnp.int32))
        lost[slots] = int(pool.lost), bool(sim.contact_overflow(state))
        scored = dataclasses.replace(cfg, floor=dataclasses.replace(cfg.floor, slots_overflow="scored"))
        assert not bool(Simulator(scored).contact_overflow(state))  # nothing counted
        cap_scored = dataclasses.replace(cfg, sim=dataclasses.replace(cfg.sim, cap_overflow="scored"))
        assert bool(Simulator(cap_scored).slots_overflow(state)) == (int(pool.lost) > 0)  # the cap's key alone
    print("cells touching a link beyond its slots, flagged:", lost)
    assert lost[2][0] > 0 and lost[2][1]
    assert lost[12] == (0, False)
