"""`python -m snake_mjx.render`: video and plots of a parameter set on a floor.

    python -m snake_mjx.render --params table1_soft --floor soft \\
        --duration 10 --out gait.mp4 [--gif] [--plot]

The rollout is the search's own (`Rollout.control_step` in a jitted scan) with the state kept
every video frame; frames are drawn by MuJoCo's renderer offscreen from the simulated model
itself, the near-robot blocks at their simulated heights, with a camera that follows the robot
and a caption of time, V and P so far. OpenGL: MUJOCO_GL if set, else EGL, else OSMesa (Debian
or Ubuntu: `apt-get install libosmesa6`; `make render-deps` does it).

--plot writes beside the video: <stem>_top_view.png (links from above, Figures 12-13 style),
<stem>_joints.png (joint targets and angles, CPG outputs), <stem>_tactile.png (the 15 s_i as a
heat map over time), <stem>_power.png (per-joint electrical power) and <stem>_trace.npz (the
data behind them).
"""

from __future__ import annotations

import snake_mjx  # noqa: F401  (XLA flags before jax)

import sys
from pathlib import Path

from snake_mjx import cli
from snake_mjx.viz.video import RenderError, choose_gl, render_video, rollout_frames, write_plots


def main(argv=None) -> int:
    p = cli.parser("python -m snake_mjx.render", __doc__)
    p.add_argument("--params", required=True, help="JSON file with the 10 keys of Table 1 (or a "
                                                   "search's best.json), or table1_soft / table1_hard")
    p.add_argument("--floor", choices=("soft", "hard"), required=True)
    p.add_argument("--duration", type=float, default=10.0, help="seconds (default 10)")
    p.add_argument("--no-feedback", action="store_true")
    p.add_argument("--seed", type=int, default=0, help="seed of the initial CPG perturbation")
    p.add_argument("--out", default="gait.mp4")
    p.add_argument("--gif", action="store_true", help="also write a GIF (10 frames/s)")
    p.add_argument("--plot", action="store_true", help="also write the plots (see above)")
    p.add_argument("--no-video", action="store_true", help="only the plots")
    p.add_argument("--fps", type=int, default=30)
    p.add_argument("--size", default="640x480", help="WIDTHxHEIGHT")
    a = p.parse_args(argv)
    if not a.no_video:
        try:
            choose_gl()  # first: the probe starts a subprocess, best done before JAX's threads
        except RenderError as e:
            print(f"error: {e}", file=sys.stderr)
            return 3
    import dataclasses

    from snake_mjx.config import ObjectiveConfig, SearchConfig
    from snake_mjx.control.params import ParamsError, load_params

    try:
        params = load_params(a.params)
        width, height = (int(x) for x in a.size.lower().split("x"))
        if not a.duration > 0 or a.fps < 1 or width < 16 or height < 16:
            raise ValueError
    except ParamsError as e:
        return cli.fail(str(e))
    except ValueError:
        return cli.fail("--duration must be positive, --fps >= 1 and --size like 640x480")
    out = Path(a.out)
    base = SearchConfig()
    cfg = dataclasses.replace(base, floor=dataclasses.replace(base.floor, kind=a.floor),
                              objective=ObjectiveConfig(duration=a.duration))
    frames, tr, score, ro, com0 = rollout_frames(cfg, params, seed=a.seed, feedback=not a.no_feedback,
                                                 fps=a.fps)
    title = (f"{Path(a.params).stem} on the {a.floor} floor, feedback {'off' if a.no_feedback else 'on'}: "
             f"f = {float(score.f):.1f}, V = {float(score.V):.3f} m/s, P = {float(score.P):.1f} W")
    print(title)
    written = []
    if not a.no_video:
        written += render_video(ro, frames, com0, out, width=width, height=height, fps=a.fps,
                                gif=a.gif)
    if a.plot:
        written += write_plots(tr, ro.dt, out.with_suffix(""), title)
    for f in written:
        print(f"wrote {f}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
