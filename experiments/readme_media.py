"""The README's picture and plot: a soft-floor rollout of the paper's Table 1 soft parameters,
rendered by snake_mjx.render (CPU is fine). Writes docs/gait_frame.png, docs/gait_top_view.png.

    python experiments/readme_media.py [--duration 3]
"""

from __future__ import annotations

import snake_mjx  # noqa: F401

import argparse
import shutil
import sys
import tempfile
from pathlib import Path

import imageio.v2 as imageio

from snake_mjx.render import main as render

ROOT = Path(__file__).resolve().parents[1]


def main(argv=None) -> int:
    p = argparse.ArgumentParser(description=__doc__)
    p.add_argument("--duration", type=float, default=3.0)
    a = p.parse_args(argv)
    with tempfile.TemporaryDirectory() as tmp:
        video = Path(tmp) / "gait.mp4"
        code = render(["--params", "table1_soft", "--floor", "soft",
                       "--duration", str(a.duration), "--out", str(video), "--plot", "--fps", "10"])
        if code:
            return code
        frames = imageio.mimread(video, memtest=False)
        imageio.imwrite(ROOT / "docs" / "gait_frame.png", frames[len(frames) * 2 // 3])
        shutil.copy(Path(tmp) / "gait_top_view.png", ROOT / "docs" / "gait_top_view.png")
    print("wrote docs/gait_frame.png and docs/gait_top_view.png")
    return 0


if __name__ == "__main__":
    sys.exit(main())
