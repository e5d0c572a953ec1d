"""Video of a gait: a traced rollout kept every frame, drawn by MuJoCo's offscreen renderer.

The rollout is the search's own (`Rollout.control_step` in a jitted scan) with the state kept
every video frame; frames are drawn from the simulated model itself, the near-robot blocks at
their simulated heights, with a camera that follows the robot and a caption of time, V and P so
far. OpenGL: MUJOCO_GL if set, else EGL, else OSMesa.
"""

from __future__ import annotations

import os
import subprocess
import sys
from pathlib import Path
from typing import NamedTuple

import numpy as np

GL_BACKENDS = ("egl", "osmesa")
_PROBE = ("import mujoco; m = mujoco.MjModel.from_xml_string('<mujoco><worldbody><geom size=\".1\"/>"
          "</worldbody></mujoco>'); r = mujoco.Renderer(m, 8, 8); d = mujoco.MjData(m); "
          "mujoco.mj_forward(m, d); r.update_scene(d); r.render()")


class RenderError(RuntimeError):
    """Rendering cannot work on this machine (the message says what to install)."""


def choose_gl() -> str:
    """The first offscreen OpenGL backend that renders here: MUJOCO_GL if set, else EGL, else
    OSMesa. Each candidate is tried in a subprocess, because a failed OpenGL initialisation
    cannot be undone in-process; the answer is kept in MUJOCO_GL for later calls."""
    if os.environ.get("MUJOCO_GL"):
        return os.environ["MUJOCO_GL"].lower()
    for gl in GL_BACKENDS:
        env = dict(os.environ, MUJOCO_GL=gl, PYOPENGL_PLATFORM=gl)
        r = subprocess.run([sys.executable, "-c", _PROBE], env=env, capture_output=True, timeout=120)
        if r.returncode == 0:
            os.environ["MUJOCO_GL"] = gl
            return gl
    raise RenderError("no offscreen OpenGL works here: neither EGL (a GPU driver's libEGL) nor "
                      "OSMesa; install OSMesa with `apt-get install libosmesa6` (Debian/Ubuntu) "
                      "or set MUJOCO_GL")


def gl_context(gl: str, width: int, height: int):
    """A current OpenGL context of backend `gl` (independent of which mujoco imported first)."""
    os.environ.setdefault("PYOPENGL_PLATFORM", gl)
    if gl == "egl":
        from mujoco.egl import GLContext
    elif gl == "osmesa":
        from mujoco.osmesa import GLContext
    elif gl == "glfw":
        from mujoco.glfw import GLContext
    else:
        raise RenderError(f"unknown MUJOCO_GL={gl!r}: use egl, osmesa or glfw")
    ctx = GLContext(width, height)
    ctx.make_current()
    return ctx


class Frames(NamedTuple):
    """The state every video frame (leading axis: frame)."""

    time: np.ndarray  # (n,) s since t = 0
    qpos: np.ndarray  # (n, nq)
    block_pos: np.ndarray  # (n, n_links, S, 3) or (n, 0)
    com: np.ndarray  # (n, 3)
    work: np.ndarray  # (n,) J so far


def rollout_frames(cfg, params, *, seed: int = 0, feedback: bool = True, fps: int = 30):
    """(Frames, Trace (every step), Score, Rollout) of one traced rollout of `params`."""
    import jax
    import jax.numpy as jnp

    from snake_mjx.rollout.loop import Rollout
    from snake_mjx.physics.sim import Simulator, robot_com

    ro = Rollout(Simulator(cfg.model), cfg.cpg, cfg.objective)
    per_frame = max(1, int(round(1.0 / (fps * ro.dt))))
    n_frames = ro.n_steps // per_frame

    def shot(mx, c):
        pool = c.sim.pool
        blocks = pool.block_pos if pool is not None else jnp.zeros((0,))
        return c.sim.data.qpos, blocks, robot_com(ro.sim.layout, mx, c.sim.data), c.work

    def run(p, key):  # the whole T in the rollout's one scan: the same Score as single()
        score, shots, tr = ro.snapshots(p, key, per_frame, shot, feedback=feedback, trace=True)
        return score, shots, tr, score.com_start

    score, shots, tr, com0 = jax.device_get(jax.jit(run)(jnp.asarray(params), jax.random.PRNGKey(seed)))
    qpos, blocks, com, work = (np.asarray(x) for x in shots)
    t = (np.arange(n_frames) + 1) * per_frame * ro.dt
    return Frames(t, qpos, blocks, com, work), tr, score, ro, np.asarray(com0)


