"""The batched rollout and its on-device fitness, and the hard-floor CPG rollout against plain
MuJoCo (1 s in float32, 2 s in float64)."""

import jax
import jax.numpy as jnp
import numpy as np
import pytest

from snake_mjx.config import CPGConfig, FloorConfig, ModelConfig, ObjectiveConfig, SimConfig
from snake_mjx.optim.ga import GENE_HIGH, GENE_LOW
from snake_mjx.physics.reference import Diverged, planar_path_length, planar_separation, servo_step_c
from snake_mjx.rollout.reference import cpg_rollout_c
from snake_mjx.rollout.loop import Rollout
from snake_mjx.physics.sim import Simulator
from conftest import SHORT_ROBOT
from test_cpg import load_params

DURATION = 1.0


@pytest.fixture(scope="module")
def hard_rollout(hard):
    """The 15-link robot's 1 s rollout on the hard floor, one compiled program: the open-loop
    single individual with its trace, which the numpy recomputation and plain MuJoCo check."""
    ro = Rollout(hard.sim, objective=ObjectiveConfig(duration=DURATION))
    ro.trace_nofb_jit = jax.jit(lambda p, k: ro.single(p, k, feedback=False, trace=True))
    return ro


@pytest.fixture(scope="module")
def short_rollout():
    """The batch mechanics (alone against inside a batch, determinism, segments, the feedback
    switch) on conftest's SHORT_ROBOT on the hard floor: the same Rollout code at any length, at
    about a third of the 15-link robot's compile time. Seven programs: the single individual,
    the batch of 8 open and closed loop, and the four segment programs."""
    sim = Simulator(ModelConfig(robot=SHORT_ROBOT, floor=FloorConfig(kind="hard")))
    ro = Rollout(sim, objective=ObjectiveConfig(duration=DURATION))
    ro.single_nofb_jit = jax.jit(lambda p, k: ro.single(p, k, feedback=False))
    # feedback static, as the search compiles it (optim/engine.py): a traced switch would save a
    # compile but is another program, and on the hard floor another program is another draw (its
    # Table 1 score moved 7% open loop after 1 s; docs/design.md, "Known limits of the model")
    ro.population_jit = jax.jit(lambda p, k: ro.population(p, k, feedback=True))
    ro.population_nofb_jit = jax.jit(lambda p, k: ro.population(p, k, feedback=False))
    return ro


def numpy_work(obj: ObjectiveConfig, torque, dt: float) -> float:
    """W of Eqs. 7-8 in float64 numpy from a torque trace (T, n_joints): the on-device W's check."""
    return float(np.sum(np.abs(obj.supply_voltage * obj.current_per_torque * np.asarray(torque, np.float64))) * dt)


def random_params(key, n):
    return GENE_LOW + (GENE_HIGH - GENE_LOW) * jax.random.uniform(key, (n, 10))


def test_individual_alone_equals_inside_batch_and_is_deterministic(short_rollout):
    """Feedback is cut here: on the hard floor the per-link contact forces of a rigid chain on a
    plane are nearly indeterminate, and with feedback on the closed loop amplifies the rounding
    differences between a batch of 1 and of 8 (on the 15-link robot one individual's f differed
    by 24% after 1 s, another by 4e-5). Without feedback the same programs agree to float tolerance."""
    params = random_params(jax.random.PRNGKey(1), 8).at[3].set(load_params("hard"))
    keys = jax.random.split(jax.random.PRNGKey(2), 8)
    batch = short_rollout.population_nofb_jit(params, keys)
    alone = short_rollout.single_nofb_jit(params[3], keys[3])
    assert np.isfinite(batch.f).all() and not batch.diverged.any()
    assert float(alone.f) == pytest.approx(float(batch.f[3]), rel=1e-4)
    assert float(alone.V) == pytest.approx(float(batch.V[3]), rel=1e-4)
    again = short_rollout.population_nofb_jit(params, keys)
    np.testing.assert_array_equal(np.asarray(again.f), np.asarray(batch.f))
    with_feedback = short_rollout.population_jit(params, keys)  # deterministic with feedback too
    np.testing.assert_array_equal(np.asarray(short_rollout.population_jit(params, keys).f),
                                  np.asarray(with_feedback.f))
    # different individuals really score differently
    assert np.unique(np.asarray(batch.f)).size == 8


