"""The arrow Newton solve (snake_mjx/solver/newton.py) and its constraint rows
(snake_mjx/solver/arrow.py) against MJX's dense ones, and the arrow step's smooth forces
(snake_mjx/solver/smooth.py) against MJX's, on a soft-floor state and on the hard floor."""

import copy
import dataclasses
import functools
import warnings

import jax
import jax.numpy as jnp
import numpy as np
import pytest
from mujoco import mjx
from mujoco.mjx._src import solver as mjx_solver
from mujoco.mjx._src import support

from snake_mjx.solver import arrow, linesearch, newton, smooth
from snake_mjx.perf import profile
from snake_mjx.config import ModelConfig, RobotConfig, SimConfig
from snake_mjx.physics.sim import Simulator, SimState

N_LINKS = 8  # the pressed state's robot (_pressed)


def assert_no_less_exact(error, reference_error, scale):
    """A float32 result's error from the float64 solve, `error`, against the reference
    implementation's on the same state: at most twice it, or float32 round-off (1e-6) of the
    solution's `scale`. The factor 2, since which of two float32 solves lands closer depends on the
    host's summation order (test_arrow_smooth_acceleration_as_accurate_as_mjx_solve_m); one policy
    for every such comparison here."""
    assert error <= max(2 * reference_error, 1e-6 * scale), (error, reference_error)


def _robot_dofs(sim):
    """Every dof but the floor's blocks: the robot's and its servo references' (the arrow split
    puts the references with the blocks, on the diagonal)."""
    return np.setdiff1d(np.arange(sim.mj_model.nv), sim.layout.block_dof.ravel())


def _pressed(condim: int = 3, slots_per_link: int = 12):
    """The straight robot at rest on the soft floor, with a random velocity on its dofs so that
    contacts slide and friction rows are active both ways. An 8-link robot (N_LINKS; the same
    12.3 kg), cap 160 and 12 block slots a link (nv 116, against the 15-link robot's 214 and the
    default 36 slots' 574) keep the programs small: MJX's passes cost compile time per body, and
    the arrow split, the rows and the solve are the same code at any number of links and blocks.
    The 15-link robot's arrow step (the default) is checked against plain MuJoCo in
    tests/test_floor.py and tests/test_rollout.py."""
    cfg = ModelConfig(robot=RobotConfig(n_links=N_LINKS), sim=SimConfig(max_contact_points=160, newton_hessian="arrow"))
    cfg = dataclasses.replace(cfg, floor=dataclasses.replace(cfg.floor, condim=condim, slots_per_link=slots_per_link))
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", UserWarning)  # the contact cap's warning
        sim = Simulator(cfg)
    mx = sim.model_for(sim.default_params)
    state = jax.jit(sim.init)(mx)
    d = state.data
    robot = _robot_dofs(sim)
    kick = np.random.default_rng(0).normal(0.0, 0.3, robot.size).astype(np.float32)
    d = d.replace(qvel=d.qvel.at[robot].add(kick))
    d, pool = jax.jit(sim.pool.update)(d, state.pool)
    return sim, jax.jit(sim.pool.place)(mx, pool), d


@pytest.fixture(scope="module")
def pressed():
    return _pressed()


def _dense_rows(m, d):
    """MJX's smooth dynamics with its own dense constraint rows (efc_J formed)."""
    return mjx.fwd_acceleration(m, mjx.fwd_actuation(m, mjx.fwd_velocity(m, mjx.fwd_position(m, d))))


