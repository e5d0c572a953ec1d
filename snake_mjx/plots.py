"""Figures written by the CLIs: convergence (Figure 11 style) and gait top views (Figures 12-13).

Matplotlib with the file-only Agg backend, imported lazily so that simulation code never needs it.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np


def _pyplot():
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    return plt


def convergence(histories: dict[str, np.ndarray], path: str | Path, title: str = "") -> None:
    """f over generations (best solid, mean dashed) of each run; histories: name -> (G, k) rows
    in `engine.HISTORY_FIELDS` order. Log axis: f spans orders of magnitude early on."""
    from snake_mjx.engine import HISTORY_FIELDS

    col = {k: i for i, k in enumerate(HISTORY_FIELDS)}
    plt = _pyplot()
    fig, ax = plt.subplots(figsize=(6, 4), dpi=120)
    for i, (name, h) in enumerate(histories.items()):
        c = f"C{i % 10}"
        gen = h[:, col["generation"]] + 1
        ax.plot(gen, h[:, col["best_f"]], color=c, label=f"{name} best")
        ax.plot(gen, h[:, col["mean_f"]], color=c, ls="--", alpha=0.6, label=f"{name} mean")
    ax.set_xlabel("generation")
    ax.set_ylabel("objective f = A/V + B P (smaller is better)")
    ax.set_yscale("log")
    ax.grid(True, which="both", alpha=0.3)
    ax.legend(fontsize=7, ncol=2 if len(histories) > 3 else 1)
    ax.set_title(title or "GA convergence")
    fig.tight_layout()
    fig.savefig(path)
    plt.close(fig)


def top_view(link_pos: np.ndarray, dt: float, path: str | Path, title: str = "",
             every: float = 1.0) -> None:
    """Top view of the links over time (Figures 12-13): the body every `every` seconds, coloured
    by time, and the head's path. link_pos: (T, n_links, 3) world positions."""
    plt = _pyplot()
    fig, ax = plt.subplots(figsize=(6, 5), dpi=120)
    n = link_pos.shape[0]
    stride = max(1, int(round(every / dt)))
    idx = np.arange(0, n, stride)
    cmap = plt.get_cmap("viridis")
    for j, t in enumerate(idx):
        c = cmap(j / max(1, len(idx) - 1))
        ax.plot(link_pos[t, :, 0], link_pos[t, :, 1], "-o", color=c, ms=2.5, lw=1.5)
    com = link_pos.mean(1)
    ax.plot(com[:, 0], com[:, 1], color="k", lw=0.8, alpha=0.7, label="centre of links")
    ax.plot(link_pos[0, 0, 0], link_pos[0, 0, 1], "r*", ms=9, label="head at t = 0")
    sm = plt.cm.ScalarMappable(cmap=cmap, norm=plt.Normalize(0, (n - 1) * dt))
    fig.colorbar(sm, ax=ax, label="time (s)")
    ax.set_aspect("equal", adjustable="datalim")
    ax.set_xlabel("x (m)")
    ax.set_ylabel("y (m)")
    ax.grid(True, alpha=0.3)
    ax.legend(fontsize=7, loc="best")
    ax.set_title(title or "links seen from above")
    fig.tight_layout()
    fig.savefig(path)
    plt.close(fig)
