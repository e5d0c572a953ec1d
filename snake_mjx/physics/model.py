"""MJCF builder: the paper's snake robot (Sec. 2.1) on the soft or the hard floor (Sec. 2.2).

The robot lies along +x with link 0 (the head) in front; joint i joins link i and link i+1,
even joints pitch (about the link's y axis) and odd joints yaw (about its z axis), Sec. 2.1.1.
Each link is a capsule from joint to joint, so the 15 links make one smooth 1.35 m tube.

Collisions come only from explicit `<pair>` lists (every geom has contype = conaffinity = 0):
MJX's automatic pair search is O(nbody^2) in Python and its constraint Jacobian is dense, so
the soft floor is a pool of block slots near the robot (`snake_mjx.physics.floor`), each slot
paired with one link. `Layout` records the indices that the JAX side needs.
"""

from __future__ import annotations

import dataclasses

import mujoco
import numpy as np

from snake_mjx.config import GRAVITY, ModelConfig

PARK_HEIGHT = -1.0  # m: an unused block slot waits here, far below any robot geom.


@dataclasses.dataclass(frozen=True)
class Layout:
    """Static indices into the compiled model (numpy, never traced)."""

    n_links: int
    floor_kind: str
    link_body: np.ndarray  # (n_links,) body id of each link
    link_geom: np.ndarray  # (n_links,) capsule geom id of each link
    link_half_length: np.ndarray  # (n_links, 2) segment extent (+x end, -x end) in link frame
    root_qpos: int  # qpos address of the free joint
    root_dof: int
    joint_qpos: np.ndarray  # (n_joints,)
    joint_dof: np.ndarray  # (n_joints,)
    servo_ref_dof: np.ndarray  # (n_joints,) dof of each servo's velocity reference
    servo_tendon: np.ndarray  # (n_joints,) fixed tendon joint - reference
    # soft floor only (empty for the hard floor)
    block_qpos: np.ndarray  # (n_links, slots) qpos address of each block slide joint
    block_dof: np.ndarray  # (n_links, slots)
    block_body: np.ndarray  # (n_links, slots)
    block_joint: np.ndarray  # (n_links, slots)
    floor_pairs: np.ndarray  # (npair,) pair ids of robot-floor contacts
    block_rest_z: float  # resting height of a block sphere's centre

    @property
    def n_joints(self) -> int:
        return self.n_links - 1

    @property
    def slots_per_link(self) -> int:
        return self.block_qpos.shape[1] if self.block_qpos.size else 0


def _fmt(v) -> str:
    return " ".join(f"{float(x):.9g}" for x in np.atleast_1d(v))


def link_segment_extent(cfg: ModelConfig) -> np.ndarray:
    """(n_links, 2) x-coordinates (front, back) of each capsule's segment in its link frame.

    Middle links run joint to joint; the end links are shortened by one radius so that the
    tube's rounded ends sit exactly at the robot's 1.35 m length.
    """
    r, h = cfg.robot.radius, cfg.robot.joint_spacing / 2
    ext = np.tile([h, -h], (cfg.robot.n_links, 1)).astype(float)
    ext[0, 0] = h - r
    ext[-1, 1] = -(h - r)
    return ext


def initial_link_centres(cfg: ModelConfig) -> np.ndarray:
    """Link centres of the straight robot at rest, centred on the origin, touching the floor."""
    n, s = cfg.robot.n_links, cfg.robot.joint_spacing
    x = (np.arange(n)[::-1] - (n - 1) / 2) * s
    z = cfg.floor.surface_height + cfg.robot.radius
    return np.stack([x, np.zeros(n), np.full(n, z)], axis=1)


def options_xml(cfg: ModelConfig) -> list[str]:
    """Compiler, numerics and visual settings shared by every model of this project."""
    sim = cfg.sim
    out = [
        '  <compiler angle="degree" autolimits="true"/>',
        f'  <option timestep="{sim.timestep}" integrator="Euler" solver="{sim.solver}" '
        f'iterations="{sim.iterations}" ls_iterations="{sim.ls_iterations}" '
        f'tolerance="{sim.tolerance}" cone="{sim.cone}" gravity="0 0 {-GRAVITY}"/>',
    ]
    if sim.max_contact_points > 0:
        out.append(
            f'  <custom><numeric name="max_contact_points" data="{sim.max_contact_points}"/></custom>'
        )
    out.append('  <visual><global offwidth="1280" offheight="720"/></visual>')
    return out