def _directions(m, d, layout):
    d = _dense_rows(m, d)
    ctx = mjx_solver.Context.create(m, d, grad=False)
    grad = ctx.Ma - d.qfrc_smooth - ctx.qfrc_constraint
    jac = d._impl.efc_J
    hessian = support.full_m(m, d) + (jac.T * d._impl.efc_D * ctx.active) @ jac
    dense = jax.scipy.linalg.cho_solve(jax.scipy.linalg.cho_factor(hessian), grad)
    rows = arrow.split_rows(jac, layout)
    ours = [newton.arrow_hessian_solve(m, d, ctx.active, grad, layout, rows, how) for how in ("cholesky", "fused")]
    coupled = newton.arrow_hessian_solve(m, d, ctx.active, grad, layout._replace(blocks_exclusive=False), rows)
    return dense, ours + [coupled], ctx.active.sum(), hessian, grad


def test_applied_body_forces_as_mjx_accumulates_them(pressed):
    """smooth.xfrc_qfrc (O(nbody + nv), the arrow step's applied forces) equals MJX's per-body Jacobian
    sum (support.xfrc_accumulate) for random forces and torques on every body of a bent robot
    on the soft floor; the tests that tow and press the robot through xfrc_applied use it too."""
    sim, m, d = pressed
    d = d.replace(qpos=d.qpos.at[sim.layout.joint_qpos].add(0.2))
    wrench = jax.random.normal(jax.random.PRNGKey(1), d.xfrc_applied.shape)
    d = jax.jit(mjx.fwd_position)(m, d).replace(xfrc_applied=wrench)
    ours = jax.jit(lambda m, d: smooth.xfrc_qfrc(m, d, sim.arrow.tree))(m, d)
    mjx_own = jax.jit(support.xfrc_accumulate)(m, d)
    assert float(jnp.abs(mjx_own).max()) > 1.0
    np.testing.assert_allclose(np.asarray(ours), np.asarray(mjx_own), atol=1e-5 * float(jnp.abs(mjx_own).max()))


def test_arrow_smooth_acceleration_as_accurate_as_mjx_solve_m(pressed):
    """smooth.fwd_acceleration's qacc_smooth = M^-1 qfrc_smooth in the arrow split (one dense
    Cholesky of the robot's part, a division per block: arrow.solve_mass) against MJX's tree
    factorisation (factor_m, solve_m) and the float64 solve, on a bent robot: as close to the
    float64 solve as MJX's to a factor 2, as the direction's and Euler's tests ask, at the robot's
    dofs and at the blocks' (M's robot part is ill-conditioned,
    test_arrow_euler_as_accurate_as_mjx_euler). Which of the two float32 solves is closer depends
    on the host's summation order: on an AVX2-only AMD EPYC host the arrow's error at the robot's
    dofs was 1.18x MJX's (1.8e-3 and 1.5e-3 against a largest |qacc| of 9.8; equal at the
    blocks'), hence a factor 2, not 1."""
    sim, m, d = pressed
    blocks = sim.layout.block_dof.ravel()  # their springs and dampers at rest cancel gravity: push them
    block_qpos = np.asarray(m.jnt_qposadr)[np.asarray(m.dof_jntid)[blocks]]
    push = jax.random.normal(jax.random.PRNGKey(3), (2, blocks.size)) * jnp.array([[1e-3], [1e-2]])
    d = d.replace(qpos=d.qpos.at[sim.layout.joint_qpos].add(0.2).at[block_qpos].add(push[0]),
                  qvel=d.qvel.at[blocks].add(push[1]))
    d = jax.jit(lambda m, d: mjx.fwd_actuation(m, mjx.fwd_velocity(m, mjx.fwd_position(m, d))))(m, d)
    reference, ours = jax.jit(lambda m, d: (mjx.fwd_acceleration(m, d),
                                            smooth.fwd_acceleration(m, d, sim.arrow)))(m, d)
    np.testing.assert_allclose(ours.qfrc_smooth, reference.qfrc_smooth, rtol=1e-6,
                               atol=1e-6 * float(jnp.abs(reference.qfrc_smooth).max()))
    exact = np.linalg.solve(np.asarray(support.full_m(m, d), np.float64), np.asarray(reference.qfrc_smooth, np.float64))
    for dofs in (_robot_dofs(sim), blocks):
        assert np.abs(exact[dofs]).max() > 1e-2  # both parts accelerate
        error_mjx, error_arrow = (np.abs(np.asarray(x.qacc_smooth, np.float64)[dofs] - exact[dofs]).max()
                                  for x in (reference, ours))
        assert_no_less_exact(error_arrow, error_mjx, np.abs(exact[dofs]).max())


