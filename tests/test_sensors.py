"""The tactile sensors: a known force pressed on a link reads back as s_i; an axial one reads ~0.

The robot's head is fixed 0.3 m above a hard floor (no floor contact), gravity is off, and a small
free sphere is pushed against one link by a constant external force; after 0.3 s (before the
sphere, balanced on a round surface, starts to roll off) the contact force
equals the push (the servos hold the chain: 20 N at 0.18 m is well under their 8.4 N m).
"""

import jax
import jax.numpy as jnp
import mujoco
import numpy as np
import pytest
from mujoco import mjx

from snake_mjx.config import FloorConfig, ModelConfig
from snake_mjx.physics.model import build_mjcf, initial_link_centres, make_layout
from snake_mjx.physics.sensors import link_frame_force, tactile

CFG = ModelConfig(floor=FloorConfig(kind="hard"))
PUSH = 20.0  # N
# The probe has a contact pair with each of these links whichever it pushes, so that every probe
# model has the same structure and `settle` compiles once (a pair is a static model field).
PROBED_LINKS = (0, 2)


def _probe_model(link: int, probe_pos, push_dir):
    assert link in PROBED_LINKS
    xml = build_mjcf(CFG).replace('<freejoint name="root"/>', "")
    x0, _, z0 = initial_link_centres(CFG)[0]
    xml = xml.replace(f'<body name="link_0" pos="{x0} 0 {z0}">', f'<body name="link_0" pos="{x0} 0 {z0 + 0.3}">')
    probe = (f'    <body name="probe" pos="{probe_pos[0]} {probe_pos[1]} {probe_pos[2] + 0.3}"><freejoint/>'
             '<geom name="probe" type="sphere" size="0.02" mass="0.1"/></body>\n  </worldbody>')
    xml = xml.replace("  </worldbody>", probe, 1)
    pairs = "".join(f'    <pair geom1="probe" geom2="capsule_{k}" condim="3"/>\n' for k in PROBED_LINKS)
    xml = xml.replace("  </contact>", pairs + "  </contact>")
    xml = xml.replace('gravity="0 0 -9.81"', 'gravity="0 0 0"')
    m = mujoco.MjModel.from_xml_string(xml)
    lay = make_layout(m, CFG)
    probe_body = mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_BODY, "probe")
    mx = mjx.put_model(m, impl="jax")
    d = mjx.make_data(mx)
    d = d.replace(xfrc_applied=d.xfrc_applied.at[probe_body, :3].set(PUSH * jnp.asarray(push_dir)))
    return mx, d, lay


@pytest.fixture(scope="module")
def settle():
    """150 steps of MJX, compiled once for every probe model (PROBED_LINKS)."""

    @jax.jit
    def run(mx, d):
        d = jax.lax.scan(lambda d, _: (mjx.step(mx, d), None), d, None, length=150)[0]
        return d

    return run


def test_radial_push_reads_back(settle):
    link = 2  # near the fixed head, so the servos hold the chain against the push
    centre = initial_link_centres(CFG)[link]
    r = CFG.robot.radius + 0.02
    # a push from above and from the side: both radial, in the link's z and y directions
    for offset, push in (((0, 0, r), (0, 0, -1.0)), ((0, r, 0), (0, -1.0, 0))):
        mx, d, lay = _probe_model(link, centre + np.array(offset), push)
        d = settle(mx, d)
        s = np.asarray(tactile(mx, d, lay))
        assert s[link] == pytest.approx(PUSH, rel=0.02)
        others = np.delete(s, link)
        assert np.abs(others).max() < 1e-6


def test_axial_push_reads_zero(settle):
    head = initial_link_centres(CFG)[0]
    tip = head[0] + CFG.robot.joint_spacing / 2
    mx, d, lay = _probe_model(0, (tip + 0.02, 0.0, head[2]), (-1.0, 0.0, 0.0))
    d = settle(mx, d)
    assert settle._cache_size() == 1  # the radial test's program (PROBED_LINKS), if it ran first
    f = np.asarray(link_frame_force(mx, d, lay))[0]
    assert abs(f[0]) == pytest.approx(PUSH, rel=0.02)  # the force is there, along the axis
    # ~0: what remains (3% seen) is the probe starting to slide off the rounded cap
    assert float(tactile(mx, d, lay)[0]) < 0.05 * PUSH
