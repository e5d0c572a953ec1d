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
    from snake_mjx.optim.engine import HISTORY_FIELDS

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


def draw_top_view(ax, link_pos: np.ndarray, dt: float, every: float = 1.0, ms: float = 2.5,
                  lw: float = 1.5):
    """Draw on `ax` the body every `every` seconds, coloured by time (viridis), and the centre
    of the links as a black line; return the colour map. link_pos: (T, n_links, 3)."""
    import matplotlib.pyplot as plt

    cmap = plt.get_cmap("viridis")
    idx = np.arange(0, link_pos.shape[0], max(1, int(round(every / dt))))
    for j, t in enumerate(idx):
        ax.plot(link_pos[t, :, 0], link_pos[t, :, 1], "-o", color=cmap(j / max(1, len(idx) - 1)),
                ms=ms, lw=lw)
    com = link_pos.mean(1)
    ax.plot(com[:, 0], com[:, 1], color="k", lw=0.8, alpha=0.7, label="centre of links")
    ax.set_aspect("equal", adjustable="datalim")
    ax.set_xlabel("x (m)")
    ax.set_ylabel("y (m)")
    ax.grid(True, alpha=0.3)
    return cmap


def top_view(link_pos: np.ndarray, dt: float, path: str | Path, title: str = "",
             every: float = 1.0) -> None:
    """Top view of the links over time (Figures 12-13): the body every `every` seconds, coloured
    by time, and the head's path. link_pos: (T, n_links, 3) world positions."""
    plt = _pyplot()
    fig, ax = plt.subplots(figsize=(6, 5), dpi=120)
    cmap = draw_top_view(ax, link_pos, dt, every)
    ax.plot(link_pos[0, 0, 0], link_pos[0, 0, 1], "r*", ms=9, label="head at t = 0")
    sm = plt.cm.ScalarMappable(cmap=cmap, norm=plt.Normalize(0, (link_pos.shape[0] - 1) * dt))
    fig.colorbar(sm, ax=ax, label="time (s)")
    ax.legend(fontsize=7, loc="best")
    ax.set_title(title or "links seen from above")
    fig.tight_layout()
    fig.savefig(path)
    plt.close(fig)


def sweep(rows: list[dict], out: str | Path, params: bool = False) -> None:
    """sweep_fVP.png: f, V, P against E (log axis), one line per friction, the hard floor as a
    dashed level; with `params`, sweep_params.png: each best parameter against E."""
    from snake_mjx.control.cpg import PARAM_NAMES

    plt = _pyplot()
    out = Path(out)
    frictions = sorted({r["friction"] for r in rows})

    def panels(keys, labels, path, ncols):
        nrows = -(-len(keys) // ncols)
        fig, axes = plt.subplots(nrows, ncols, figsize=(3.4 * ncols, 2.8 * nrows), dpi=110,
                                 squeeze=False)
        for ax, key, label in zip(axes.ravel(), keys, labels):
            for i, mu in enumerate(frictions):
                c = f"C{i}"
                soft = sorted((r for r in rows if r["kind"] == "soft" and r["friction"] == mu),
                              key=lambda r: r["E"])
                if soft:
                    E = [r["E"] for r in soft]
                    y = [r[key] for r in soft]
                    err = [r.get(key.replace("_mean", "_std"), 0.0) for r in soft] if key.endswith("_mean") else None
                    ax.errorbar(E, y, yerr=err, color=c, marker="o", ms=3, capsize=2,
                                label=f"soft, mu = {mu:g}")
                for r in rows:
                    if r["kind"] == "hard" and r["friction"] == mu:
                        ax.axhline(r[key], color=c, ls="--", lw=1, label=f"hard, mu = {mu:g}")
            ax.set_xscale("log")
            ax.set_xlabel("Young's modulus E (Pa)")
            ax.set_ylabel(label)
            ax.grid(True, which="both", alpha=0.3)
        for ax in axes.ravel()[len(keys):]:
            ax.axis("off")
        axes.ravel()[0].legend(fontsize=7)
        fig.tight_layout()
        fig.savefig(path)
        plt.close(fig)

    panels(["f_mean", "V_mean", "P_mean"], ["f = A/V + B P", "V (m/s)", "P (W)"],
           out / "sweep_fVP.png", 3)
    if params:
        panels(list(PARAM_NAMES), list(PARAM_NAMES), out / "sweep_params.png", 5)


def signals(t, joint_target, joint_pos, cpg_output, tactile, torque, stem: Path, title: str = ""):
    """<stem>_joints.png, <stem>_tactile.png, <stem>_power.png of one traced rollout."""
    from snake_mjx.config import ObjectiveConfig

    plt = _pyplot()
    stem = Path(stem)
    files = []
    n_j = joint_pos.shape[1]
    fig, axes = plt.subplots(3, 1, figsize=(8, 7), dpi=110, sharex=True)
    for j in range(n_j):
        c = plt.get_cmap("viridis")(j / max(1, n_j - 1))
        axes[j % 2].plot(t, joint_pos[:, j], color=c, lw=0.8)
        axes[j % 2].plot(t, joint_target[:, j], color=c, lw=0.6, ls=":")
    axes[0].set_ylabel("pitch joints (rad)\n(solid angle, dotted target)")
    axes[1].set_ylabel("yaw joints (rad)")
    axes[2].plot(t, cpg_output, lw=0.6)
    axes[2].set_ylabel("CPG outputs y_i")
    axes[2].set_xlabel("time (s)")
    axes[0].set_title(title or "joints and CPG")
    fig.tight_layout()
    files.append(stem.with_name(stem.name + "_joints.png"))
    fig.savefig(files[-1])
    plt.close(fig)

    fig, ax = plt.subplots(figsize=(8, 3.5), dpi=110)
    im = ax.imshow(tactile.T, aspect="auto", origin="lower", cmap="magma", interpolation="nearest",
                   extent=(t[0], t[-1], -0.5, tactile.shape[1] - 0.5))
    fig.colorbar(im, ax=ax, label="s_i (N)")
    ax.set_xlabel("time (s)")
    ax.set_ylabel("link (0 = head)")
    ax.set_title("tactile sensors s_i = sqrt(Fy^2 + Fz^2)")
    fig.tight_layout()
    files.append(stem.with_name(stem.name + "_tactile.png"))
    fig.savefig(files[-1])
    plt.close(fig)

    obj = ObjectiveConfig()
    joint_power = np.abs(obj.supply_voltage * obj.current_per_torque * torque)  # Eqs. 7-8
    fig, axes = plt.subplots(2, 1, figsize=(8, 5), dpi=110, sharex=True)
    im = axes[0].imshow(joint_power.T, aspect="auto", origin="lower", cmap="viridis",
                        extent=(t[0], t[-1], -0.5, n_j - 0.5))
    fig.colorbar(im, ax=axes[0], label="W")
    axes[0].set_ylabel("joint")
    axes[0].set_title("electrical power per joint |E_v lambda tau_i| (Eqs. 7-8)")
    axes[1].plot(t, joint_power.sum(1), lw=0.7, label="total")
    axes[1].axhline(joint_power.mean(0).sum(), color="k", ls="--", lw=0.8, label="mean P")
    axes[1].set_ylabel("total (W)")
    axes[1].set_xlabel("time (s)")
    axes[1].legend(fontsize=7)
    fig.tight_layout()
    files.append(stem.with_name(stem.name + "_power.png"))
    fig.savefig(files[-1])
    plt.close(fig)
    return files
