"""Per-particle deposition analysis: deposition times, order, size classes, delays, history,
rank correlations and the packing profile (vectorised numpy)."""

from __future__ import annotations

import dataclasses
import math

import numpy as np

from .deplog import DepositionLog
from .dump import Trajectory
from .errors import warn as _warn


def rankdata(values) -> np.ndarray:
    """1-based ranks, ties get the average of their ranks (as scipy.stats.rankdata)."""
    a = np.asarray(values, dtype=float).ravel()
    n = a.size
    if n == 0:
        return np.empty(0)
    order = np.argsort(a, kind="mergesort")
    sa = a[order]
    new = np.r_[True, sa[1:] != sa[:-1]]
    group = np.cumsum(new) - 1
    starts = np.flatnonzero(new)
    ends = np.r_[starts[1:], n]
    ranks = np.empty(n)
    ranks[order] = ((starts + 1 + ends) / 2.0)[group]
    return ranks


def spearman(x, y) -> float:
    """Spearman rank correlation (Pearson correlation of the average ranks); nan if undefined."""
    x = np.asarray(x, dtype=float).ravel()
    y = np.asarray(y, dtype=float).ravel()
    ok = np.isfinite(x) & np.isfinite(y)
    x, y = x[ok], y[ok]
    if x.size < 3:
        return float("nan")
    rx, ry = rankdata(x), rankdata(y)
    rx -= rx.mean()
    ry -= ry.mean()
    den = math.sqrt(float(np.dot(rx, rx)) * float(np.dot(ry, ry)))
    return float(np.dot(rx, ry) / den) if den > 0 else float("nan")


def size_classes(radius, nclasses: int) -> tuple[np.ndarray, np.ndarray]:
    """Class index 1..N of each radius in N equal-width classes over [min R, max R]; the edges."""
    r = np.asarray(radius, dtype=float)
    lo, hi = float(r.min()), float(r.max())
    if hi <= lo:
        hi = lo * (1 + 1e-12) if lo > 0 else lo + 1e-300
    edges = np.linspace(lo, hi, nclasses + 1)
    cls = np.clip(np.searchsorted(edges, r, side="right"), 1, nclasses)
    return cls.astype(int), edges


def sphere_slab_volumes(xc, radius, edges) -> np.ndarray:
    """Exact volumes of spheres (centres xc, radii R) between the planes x = edges[k], edges[k+1].

    Returns an (n_spheres, n_slabs) array: pi [R^2 (b - a) - (b^3 - a^3)/3] with a, b the slab
    planes relative to the centre, clipped to [-R, R].
    """
    xc = np.asarray(xc, dtype=float)[:, None]
    r = np.asarray(radius, dtype=float)[:, None]
    e = np.asarray(edges, dtype=float)[None, :]
    rel = np.clip(e - xc, -r, r)
    a, b = rel[:, :-1], rel[:, 1:]
    return np.pi * (r * r * (b - a) - (b ** 3 - a ** 3) / 3.0)


def packing_profile(xc, radius, edges, area: float) -> np.ndarray:
    """phi of each slab: deposited sphere volume in the slab / (area * slab width)."""
    vol = sphere_slab_volumes(xc, radius, edges).sum(axis=0)
    return vol / (area * np.diff(np.asarray(edges, dtype=float)))


@dataclasses.dataclass
class Deposition:
    ids: np.ndarray
    radius: np.ndarray
    x0: np.ndarray           # x at the first frame
    t0: float                # time of the first frame
    time: np.ndarray         # nan = not deposited
    order: np.ndarray        # 1.. (0 = not deposited)
    size_class: np.ndarray
    edges: np.ndarray
    touched: np.ndarray      # 0 = unknown / not deposited
    xdep: np.ndarray         # (n, 3) final position: last frame, or the log's if deposited later
    xevent: np.ndarray       # (n, 3) position at the deposition event (log), else as xdep
    delay: np.ndarray        # time - t0 - (x0 - R - xe)/v_inf