def robot_xml(cfg: ModelConfig, capsule_attrs: str = "") -> list[str]:
    """Worldbody lines for the servo references and the robot chain (head first)."""
    rob, servo = cfg.robot, cfg.servo
    ext = link_segment_extent(cfg)
    x0, _, z0 = initial_link_centres(cfg)[0]
    rng = rob.joint_range_deg
    out = []
    # Servo velocity references: heavy hinges, one per joint, away from everything.
    for j in range(rob.n_joints):
        out.append(
            f'    <body name="servo_ref_{j}" pos="0 0 -5"><joint name="servo_ref_{j}" type="hinge" '
            f'axis="0 0 1" armature="{servo.reference_armature}"/>'
            '<inertial pos="0 0 0" mass="1" diaginertia="1 1 1"/></body>'
        )
    indent = "    "
    for i in range(rob.n_links):
        pos = f"{x0} 0 {z0}" if i == 0 else f"{-rob.joint_spacing} 0 0"
        out.append(f'{indent}<body name="link_{i}" pos="{pos}">')
        if i == 0:
            out.append(f'{indent}  <freejoint name="root"/>')
        else:
            j = i - 1
            axis = "0 1 0" if j % 2 == 0 else "0 0 1"
            out.append(
                f'{indent}  <joint name="joint_{j}" type="hinge" pos="{rob.joint_spacing / 2} 0 0" '
                f'axis="{axis}" range="{-rng} {rng}"/>'
            )
        rgba = "0.2 0.4 0.8 1" if i % 2 == 0 else "0.25 0.5 0.9 1"
        out.append(
            f'{indent}  <geom name="capsule_{i}" type="capsule" size="{rob.radius}" '
            f'fromto="{ext[i, 0]} 0 0 {ext[i, 1]} 0 0" mass="{rob.link_mass}" rgba="{rgba}" '
            f"{capsule_attrs}/>"
        )
        out.append(f'{indent}  <site name="tactile_{i}" pos="0 0 0" size="0.005"/>')
        indent += "  "
    for i in range(rob.n_links):
        indent = indent[:-2]
        out.append(f"{indent}</body>")
    return out


def servo_tendons_xml(cfg: ModelConfig) -> list[str]:
    """The torque-bounded velocity servos (see ServoConfig) as fixed tendons."""
    rob, servo = cfg.robot, cfg.servo
    out = ["  <tendon>"]
    for j in range(rob.n_joints):
        out.append(
            f'    <fixed name="servo_{j}" frictionloss="{rob.max_torque}" '
            f'solreffriction="{servo.constraint_timeconst} 1">'
            f'<joint joint="joint_{j}" coef="1"/><joint joint="servo_ref_{j}" coef="-1"/></fixed>'
        )
    out.append("  </tendon>")
    return out


def block_body_xml(cfg: ModelConfig, name: str, pos) -> str:
    """One floor block (Sec. 2.2, Figure 4): a sphere on a vertical spring-damper slide joint.

    The spring reference makes the joint rest at q = 0 under gravity, so the block's body
    position is the sphere centre at rest (top of the floor L = 0.06 m above z = 0).
    """
    floor = cfg.floor
    k, c, m = floor.spring_constant, floor.damping, floor.block_mass
    springref = m * GRAVITY / k
    return (
        f'    <body name="block_{name}" pos="{_fmt(pos)}">'
        f'<joint name="block_{name}" type="slide" axis="0 0 1" stiffness="{k:.9g}" '
        f'damping="{c:.9g}" springref="{springref:.9g}"/>'
        f'<geom name="sphere_{name}" type="sphere" size="{floor.sphere_radius}" mass="{m}" '
        'rgba="0.85 0.75 0.55 1"/></body>'
    )


def ground_xml(cfg: ModelConfig) -> str:
    """The rigid ground under the soft floor (FloorConfig.ground_height): it only stops the
    robot, the blocks pass through it (no pair, no contype)."""
    return (f'    <geom name="ground" type="plane" size="0 0 0.05" pos="0 0 {_fmt(cfg.floor.ground_height)}" '
            'rgba="0.3 0.3 0.32 1"/>')


def pair_friction(cfg: ModelConfig) -> str:
    fr = max(cfg.robot.friction, cfg.floor.friction)  # MuJoCo combines geom frictions by max
    floor = cfg.floor
    return _fmt([fr, fr, floor.torsional_friction, floor.rolling_friction, floor.rolling_friction])