def test_population_in_segments_equals_one_call(short_rollout):
    """The segmented population (evaluate's progress reports) runs the same steps in the same
    order whatever the segment length, with the callback told each step count (settling
    included, so the first segment ends inside it): segments of 250 steps (250, 250, 125) and of
    125 give bit-identical Scores (the segment programs differ only in their trip count;
    measured equal at 125, 250, 500 and the whole 625), the second run from the programs the
    first compiled (its last segment's, and its start and finish). Against
    `population`'s single device call the programs differ, and the hard floor's contact forces
    amplify their rounding (as the test above says of batch sizes): on the 15-link robot the
    Table 1 individual's f differed by 1.2e-4 on one host and 4.4e-3 on another (V by 7.0e-3;
    random individuals up to 30%), so one call is matched to 3e-2, which still catches a lost segment or a power
    integral restarted at a segment's start (each moves W or |d| by about half)."""
    params = random_params(jax.random.PRNGKey(1), 8).at[3].set(load_params("hard"))
    keys = jax.random.split(jax.random.PRNGKey(2), 8)
    n = short_rollout.n_settle + short_rollout.n_steps
    assert short_rollout.n_settle == 125 and n == 625  # 0.25 s of settling, then 1 s at dt 2 ms
    seen = []
    parts = short_rollout.population_in_segments(params, keys, feedback=False, segment_steps=250,
                                                on_segment=lambda done, total: seen.append((done, total)))
    assert seen == [(250, n), (500, n), (n, n)]
    assert np.isfinite(parts.f).all() and not parts.diverged.any()
    compiled = len(short_rollout._segment_programs)
    fifths = short_rollout.population_in_segments(params, keys, feedback=False, segment_steps=125)
    assert len(short_rollout._segment_programs) == compiled == 4  # start, 250, 125, finish
    whole = short_rollout.population_nofb_jit(params, keys)
    for field in ("f", "V", "P", "W", "displacement"):
        np.testing.assert_array_equal(np.asarray(getattr(parts, field)), np.asarray(getattr(fifths, field)))
        assert float(getattr(parts, field)[3]) == pytest.approx(float(getattr(whole, field)[3]), rel=3e-2)
    with pytest.raises(ValueError, match="segment_steps"):
        short_rollout.population_in_segments(params, keys, segment_steps=0)


def test_work_and_speed_match_numpy_recomputation_from_traces(hard_rollout):
    """W, P, V and f against numpy from the recorded torque and COM traces (Eqs. 7-8); the
    open-loop program, which the traces do not depend on."""
    score, tr = hard_rollout.trace_nofb_jit(jnp.asarray(load_params("hard")), jax.random.PRNGKey(0))
    obj, dt = hard_rollout.objective, hard_rollout.dt
    tau = np.asarray(tr.torque, np.float64)
    W = numpy_work(obj, tau, dt)
    assert W > 1.0
    assert float(score.W) == pytest.approx(W, rel=0.005)
    assert float(score.P) == pytest.approx(W / DURATION, rel=0.005)
    com = np.asarray(tr.com, np.float64)
    start = np.asarray(score.com_start, np.float64)
    V = np.linalg.norm(com[-1, :2] - start[:2]) / DURATION
    assert V > 1e-3
    assert float(score.V) == pytest.approx(V, rel=0.005)
    assert float(score.f) == pytest.approx(obj.A / V + obj.B * W / DURATION, rel=0.005)
    assert np.abs(tau).max() <= 8.4 * (1 + 1e-5)


def test_hard_floor_cpg_rollout_matches_plain_mujoco(hard, hard_rollout):
    """1 s of the CPG-driven rollout (Table 1 hard parameters) in MJX and in plain MuJoCo (C),
    the CPG open loop (see the test above for why feedback is cut on the hard floor).

    The package's float32 program, 4 Newton iterations: at 2 s it is 0.21 m from C on a 0.57 m
    path, the gait's chaos growing float32's rounding and the two solvers' unconverged iterates
    (the test below runs the full 2 s in float64 to convergence, and says how it grows).
    """
    ro = hard_rollout
    assert ro.objective.duration == 1.0
    params, key = jnp.asarray(load_params("hard")), jax.random.PRNGKey(0)
    score, tr = ro.trace_nofb_jit(params, key)
    com_c, tau_c, com0_c = cpg_rollout_c(hard.cfg, hard.sim.mj_model, hard.sim.layout, params, key,
                                         CPGConfig(), ro.n_settle, ro.n_steps, feedback=False)
    path = planar_path_length(com_c)
    assert path > 0.05
    assert planar_separation(tr.com, com_c).max() < 0.10 * path
    np.testing.assert_allclose(np.asarray(score.com_start), com0_c, atol=1e-4)