def test_arrow_direction_equals_dense_cholesky(pressed):
    """The arrow solve's direction against MJX's dense Cholesky of all nv dofs, with the Schur
    complement solved by cho_solve and by cholesky_kernel's fused kernel (schur_solve "fused",
    Pallas's interpreter on the CPU), and formed in the row groups' space (the floor's blocks are
    exclusive) and through the block coupling B (what a model whose blocks are not gets): the same
    direction to float round-off."""
    sim, m, d = pressed
    assert sim.arrow.blocks_exclusive
    dense, (ours, fused, coupled), n_active, hessian, grad = jax.jit(lambda m, d: _directions(m, d, sim.arrow))(m, d)
    assert n_active > 100  # the robot presses many blocks: the block part of H is not trivial
    dense, ours, fused, coupled = np.asarray(dense), np.asarray(ours), np.asarray(fused), np.asarray(coupled)
    assert np.linalg.norm(fused - ours) <= 1e-4 * np.linalg.norm(ours)
    assert np.linalg.norm(coupled - ours) <= 1e-4 * np.linalg.norm(ours)
    assert np.all(np.isfinite(ours))
    assert np.linalg.norm(ours - dense) <= 1e-3 * np.linalg.norm(dense)
    # against the float64 solve of the same (float32) system, the arrow solve is no less exact
    exact = np.linalg.solve(np.asarray(hessian, np.float64), np.asarray(grad, np.float64))
    err_arrow, err_dense = (np.linalg.norm(x - exact) for x in (ours, dense))
    assert_no_less_exact(err_arrow, err_dense, np.linalg.norm(exact))
    blocks = sim.layout.block_dof.ravel()  # the floor's blocks, not the servo references
    assert np.linalg.norm(dense[blocks]) > 0.1 * np.linalg.norm(dense)  # blocks take part