def build_mjcf(cfg: ModelConfig) -> str:
    """MJCF text for the robot on `cfg.floor.kind` (near-robot block pool on the soft floor)."""
    floor, n = cfg.floor, cfg.robot.n_links
    friction, condim = pair_friction(cfg), cfg.floor.condim
    out = ['<mujoco model="snake_mjx">', *options_xml(cfg)]
    out.append('  <default><geom contype="0" conaffinity="0"/></default>')
    out.append("  <worldbody>")
    out.append('    <light pos="0 0 3" dir="0 0 -1" directional="true"/>')
    if floor.kind == "hard":
        # Sec. 5.1: the same surface with no vertical motion; its top at the soft floor's rest
        # height so that both floors start the robot at the same place.
        out.append(
            f'    <geom name="floor" type="plane" size="0 0 0.05" pos="0 0 {floor.surface_height}" '
            'rgba="0.6 0.6 0.65 1"/>'
        )
    else:
        out.append(ground_xml(cfg))
        for i in range(n):
            for s in range(floor.slots_per_link):
                out.append(block_body_xml(cfg, f"{i}_{s}", (0, 0, PARK_HEIGHT)))
    out += robot_xml(cfg)
    out.append("  </worldbody>")
    out += servo_tendons_xml(cfg)
    out.append("  <contact>")
    if floor.kind == "hard":
        for i in range(n):
            out.append(
                f'    <pair geom1="floor" geom2="capsule_{i}" condim="{condim}" friction="{friction}"/>'
            )
    else:
        for i in range(n):
            for s in range(floor.slots_per_link):
                out.append(
                    f'    <pair geom1="sphere_{i}_{s}" geom2="capsule_{i}" condim="{condim}" '
                    f'friction="{friction}"/>'
                )
        for i in range(n):  # after the block pairs, whose order the pool relies on
            out.append(
                f'    <pair geom1="ground" geom2="capsule_{i}" condim="{condim}" friction="{friction}"/>'
            )
    out.append("  </contact>")
    out.append("</mujoco>")
    return "\n".join(out)


def build_model(cfg: ModelConfig) -> tuple[mujoco.MjModel, Layout]:
    """Compile the MJCF for `cfg` and record the indices the simulation needs."""
    m = mujoco.MjModel.from_xml_string(build_mjcf(cfg))
    return m, make_layout(m, cfg)


def make_layout(m: mujoco.MjModel, cfg: ModelConfig) -> Layout:
    n, nj = cfg.robot.n_links, cfg.robot.n_joints
    name = lambda kind, s: mujoco.mj_name2id(m, kind, s)  # noqa: E731
    OBJ = mujoco.mjtObj
    link_body = np.array([name(OBJ.mjOBJ_BODY, f"link_{i}") for i in range(n)])
    link_geom = np.array([name(OBJ.mjOBJ_GEOM, f"capsule_{i}") for i in range(n)])
    joints = np.array([name(OBJ.mjOBJ_JOINT, f"joint_{j}") for j in range(nj)])
    refs = np.array([name(OBJ.mjOBJ_JOINT, f"servo_ref_{j}") for j in range(nj)])
    tendons = np.array([name(OBJ.mjOBJ_TENDON, f"servo_{j}") for j in range(nj)])
    root = name(OBJ.mjOBJ_JOINT, "root")
    if cfg.floor.kind == "soft":
        S = cfg.floor.slots_per_link
        bj = np.array(
            [[name(OBJ.mjOBJ_JOINT, f"block_{i}_{s}") for s in range(S)] for i in range(n)]
        )
        bb = m.jnt_bodyid[bj]
        block_qpos, block_dof = m.jnt_qposadr[bj], m.jnt_dofadr[bj]
    else:
        bj = bb = block_qpos = block_dof = np.zeros((n, 0), dtype=int)
    return Layout(
        n_links=n,
        floor_kind=cfg.floor.kind,
        link_body=link_body,
        link_geom=link_geom,
        link_half_length=link_segment_extent(cfg),
        root_qpos=int(m.jnt_qposadr[root]),
        root_dof=int(m.jnt_dofadr[root]),
        joint_qpos=m.jnt_qposadr[joints],
        joint_dof=m.jnt_dofadr[joints],
        servo_ref_dof=m.jnt_dofadr[refs],
        servo_tendon=tendons,
        block_qpos=block_qpos,
        block_dof=block_dof,
        block_body=bb,
        block_joint=bj,
        floor_pairs=np.arange(m.npair),
        block_rest_z=cfg.floor.surface_height - cfg.floor.sphere_radius,
    )