def render_video(ro, frames: Frames, com0: np.ndarray, path: Path, *, width=640, height=480,
                 fps=30, gif=False, title="") -> list[Path]:
    """Draw every frame with MuJoCo's renderer; write MP4 (and GIF). Returns the files."""
    gl = choose_gl()
    import imageio.v2 as imageio
    import mujoco
    from PIL import Image, ImageDraw

    m = ro.sim.mj_model
    lay = ro.sim.layout
    d = mujoco.MjData(m)
    m.vis.global_.offwidth = max(m.vis.global_.offwidth, width)
    m.vis.global_.offheight = max(m.vis.global_.offheight, height)
    ctx = gl_context(gl, width, height)
    con = mujoco.MjrContext(m, mujoco.mjtFontScale.mjFONTSCALE_100)
    mujoco.mjr_setBuffer(mujoco.mjtFramebuffer.mjFB_OFFSCREEN, con)
    scene, opt = mujoco.MjvScene(m, maxgeom=4000), mujoco.MjvOption()
    viewport = mujoco.MjrRect(0, 0, width, height)
    cam = mujoco.MjvCamera()
    cam.type = mujoco.mjtCamera.mjCAMERA_FREE
    cam.distance, cam.elevation, cam.azimuth = 1.6, -35.0, 135.0
    block_body = np.asarray(lay.block_body).ravel() if ro.sim.pool is not None else None
    rgb = np.zeros((height, width, 3), np.uint8)
    images = []
    floor = ro.sim.cfg.floor
    # the mattress: a slab whose top sits 3/4 of a sphere below the resting surface, so that the
    # spheres stick out at rest and sink into it where the robot presses
    slab_top = floor.surface_height - 0.75 * floor.sphere_diameter
    for i in range(len(frames.time)):
        d.qpos[:] = frames.qpos[i]
        if block_body is not None:
            pos = frames.block_pos[i].reshape(-1, 3).copy()
            pos[pos[:, 2] < 0, 2] = -100.0  # idle slots (parked below the floor): out of sight
            m.body_pos[block_body] = pos
        mujoco.mj_kinematics(m, d)
        cam.lookat[:] = frames.com[i]
        mujoco.mjv_updateScene(m, d, opt, None, cam, mujoco.mjtCatBit.mjCAT_ALL, scene)
        if block_body is not None and scene.ngeom < scene.maxgeom:
            mujoco.mjv_initGeom(scene.geoms[scene.ngeom], mujoco.mjtGeom.mjGEOM_BOX,
                                np.array([4.0, 4.0, 0.01]),
                                np.array([frames.com[i][0], frames.com[i][1], slab_top - 0.01]),
                                np.eye(3).ravel(), np.array([0.62, 0.58, 0.52, 1.0], np.float32))
            scene.ngeom += 1
        mujoco.mjr_render(viewport, scene, con)
        mujoco.mjr_readPixels(rgb, None, viewport, con)
        img = Image.fromarray(np.flipud(rgb))
        t = frames.time[i]
        V = np.linalg.norm((frames.com[i] - com0)[:2]) / t
        P = frames.work[i] / t
        caption = f"t = {t:5.2f} s   V = {V:.3f} m/s   P = {P:6.2f} W"
        draw = ImageDraw.Draw(img)
        for k, text in enumerate([caption] + ([title] if title else [])):
            draw.text((9, 9 + 14 * k), text, fill=(0, 0, 0))
            draw.text((8, 8 + 14 * k), text, fill=(255, 255, 255))
        images.append(np.asarray(img))
    con.free()
    ctx.free()
    path.parent.mkdir(parents=True, exist_ok=True)
    written = [path]
    imageio.mimwrite(path, images, fps=fps, macro_block_size=8)
    if gif:
        gif_path = path.with_suffix(".gif")
        imageio.mimwrite(gif_path, images[:: max(1, fps // 10)], duration=1000 * max(1, fps // 10) / fps, loop=0)
        written.append(gif_path)
    return written


def write_plots(tr, dt: float, stem: Path, title: str = "") -> list[Path]:
    """The four figures of --plot and the npz of the data behind them."""
    from snake_mjx.viz import plots

    link_pos = np.asarray(tr.link_pos)
    t = (np.arange(link_pos.shape[0]) + 1) * dt
    files = []
    path = stem.with_name(stem.name + "_trace.npz")
    np.savez_compressed(path, time=t, link_pos=link_pos, joint_target=tr.joint_target,
                        joint_pos=tr.joint_pos, cpg_output=tr.cpg_output, tactile=tr.tactile,
                        torque=tr.torque, power=tr.power)
    files.append(path)
    p = stem.with_name(stem.name + "_top_view.png")
    plots.top_view(link_pos, dt, p, title)
    files.append(p)
    files += plots.signals(t, np.asarray(tr.joint_target), np.asarray(tr.joint_pos),
                           np.asarray(tr.cpg_output), np.asarray(tr.tactile), np.asarray(tr.torque),
                           stem, title)
    return files