def test_hard_floor_cpg_rollout_matches_plain_mujoco_for_2_s_in_float64():
    """2 s of the hard-floor CPG rollout: MJX and plain MuJoCo (C) on the same model, both in
    float64 with Newton run to convergence (50 iterations, tolerance 1e-14; C's Newton converges
    within 7), the Table 1 hard parameters open loop. Measured: 1.8e-7 m apart after 2 s on a
    0.43 m path, so this asks for 1e-3 of the path (the float32 test above: 10%).

    What the float32 test above cannot reach, and why: the gait is chaotic. In C alone (float64,
    0.41 m path), params scaled by 1 + 2^-23 (one float32 ulp) move the COM 2.2e-6 m by 1 s and
    1.4e-2 m by 2 s, a perturbation growing e-fold every ~0.14 s. Float32 rounds every state each
    step; with converged solves MJX stays within 8e-6 m of C for 0.5 s and is 0.13 m off by 2 s
    (0.69 m path). At the package's 4 Newton iterations 21% of C's steps stop at the cap, and
    MJX's and C's unconverged iterates differ (1.2e-4 m after 0.1 s even in float64).
    experiments/hard_floor_chaos.py measures all of these."""
    with jax.enable_x64(True):
        cfg = ModelConfig(floor=FloorConfig(kind="hard"),
                          sim=SimConfig(iterations=50, ls_iterations=30, tolerance=1e-14))
        sim = Simulator(cfg)
        ro = Rollout(sim, objective=ObjectiveConfig(duration=2.0))
        params, key = jnp.asarray(load_params("hard"), jnp.float64), jax.random.PRNGKey(0)
        score, tr = jax.jit(lambda p, k: ro.single(p, k, feedback=False, trace=True))(params, key)
        assert tr.com.dtype == jnp.float64
        com_c, tau_c, com0_c = cpg_rollout_c(cfg, sim.mj_model, sim.layout, params, key, CPGConfig(),
                                             ro.n_settle, ro.n_steps, feedback=False)
    np.testing.assert_allclose(np.asarray(score.com_start), com0_c, atol=1e-9)  # measured 1.9e-16
    path = planar_path_length(com_c)
    assert path > 0.2
    assert planar_separation(tr.com, com_c).max() < 1e-3 * path
    # measured 1.0e-3 N m at most (of 8.4), W to 1e-7
    np.testing.assert_allclose(np.asarray(tr.torque), tau_c, atol=1e-3 * np.abs(tau_c).max())
    assert float(score.W) == pytest.approx(numpy_work(ro.objective, tau_c, ro.dt), rel=1e-5)


def test_plain_mujoco_reset_is_an_error_not_a_restart(hard):
    """MuJoCo resets a simulation whose acceleration is not finite and carries on from the
    start; the C reference must stop there (a check_in_c run that restarted from the origin
    was measured as 2.2 m of travel), and a healthy step must pass."""
    import mujoco

    m, lay = hard.sim.mj_model, hard.sim.layout
    d = mujoco.MjData(m)
    servo_step_c(hard.cfg, lay, m, d, np.zeros(lay.n_joints))  # finite: no error
    d.qpos[lay.root_qpos] = np.nan  # the base's x
    with pytest.raises(Diverged, match="unstable"):
        servo_step_c(hard.cfg, lay, m, d, np.zeros(lay.n_joints))


def test_feedback_off_ignores_sensor_weights(short_rollout):
    """Two individuals that differ only in their sensor weights, in the batch of 8 that the tests
    above compiled (six random ones beside them)."""
    base = jnp.asarray(load_params("soft"))
    other = base.at[6:].set(jnp.array([0.2, -0.2, 0.15, -0.1]))
    params = random_params(jax.random.PRNGKey(3), 8).at[0].set(base).at[1].set(other)
    keys = jnp.stack([jax.random.PRNGKey(0)] * 8)
    off = short_rollout.population_nofb_jit(params, keys)
    np.testing.assert_array_equal(np.asarray(off.f[0]), np.asarray(off.f[1]))
    on = short_rollout.population_jit(params, keys)
    assert float(on.f[0]) != float(on.f[1])  # with feedback the weights do matter


def test_diverged_simulation_is_flagged_not_scored():
    from snake_mjx.rollout.objective import score

    obj = ObjectiveConfig(duration=1.0)
    s = score(jnp.zeros(3), jnp.array([jnp.nan, 0.0, 0.0]), jnp.array(5.0), jnp.array(False), obj)
    assert bool(s.diverged) and float(s.f) == np.inf
    s = score(jnp.zeros(3), jnp.array([0.3, 0.4, 0.0]), jnp.array(5.0), jnp.array(False), obj)
    assert float(s.V) == pytest.approx(0.5) and float(s.f) == pytest.approx(100 / 0.5 + 5.0)