@pytest.mark.parametrize("condim", [3, 6])
def test_arrow_constraint_rows_equal_mjx(pressed, condim):
    """arrow.constraint_rows (contact Jacobians over the robot's dofs and the block's one) gives
    MJX's make_constraint rows: the same efc_D, aref, pos, margin, and efc_J in the arrow split;
    and ArrowJacobian's J @ v and J.T @ f (what MJX's solver functions form during the arrow
    solve) equal the dense efc_J's products for random v and f. Condim 6 adds the contacts'
    rotational rows (torsional and rolling friction; condim 4's torsional row alone is the same
    code with one rotational frame row: experiments/rows_exactness.py --condim 4)."""
    sim, m, d = pressed if condim == 3 else _pressed(condim)
    dense, (ours, rows) = jax.jit(lambda m, d: (mjx.fwd_position(m, d),
                                                smooth.fwd_position(m, d, sim.arrow)))(m, d)
    jac = dense._impl.efc_J
    assert int(jnp.count_nonzero(jac[:, sim.layout.block_dof.ravel()])) > 100  # rows reach blocks
    for name in ("efc_D", "efc_aref", "efc_pos", "efc_margin", "efc_frictionloss"):
        want, got = (np.asarray(getattr(x._impl, name)) for x in (dense, ours))
        np.testing.assert_allclose(got, want, rtol=1e-4, atol=1e-5 * max(1.0, np.abs(want).max()), err_msg=name)
    split = arrow.split_rows(jac, sim.arrow)
    scale = float(jnp.abs(jac).max())
    assert rows.jac_robot_t.shape == split.jac_robot_t.shape == (sim.arrow.robot_dof.size, jac.shape[0])
    np.testing.assert_allclose(rows.jac_robot_t, split.jac_robot_t, atol=1e-5 * scale)
    np.testing.assert_allclose(rows.value, split.value, atol=1e-5 * scale)
    touches = np.asarray(split.value) != 0
    np.testing.assert_array_equal(np.asarray(rows.block)[touches], np.asarray(split.block)[touches])
    # the direction sums a contact's rows before it scatters them into the blocks
    # (arrow.row_groups): each group's rows touch its first row's block, and nothing else does
    groups = arrow.row_groups(ours, jac.shape[0])
    assert groups.spans and groups.n_single > 0  # contacts, and servo and limit rows before them
    block, touched = np.asarray(split.block), touches
    start = groups.n_single
    for count, each in groups.spans:
        span = slice(start, start + count * each)
        contact_block = np.where(touched[span], block[span], -1).reshape(count, each)
        assert np.all((contact_block == contact_block.max(1, keepdims=True)) | (contact_block == -1))
        start += count * each
    assert start == jac.shape[0]
    x = jax.random.normal(jax.random.PRNGKey(4), (jac.shape[0],))
    summed = jax.ops.segment_sum(groups.sum(x * split.value), groups.first(split.block), sim.arrow.block_dof.size)
    np.testing.assert_allclose(summed, jax.ops.segment_sum(x * split.value, split.block, sim.arrow.block_dof.size),
                               atol=1e-5 * float(jnp.abs(split.value).max()))
    op = arrow.ArrowJacobian(rows, sim.arrow)
    grouped = op._replace(groups=groups)  # J^T f's block part summed a contact at a time
    v, f = (jax.random.normal(key, (n,)) for key, n in zip(jax.random.split(jax.random.PRNGKey(2)), jac.shape[::-1]))
    for got, want in ((op @ v, jac @ v), (op.T @ f, jac.T @ f), (grouped.T @ f, jac.T @ f)):
        np.testing.assert_allclose(np.asarray(got), np.asarray(want), atol=1e-5 * float(jnp.abs(want).max()))


def _profile_step(sim, m, d):
    """`bench --profile`'s stages after the pool's (the pool is placed already), composed."""
    state, rows = SimState(d, None, jnp.zeros((), jnp.int32)), None
    for _, stage in profile.profile_stages(sim, m)[1:]:
        m, state, rows = stage(m, state, rows)
    return state.data


def test_arrow_step_equals_mjx_step(pressed):
    """The arrow step against `mjx.step`, from the init's zero warm start (the smooth start
    wins) and from MJX's solution as the warm start (which should win), and the profile's stages (which
    must time this step) composed against the arrow step."""
    sim, m, d = pressed
    three = jax.jit(lambda m, d: (mjx.step(m, d), newton.step(m, d, sim.arrow), _profile_step(sim, m, d)))
    for start in ("zero warm start", "solution as warm start"):
        reference, ours, profiled = three(m, d)
        for field in ("qpos", "qvel", "qacc"):
            np.testing.assert_allclose(getattr(profiled, field), getattr(ours, field), rtol=1e-5, atol=1e-6)
        scale = np.linalg.norm(np.asarray(reference.qacc))
        assert np.linalg.norm(np.asarray(ours.qacc - reference.qacc)) <= 1e-4 * scale, start
        np.testing.assert_allclose(ours.qpos, reference.qpos, atol=1e-6)
        assert ours._impl.efc_J.shape == (reference._impl.efc_J.shape[0], 0)  # never formed (Simulator.init)
        np.testing.assert_allclose(ours.qfrc_constraint, reference.qfrc_constraint,
                                   atol=1e-4 * float(jnp.abs(reference.qfrc_constraint).max()))
        d = d.replace(qacc_warmstart=reference.qacc)


