"""The 2D plots of `epd analyze` (matplotlib, Agg): every PNG is FIG_SIZE * DPI pixels."""

from __future__ import annotations

from pathlib import Path

import numpy as np

FIG_SIZE = (6.4, 4.8)     # inches; with DPI every PNG is 640 x 480 pixels
DPI = 100


def figure():
    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig = plt.figure(figsize=FIG_SIZE, dpi=DPI)
    return plt, fig


def save(plt, fig, path: Path) -> None:
    fig.savefig(path, dpi=DPI)   # no bbox_inches="tight": every PNG is FIG_SIZE * DPI pixels
    plt.close(fig)


def plot_history(path: Path, t, ndep, thick, ntotal: int, t_end: float) -> None:
    # hold the last state to the end of the trajectory (or a bit past the last event)
    span = float(t[-1] - t[0]) if len(t) > 1 else 1.0
    t_end = max(t_end, float(t[-1]) + 0.03 * span)
    t, ndep, thick = np.r_[t, t_end], np.r_[ndep, ndep[-1]], np.r_[thick, thick[-1]]
    plt, fig = figure()
    ax = fig.add_subplot(111)
    ax.step(t, ndep, where="post", color="C0", label="number deposited")
    ax.set_xlabel("time (s)")
    ax.set_ylabel("number deposited", color="C0")
    ax.set_ylim(0, max(ntotal, 1) * 1.05)
    ax2 = ax.twinx()
    ax2.step(t, thick * 1e6, where="post", color="C3", label="deposit thickness")
    ax2.set_ylabel("deposit thickness max(x + R) - x_e (um)", color="C3")
    ax2.set_ylim(bottom=0)
    ax.set_title("Deposition against time")
    fig.tight_layout()
    save(plt, fig, path)


def plot_profile(path: Path, edges, phi, electrode: float) -> None:
    plt, fig = figure()
    ax = fig.add_subplot(111)
    ax.stairs(phi, (edges - electrode) * 1e6, fill=True, alpha=0.4, color="C0")
    ax.stairs(phi, (edges - electrode) * 1e6, color="C0")
    ax.set_xlabel("distance from the electrode x - x_e (um)")
    ax.set_ylabel("packing fraction phi(x)")
    ax.set_ylim(0, max(1e-3, float(np.max(phi)) * 1.1) if phi.size else 1)
    ax.set_title("Packing-fraction profile of the deposit")
    fig.tight_layout()
    save(plt, fig, path)


def plot_velocity(path: Path, t, vnorm, ids, radius, tau0) -> None:
    plt, fig = figure()
    ax = fig.add_subplot(111)
    pos = t > 0
    tmin = float(t[pos].min()) if pos.any() else 1e-9
    tmax = float(t[pos].max()) if pos.any() else 1.0
    for k, (i, r) in enumerate(zip(ids, radius)):
        color = f"C{k % 10}"
        ax.plot(t[pos], vnorm[pos, k], "o-", ms=2.5, lw=1, color=color,
                label=f"id {i}, R = {r * 1e6:.3g} um")
        if tau0 is not None and np.isfinite(tau0[k]):
            tt = np.geomspace(min(tmin, tau0[k] * 1e-2), tmax, 300)
            ax.plot(tt, 1 - np.exp(-tt / tau0[k]), "--", lw=1, color=color)
    ax.set_xscale("log")
    ax.set_xlabel("time (s)")
    ax.set_ylabel("v / v_inf (towards the electrode)")
    ax.axhline(1.0, color="0.6", lw=0.8)
    ax.set_title("Normalised velocity (dashed: Eq 24, 1 - exp(-t/tau0))")
    ax.legend(fontsize=8, loc="best")
    fig.tight_layout()
    save(plt, fig, path)


def plot_snapshot(path: Path, label: str, time: float, xy, z, radius, deposited, box,
                  electrode: float, rrange) -> None:
    from matplotlib.collections import PatchCollection
    from matplotlib.patches import Circle

    plt, fig = figure()
    ax = fig.add_subplot(111)
    um = 1e6
    order = np.argsort(z, kind="stable")          # seen from +z: higher z drawn on top
    circles = [Circle((xy[k, 0] * um, xy[k, 1] * um), radius[k] * um) for k in order]
    coll = PatchCollection(circles, cmap="viridis", linewidth=0.6)
    coll.set_array(radius[order] * um)
    coll.set_clim(rrange[0] * um, rrange[1] * um)
    coll.set_edgecolor(np.where(deposited[order], "black", "none"))
    ax.add_collection(coll)
    (x0, x1), (y0, y1) = box[0] * um, box[1] * um
    ax.plot([x0, x1, x1, x0, x0], [y0, y0, y1, y1, y0], color="0.5", lw=0.8)
    pad = 0.02 * max(x1 - x0, y1 - y0)
    xe = electrode * um
    ax.axvspan(min(x0, xe) - 2 * pad, xe, color="goldenrod", alpha=0.8, lw=0)  # the electrode
    ax.set_xlim(min(x0, xe) - 2 * pad, x1 + pad)
    ax.set_ylim(y0 - pad, y1 + pad)
    ax.set_aspect("equal")
    ax.set_xlabel("x (um)")
    ax.set_ylabel("y (um)")
    ax.set_title(f"({label}) t = {time:.4g} s: {int(np.sum(deposited))}/{len(radius)} deposited "
                 "(black rim)", fontsize=10)
    fig.colorbar(coll, ax=ax, label="radius (um)")
    fig.tight_layout()
    save(plt, fig, path)