def deposition_table(traj: Trajectory, log: DepositionLog | None, electrode: float,
                     nclasses: int, vinf: float | None) -> Deposition:
    n = traj.ids.size
    index = {int(i): k for k, i in enumerate(traj.ids)}
    time = np.full(n, np.nan)
    touched = np.zeros(n, dtype=int)
    xdep = np.full((n, 3), np.nan)
    xevent = xdep.copy()
    last = traj.positions[-1]
    if traj.deptime is not None:
        dt_last = traj.deptime[-1]
        dumped = dt_last >= 0
        time[dumped] = dt_last[dumped]
        xdep[dumped] = last[dumped]
    if log is not None:
        unknown = sorted({int(i) for i in log.id if int(i) not in index})
        if unknown:
            _warn(f"{log.path}: {len(unknown)} id(s) not in the dump, ignored "
                  f"(first: {unknown[:5]})")
        from_dump = time.copy()
        known = np.array([int(i) in index for i in log.id], dtype=bool)
        k = np.array([index[int(i)] for i in log.id[known]], dtype=int)
        time[k] = log.time[known]            # one event per atom (read_deposition_log)
        touched[k] = log.touched[known]
        xevent[k] = log.x[known]
        later = k[~(traj.deptime[-1][k] >= 0)] if traj.deptime is not None else k
        xdep[later] = xevent[later]          # deposited after the last frame: the event position
        both = np.isfinite(from_dump) & np.isfinite(time)
        if both.any():
            rel = np.abs(from_dump[both] - time[both]) / np.maximum(np.abs(time[both]), 1e-300)
            if rel.max() > 1e-4:
                _warn(f"deposition times of the dump column and the log differ by up to "
                      f"{rel.max():.2g} (relative); the log's are used")
        gone = np.isfinite(from_dump) & ~np.isfinite(time)
        if gone.any():
            _warn(f"{int(gone.sum())} atom(s) deposited in the dump are missing from the log")
            time[gone] = from_dump[gone]
        rlog = {int(i): r for i, r in zip(log.id, log.radius)}
        rdiff = [abs(rlog[int(i)] - traj.radius[index[int(i)]]) / rlog[int(i)]
                 for i in rlog if int(i) in index]
        if rdiff and max(rdiff) > 1e-4:
            _warn("radii of the log and the dump differ: is the log from the same run?")
    dep = np.isfinite(time)
    order = np.zeros(n, dtype=int)
    ranked = np.lexsort((traj.ids[dep], time[dep]))
    order_dep = np.empty(ranked.size, dtype=int)
    order_dep[ranked] = np.arange(1, ranked.size + 1)
    order[dep] = order_dep
    cls, edges = size_classes(traj.radius, nclasses)
    x0 = traj.positions[0][:, 0]
    t0 = float(traj.times[0])
    if vinf:
        delay = time - t0 - (x0 - traj.radius - electrode) / vinf
    else:
        delay = np.full(n, np.nan)
    xevent = np.where(np.isnan(xevent), xdep, xevent)
    return Deposition(traj.ids, traj.radius, x0, t0, time, order, cls, edges, touched, xdep,
                      xevent, delay)


def class_table(dep: Deposition, nclasses: int) -> list[dict]:
    rows = []
    isdep = np.isfinite(dep.time)
    for c in range(1, nclasses + 1):
        m = dep.size_class == c
        md = m & isdep
        rows.append(dict(size_class=c, r_lo=dep.edges[c - 1], r_hi=dep.edges[c], n=int(m.sum()),
                         n_deposited=int(md.sum()),
                         mean_deposition_time=float(dep.time[md].mean()) if md.any() else np.nan,
                         mean_order=float(dep.order[md].mean()) if md.any() else np.nan,
                         mean_delay=float(np.nanmean(dep.delay[md]))
                         if md.any() and np.isfinite(dep.delay[md]).any() else np.nan))
    return rows


def deposition_history(dep: Deposition, electrode: float):
    """Event times, number deposited and deposit thickness after each event (t = t0 first)."""
    isdep = np.isfinite(dep.time)
    idx = np.flatnonzero(isdep)
    idx = idx[np.lexsort((dep.ids[idx], dep.time[idx]))]
    t = dep.time[idx]
    top = dep.xevent[idx, 0] + dep.radius[idx] - electrode
    thick = np.maximum.accumulate(top) if top.size else top
    t = np.r_[min(dep.t0, t.min()) if t.size else dep.t0, t]
    return t, np.arange(t.size), np.r_[0.0, thick]