def test_arrow_step_equals_mjx_step_on_the_hard_floor():
    """On the hard floor the arrow split's diagonal is the servo references alone (no blocks):
    the arrow step from a sliding, bent robot on the plane against `mjx.step`, to the soft test's
    tolerances, over 20 steps with ground contacts active."""
    cfg = ModelConfig(robot=RobotConfig(n_links=N_LINKS))
    cfg = dataclasses.replace(cfg, floor=dataclasses.replace(cfg.floor, kind="hard"))
    sim = Simulator(cfg)
    assert sim.arrow.robot_dof.size == 6 + (N_LINKS - 1)
    assert np.array_equal(sim.arrow.block_dof, np.sort(sim.layout.servo_ref_dof))
    m = sim.model_for(sim.default_params)
    d = jax.jit(sim.init)(m).data
    robot = _robot_dofs(sim)
    kick = np.random.default_rng(1).normal(0.0, 0.3, robot.size).astype(np.float32)
    d = d.replace(qpos=d.qpos.at[sim.layout.joint_qpos].add(0.3), qvel=d.qvel.at[robot].add(kick))
    two = jax.jit(lambda m, d: (mjx.step(m, d), newton.step(m, d, sim.arrow)))
    for _ in range(20):
        reference, ours = two(m, d)
        assert int(reference._impl.ncon) > 0 and np.asarray(reference._impl.efc_force).any()
        scale = np.linalg.norm(np.asarray(reference.qacc))
        assert np.linalg.norm(np.asarray(ours.qacc - reference.qacc)) <= 1e-4 * scale
        np.testing.assert_allclose(ours.qpos, reference.qpos, atol=1e-6)
        d = reference


def test_arrow_euler_as_accurate_as_mjx_euler(pressed):
    """The damped Euler update alone, on one forward state, against the float64 solve of
    (M + dt diag(damping)) qacc = qfrc: the block dofs' damping (the floor's dampers) and the
    robot's must both enter. The robot's part is ill-conditioned (cond ~1.6e7 with 15 links), so
    in float32 neither MJX's tree factorisation nor the arrow's Cholesky is exact; the arrow
    update must be as close to the float64 one as MJX's, to a factor 2 as the direction's test
    (on the 15-link 36-slot state it was ~9x closer; on this 8-link state both are at float32
    round-off, 3.0e-6 and 2.8e-6 of the largest qvel 0.98, MJX's the closer)."""
    sim, m, d = pressed
    assert np.any(np.asarray(m.dof_damping)[sim.arrow.block_dof] > 0)
    d = jax.jit(mjx.forward)(m, d)
    reference, ours = jax.jit(lambda m, d: (mjx.euler(m, d), newton.euler(m, d, sim.arrow)))(m, d)
    dt = float(m.opt.timestep)
    damped = np.asarray(support.full_m(m, d), np.float64) + np.diag(dt * np.asarray(m.dof_damping, np.float64))
    qfrc = np.asarray(d.qfrc_smooth, np.float64) + np.asarray(d.qfrc_constraint, np.float64)
    exact = np.asarray(d.qvel, np.float64) + dt * np.linalg.solve(damped, qfrc)
    error_mjx, error_arrow = (np.abs(np.asarray(x.qvel, np.float64) - exact).max() for x in (reference, ours))
    assert_no_less_exact(error_arrow, error_mjx, np.abs(exact).max())
    np.testing.assert_allclose(ours.qpos, reference.qpos, atol=1e-6)


