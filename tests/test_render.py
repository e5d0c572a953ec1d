"""Video and plots of a gait, on the hard floor, 1 s, CPU."""

from __future__ import annotations

import dataclasses

import imageio.v2 as imageio
import jax
import jax.numpy as jnp
import numpy as np
import pytest

from snake_mjx.config import ObjectiveConfig, SearchConfig, SimConfig
from snake_mjx.control.params import load_params
from snake_mjx.viz.video import render_video, rollout_frames, write_plots

PARAMS = "table1_hard"
FPS = 10


@pytest.fixture(scope="module")
def gait():
    # MJX's own step (newton_hessian "dense"), not the default arrow step: the render's program
    # (Rollout.snapshots) and Rollout.single's then give the same bits, and the plot test below
    # can ask the render's trace to be the rollout's own. The arrow step's float round-off differs
    # between the two programs from the first step (1.5e-7 m), and the hard floor's chaos grows
    # that to 2 cm of a link's position in 1 s (f 772.7 against 772.3 on a CPU).
    cfg = dataclasses.replace(SearchConfig(), objective=ObjectiveConfig(duration=1.0),
                              sim=SimConfig(newton_hessian="dense"))
    params = load_params(PARAMS)
    return cfg, params, rollout_frames(cfg, params, seed=0, fps=FPS)


def test_video_has_the_expected_frames_and_they_move(gait, tmp_path):
    cfg, params, (frames, tr, score, ro, com0) = gait
    assert len(frames.time) == FPS  # 1 s at 10 frames/s
    path = tmp_path / "gait.mp4"
    written = render_video(ro, frames, com0, path, width=160, height=120, fps=FPS, gif=True)
    assert written == [path, path.with_suffix(".gif")]
    video = np.stack(list(imageio.mimread(path, memtest=False)))
    assert video.shape == (FPS, 120, 160, 3)
    assert all(f.std() > 5 for f in video)  # not blank
    moving = [np.abs(video[i + 1].astype(int) - video[i]).mean() for i in range(FPS - 1)]
    assert min(moving) > 0.05  # the robot and the caption change every frame
    assert path.with_suffix(".gif").stat().st_size > 0


def test_plots_are_written_and_the_top_view_is_the_rollouts_own(gait, tmp_path):
    cfg, params, (frames, tr, score, ro, com0) = gait
    files = write_plots(tr, ro.dt, tmp_path / "gait", "test")
    names = sorted(f.name for f in files)
    assert names == sorted(["gait_trace.npz", "gait_top_view.png", "gait_joints.png",
                            "gait_tactile.png", "gait_power.png"])
    assert all(f.stat().st_size > 1000 for f in files)
    data = np.load(tmp_path / "gait_trace.npz")
    # the same rollout through Rollout.single: same link positions and the same score
    ref_score, ref = jax.jit(lambda p, k: ro.single(p, k, trace=True))(jnp.asarray(params),
                                                                        jax.random.PRNGKey(0))
    np.testing.assert_allclose(data["link_pos"], np.asarray(ref.link_pos), atol=1e-5)
    # each frame is the state after its last step: the trace's COM at that step
    per_frame = int(round(frames.time[0] / ro.dt))
    np.testing.assert_allclose(frames.com, np.asarray(tr.com)[per_frame - 1::per_frame][:len(frames.time)],
                               rtol=1e-6, atol=1e-7)
    assert float(score.f) == pytest.approx(float(ref_score.f), rel=1e-6)
