"""The tree's summing passes as products (snake_mjx/solver/treepass.py) and the smooth step's
functions built on them (snake_mjx/solver/smooth.py) against MJX's own level-by-level passes: on
a small model with every joint type, a body with two joints, a ball below a hinge, a free body
that is not a leaf and leaves with and without a dof; and on the soft floor's pressed state
(test_newton's)."""

import jax
import mujoco
import numpy as np
from mujoco import mjx

from snake_mjx.solver import smooth
from snake_mjx.solver.treepass import tree_passes

MIXED = """
<mujoco>
  <option gravity="0.3 -0.2 -9.81"/>
  <worldbody>
    <body name="floater" pos="0 0 1">
      <freejoint/>
      <geom type="capsule" size="0.05 0.2" mass="1.3"/>
      <body pos="0.3 0 0">
        <joint type="hinge" axis="0 0 1"/>
        <joint type="hinge" axis="0 1 0"/>
        <geom type="box" size="0.1 0.05 0.02" mass="0.7"/>
        <site pos="0.05 0.02 0" quat="0.9 0.1 0.3 0"/>
        <body pos="0.2 0.1 0">
          <joint type="ball"/>
          <geom type="sphere" size="0.06" mass="0.4"/>
          <body pos="0.1 0 0.1"><geom type="sphere" size="0.03" mass="0.2"/></body>
        </body>
      </body>
      <body pos="-0.3 0 0">
        <joint type="slide" axis="1 0 0" stiffness="3" damping="0.2"/>
        <geom type="sphere" size="0.05" mass="0.5"/>
      </body>
    </body>
    <body name="slider" pos="1 0 0">
      <joint type="slide" axis="0 0 1"/><geom type="sphere" size="0.1" mass="2"/>
    </body>
    <body name="pin" pos="0 1 0">
      <joint type="hinge" axis="1 0 0"/><geom type="capsule" size="0.02 0.1" mass="0.3"/>
    </body>
    <body name="fixed" pos="0 -1 0"><geom type="box" size="0.1 0.1 0.1" mass="1"/></body>
  </worldbody>
</mujoco>
"""

FIELDS = {  # MJX's function, ours, the fields they set
    "kinematics": (mjx.kinematics, smooth.body_kinematics,
                   ("qpos", "xanchor", "xaxis", "xpos", "xquat", "xmat", "xipos", "ximat", "geom_xpos",
                    "geom_xmat", "site_xpos", "site_xmat")),
    "com_pos": (mjx.com_pos, smooth.com_pos, ("subtree_com", "_impl.cinert", "cdof")),
    "crb": (mjx.crb, smooth.crb, ("_impl.crb", "_impl.M")),
    "com_vel": (mjx.com_vel, smooth.com_vel, ("cvel", "cdof_dot")),
    "fwd_velocity": (mjx.fwd_velocity, smooth.fwd_velocity, ("cvel", "cdof_dot", "qfrc_bias", "qfrc_passive")),
}


def _field(d, path):
    for name in path.split("."):
        d = getattr(d, name)
    return np.asarray(d)


def _compare(m, d, tree):
    """Each function of FIELDS, ours against MJX's, on the output of MJX's stages before it."""
    stages = {"kinematics": lambda m, d: d, "com_pos": mjx.kinematics,
              "crb": lambda m, d: mjx.com_pos(m, mjx.kinematics(m, d)),
              "com_vel": mjx.fwd_position, "fwd_velocity": mjx.fwd_position}
    for name, (theirs, ours, fields) in FIELDS.items():
        before = jax.jit(stages[name])(m, d)
        want, got = jax.jit(lambda m, d: (theirs(m, d), ours(m, d, tree)))(m, before)
        for path in fields:
            w, g = _field(want, path), _field(got, path)
            assert np.abs(w).max() > 0, (name, path)
            np.testing.assert_allclose(g, w, rtol=1e-5, atol=2e-5 * np.abs(w).max(), err_msg=f"{name} {path}")


def test_tree_split_of_a_mixed_model():
    mj = mujoco.MjModel.from_xml_string(MIXED)
    tree = tree_passes(mj)
    names = [mujoco.mj_id2name(mj, mujoco.mjtObj.mjOBJ_BODY, b) for b in tree.leaf_body]
    assert names == ["slider", "pin", "fixed"]  # world children without children, <= 1 dof
    assert list(tree.leaf_dof[:2]) == [mj.body_dofadr[tree.leaf_body[0]], mj.body_dofadr[tree.leaf_body[1]]]
    assert tree.leaf_dof[2] == -1
    # the ball's three dofs cross the velocity before the ball: the same row of dof_before
    ball = np.flatnonzero(mj.jnt_type == mujoco.mjtJoint.mjJNT_BALL)[0]
    rows = tree.dof_before[np.searchsorted(tree.tree_dof, mj.jnt_dofadr[ball] + np.arange(3))]
    assert (rows == rows[0]).all() and rows[0].sum() == 6 + 2  # the free joint's and the hinges'


def test_tree_passes_equal_mjx_passes_on_a_mixed_model():
    mj = mujoco.MjModel.from_xml_string(MIXED)
    m = mjx.put_model(mj)
    rng = np.random.default_rng(0)
    d = mjx.make_data(m)
    qpos = np.asarray(d.qpos) + 0.3 * rng.normal(size=mj.nq)
    qpos[3:7] /= np.linalg.norm(qpos[3:7])
    ball_adr = mj.jnt_qposadr[np.flatnonzero(mj.jnt_type == mujoco.mjtJoint.mjJNT_BALL)[0]]
    qpos[ball_adr:ball_adr + 4] /= np.linalg.norm(qpos[ball_adr:ball_adr + 4])
    d = d.replace(qpos=qpos.astype(np.float32), qvel=rng.normal(size=mj.nv).astype(np.float32))
    _compare(m, d, tree_passes(mj))


def test_tree_passes_equal_mjx_passes_on_the_soft_floor():
    import test_newton

    sim, m, d = test_newton._pressed()
    d = d.replace(qpos=d.qpos.at[sim.layout.joint_qpos].add(0.2))
    _compare(m, d, sim.arrow.tree)
    # the world and the robot's links (test_newton's N_LINKS); the blocks are leaves
    assert sim.arrow.tree.tree_body.size == 1 + test_newton.N_LINKS