def test_arrow_layout_rejects_coupled_dofs(pressed):
    sim, _, _ = pressed
    # a robot joint's dof is coupled to the chain through M: not a block dof
    with pytest.raises(ValueError, match="world child"):
        arrow.arrow_layout(sim.mj_model, np.append(sim.layout.block_dof.ravel(),
                                                   sim.layout.joint_dof[0]))
    with pytest.raises(ValueError, match="lie in"):
        arrow.arrow_layout(sim.mj_model, [sim.mj_model.nv])
    blocks = sim.layout.block_dof.ravel()
    block_geoms = np.flatnonzero(np.isin(sim.mj_model.geom_bodyid, sim.layout.block_body.ravel()))
    colliding = copy.deepcopy(sim.mj_model)  # a block that collides automatically with others
    colliding.geom_contype[block_geoms[0]] = 1
    with pytest.raises(ValueError, match="explicit"):
        arrow.arrow_layout(colliding, blocks)
    paired = copy.deepcopy(sim.mj_model)  # a contact pair of two blocks
    paired.pair_geom1[0], paired.pair_geom2[0] = block_geoms[0], block_geoms[1]
    with pytest.raises(ValueError, match="two block geoms"):
        arrow.arrow_layout(paired, blocks)
    assert arrow.arrow_layout(sim.mj_model, blocks).blocks_exclusive  # the model itself passes
    # a block sphere paired with a second link, and a limited block slide: two row groups can then
    # touch one block, and the direction keeps the block coupling
    own_pair = np.flatnonzero(sim.mj_model.pair_geom1 == block_geoms[0])[0]
    other_link = next(p for p in range(sim.mj_model.npair)
                      if sim.mj_model.pair_geom2[p] != sim.mj_model.pair_geom2[own_pair])
    shared = copy.deepcopy(sim.mj_model)
    shared.pair_geom1[other_link] = block_geoms[0]
    limited = copy.deepcopy(sim.mj_model)
    limited.jnt_limited[sim.mj_model.dof_jntid[sim.mj_model.body_dofadr[sim.mj_model.geom_bodyid[block_geoms[0]]]]] = 1
    for model in (shared, limited):
        counts = arrow.groups_per_block(model, blocks)
        assert counts.max() == 2 and np.sum(counts == 2) == 1
        assert not arrow.arrow_layout(model, blocks).blocks_exclusive
    # the Simulator's split: the servo references are block dofs too (each servo's tendon touches
    # its reference alone among them), leaving the robot's own dofs dense (free joint and hinges)
    assert sim.arrow.robot_dof.size == 6 + (N_LINKS - 1)
    assert set(sim.layout.servo_ref_dof) <= set(sim.arrow.block_dof)
    ref_joint = np.asarray(sim.mj_model.dof_jntid)[sim.layout.servo_ref_dof]
    first_servo = sim.mj_model.tendon_adr[sim.layout.servo_tendon[0]]  # its wraps: joint, reference
    two_refs = copy.deepcopy(sim.mj_model)  # a servo tendon through two references
    assert two_refs.wrap_objid[first_servo + 1] == ref_joint[0]
    two_refs.wrap_objid[first_servo] = ref_joint[1]
    with pytest.raises(ValueError, match="two block joints"):
        arrow.arrow_layout(two_refs, sim.arrow.block_dof)
    arrow.arrow_layout(two_refs, blocks)  # with the references dense, nothing is wrong
    heavy = copy.deepcopy(sim.mj_model)  # tendon armature couples a reference through M
    heavy.tendon_armature[sim.layout.servo_tendon[0]] = 0.1
    with pytest.raises(ValueError, match="armature"):
        arrow.arrow_layout(heavy, sim.arrow.block_dof)


def test_arrow_runs_only_where_it_applies():
    assert SimConfig().uses_arrow()  # the default, on both floors
    assert not SimConfig(solver="CG").uses_arrow()
    assert not SimConfig(cone="elliptic").uses_arrow()
    assert not SimConfig(newton_hessian="dense").uses_arrow()
    with pytest.raises(ValueError, match="newton_hessian"):
        SimConfig(newton_hessian="sparse")
    with pytest.raises(ValueError, match="solver_loop"):
        SimConfig(solver_loop="unroll")
    with pytest.raises(ValueError, match="line_search"):
        SimConfig(line_search="bisect")


def test_auto_solver_choices_follow_the_backend(pressed):
    """"auto" (the default) runs the unrolled loop, the exact line search in one kernel and the
    fused Schur solve on the GPU, where they were measured fastest, and MJX's own loops and jax.scipy's
    Cholesky elsewhere; explicit choices stay; the Simulator holds the choices that run (the
    tests' CPU: MJX's)."""
    auto = SimConfig()
    assert (auto.solver_loop, auto.line_search, auto.schur_solve) == ("auto", "auto", "auto")
    gpu, cpu, tpu = (auto.resolved(b) for b in ("gpu", "cpu", "tpu"))
    assert (gpu.solver_loop, gpu.line_search, gpu.schur_solve) == ("unrolled", "exact_fused", "fused")
    assert ((cpu.solver_loop, cpu.line_search, cpu.schur_solve) == ("while", "zoom", "cholesky")
            == (tpu.solver_loop, tpu.line_search, tpu.schur_solve))
    assert SimConfig(line_search="exact").resolved("cpu").line_search == "exact"
    assert SimConfig(solver_loop="while").resolved("gpu").solver_loop == "while"
    assert SimConfig(schur_solve="cholesky").resolved("gpu").schur_solve == "cholesky"
    with pytest.raises(ValueError, match="schur_solve"):
        SimConfig(schur_solve="lu")
    sim = pressed[0]
    assert (sim.cfg.sim.solver_loop, sim.cfg.sim.line_search, sim.cfg.sim.schur_solve) == ("while", "zoom", "cholesky")
    with pytest.raises(ValueError, match="loop"):  # the solve itself takes resolved choices only
        newton.solve(None, None, None, None, "auto")


def test_masked_loop_runs_a_batched_while_loop_exactly():
    """`newton._masked_loop` (solver_loop = "unrolled") against `lax.while_loop` under `vmap`:
    members that stop before the first iteration, after some, and at the cap give the same
    values; and the line-search patch puts MJX's loop back when it is done."""
    cap = 6

    def cond(c):
        return (c["i"] < cap) & (c["x"] < c["limit"])

    def body(c):
        return {**c, "i": c["i"] + 1, "x": 1.5 * c["x"] + jnp.sin(c["x"])}

    start = {"i": jnp.zeros(4, jnp.int32), "x": jnp.ones(4), "limit": jnp.array([0.5, 3.0, 9.0, 1e9])}
    want = jax.jit(jax.vmap(lambda c: jax.lax.while_loop(cond, body, c)))(start)
    got = jax.jit(jax.vmap(lambda c: newton._masked_loop(cond, body, c, cap)))(start)
    np.testing.assert_array_equal(got["i"], want["i"])
    assert set(np.asarray(want["i"]).tolist()) == {0, 2, 5, cap}  # 0, some, the cap
    np.testing.assert_array_equal(got["x"], want["x"])
    original = mjx_solver._while_loop_scan
    with newton._unrolled_linesearch():
        assert mjx_solver._while_loop_scan is newton._masked_loop
    assert mjx_solver._while_loop_scan is original


def test_unrolled_solver_loops_give_the_same_solve(pressed):
    """`solver_loop = "unrolled"` (both of MJX's loops as straight-line masked copies; the line
    search's alone, "unrolled_linesearch", is the same patch) against MJX's loops, on one pressed
    state: the same iterates, so the same qacc and constraint forces to float round-off (the
    programs fuse differently)."""
    sim, m, d = pressed
    d, rows = jax.jit(lambda m, d: smooth.smooth_dynamics(m, d, sim.arrow))(m, d)
    want, got = jax.jit(lambda m, d, rows: [newton.solve(m, d, sim.arrow, rows, loop)
                                            for loop in ("while", "unrolled")])(m, d, rows)
    assert np.abs(np.asarray(want.qfrc_constraint)).max() > 1.0  # the floor pushes
    np.testing.assert_allclose(got.qacc, want.qacc, atol=1e-5 * float(jnp.abs(want.qacc).max()))
    np.testing.assert_allclose(got.qfrc_constraint, want.qfrc_constraint,
                               atol=1e-5 * float(jnp.abs(want.qfrc_constraint).max()))
    with pytest.raises(ValueError, match="loop"):
        newton.solve(m, d, sim.arrow, rows, "for")


def test_exact_line_search_gives_the_zoom_s_solve(pressed):
    """`line_search = "exact"` (linesearch.exact_linesearch: the line's minimum from one sort of
    the rows' breakpoints) and "exact_fused" (that search in one kernel) against MJX's zoom,
    on one pressed state with the servo's friction-loss rows and hundreds of contacts: the first
    line search's step and cost, and the whole solve's qacc and constraint forces (MJX's zoom
    stops within its tolerance of the same minimum)."""
    sim, m, d = pressed
    d, rows = jax.jit(lambda m, d: smooth.smooth_dynamics(m, d, sim.arrow))(m, d)

    def first_searches(m, d, rows):
        d = d.replace(_impl=d._impl.replace(efc_J=arrow.ArrowJacobian(rows, sim.arrow)))
        ctx = newton._update_gradient(m, d, mjx_solver.Context.create(m, d, grad=False), sim.arrow, rows)
        ctx = ctx.replace(search=-ctx.Mgrad)
        steps = []
        for search in (mjx_solver._linesearch, linesearch.exact_linesearch,
                       functools.partial(linesearch.exact_linesearch, fused=True)):
            moved = mjx_solver._update_constraint(m, d, search(m, d, ctx))
            alpha = jnp.dot(moved.qacc - ctx.qacc, ctx.search) / jnp.dot(ctx.search, ctx.search)
            steps.append((alpha, moved.cost))
        return ctx.cost, steps, [newton.solve(m, d, sim.arrow, rows, "while", ls)
                                 for ls in ("zoom", "exact", "exact_fused")]

    start_cost, ((alpha_zoom, cost_zoom), (alpha_exact, cost_exact), (alpha_fused, cost_fused)), \
        (zoom, exact, fused) = jax.jit(first_searches)(m, d, rows)
    assert float(cost_zoom) < 0.9 * float(start_cost)  # the search moves: a real step
    assert float(alpha_exact) == pytest.approx(float(alpha_zoom), rel=1e-3)
    assert float(cost_exact) <= float(cost_zoom) + 1e-6 * abs(float(cost_zoom))
    assert np.abs(np.asarray(zoom.qfrc_constraint)).max() > 1.0  # the floor pushes
    # 3e-5: on the 12-slot state one block's acceleration differs by 1.1e-5 of the largest (3.8e-5
    # of its own), the zoom's stopping tolerance, not an error of the exact search
    np.testing.assert_allclose(exact.qacc, zoom.qacc, atol=3e-5 * float(jnp.abs(zoom.qacc).max()))
    np.testing.assert_allclose(exact.qfrc_constraint, zoom.qfrc_constraint,
                               atol=1e-5 * float(jnp.abs(zoom.qfrc_constraint).max()))
    # the same search in one kernel (Pallas's interpreter here): the same step and solve to round-off
    assert float(alpha_fused) == pytest.approx(float(alpha_exact), rel=1e-5)
    assert float(cost_fused) == pytest.approx(float(cost_exact), rel=1e-6)
    np.testing.assert_allclose(fused.qacc, exact.qacc, atol=1e-5 * float(jnp.abs(exact.qacc).max()))
    np.testing.assert_allclose(fused.qfrc_constraint, exact.qfrc_constraint,
                               atol=1e-5 * float(jnp.abs(exact.qfrc_constraint).max()))
    with pytest.raises(ValueError, match="line_search"):
        newton.solve(m, d, sim.arrow, rows, "while", "bisect")
