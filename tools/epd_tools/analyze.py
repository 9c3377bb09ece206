"""`epd analyze`: trajectory analysis of an EPD run (dump + deposition log of fix epd/integrate).

  epd analyze DUMP [--log DEPOSITION_LOG] [--out DIR] [--electrode XLO]
              [--vinf V | --efield E --zeta Z --viscosity MU --permittivity EPS]
              [--particles ID,ID,...] [--snapshots t1,t2,...|auto] [--classes N]

Inputs
  DUMP  a LAMMPS `dump custom` text file with the columns id type radius x y z vx vy vz and the
        per-atom deposition time of fix epd/integrate (f_ID; the only f_NAME column is taken, or
        --time-column NAME).  Read with MDAnalysis (LAMMPSDUMP reader, lengths and times are not
        converted: SI in, SI out).  Frame times come from `ITEM: TIME` (`dump_modify ID time yes`,
        recommended: the adaptive step makes step*dt meaningless), else --dt, else the Step/Time
        thermo columns of a LAMMPS log (--thermo, or log.lammps next to the dump).
  LOG   the deposition log of fix epd/integrate: a "# ..." header, then "time id radius x y z
        touched" per event (read with numpy).  Without --log, deposition.ID.log or deposition.log
        next to the dump is used when present.  The log gives full-precision deposition times
        and the positions at the event; without it the dump's time column and last frame are used.

Outputs in DIR (default: DUMP's folder/analysis)
  deposition.csv          per particle: id, radius, x0, deposition time, order, size class,
                          touched (atom id, or -1..-6 for an electrode face), delay (deposition
                          time minus the ballistic travel time (x0 - R - xe)/v_inf)
  correlation.csv         Spearman rank correlations (deposition time vs radius, vs x0; delay vs
                          radius) over the deposited particles
  size_classes.csv        N equal-width radius classes: count, deposited, mean time, mean order
  deposited_vs_time.csv/.png  number deposited and deposit thickness max(x + R) - xe vs time
  packing_profile.csv/.png    phi(x): volume fraction of deposited spheres in slabs parallel
                          to the electrode (exact sphere-slab intersection volumes)
  velocity.csv/.png       -v_x/v_inf vs time (log axis) of chosen particles, with Eq 24's
                          1 - exp(-t/tau0) (Fig 3 of the paper)
  snapshots_NN.png        x-y projection of the box at chosen times, circles of the true radii
                          coloured by radius, electrode on the left (Fig 2 a-d); snapshots.csv
  summary.txt             the printed summary

Bad input (missing file, dump without a radius column, empty dump, ...) gives one message
"epd analyze: ..." and exit status 1; a truncated last frame is dropped with a warning.
"""

from __future__ import annotations

import argparse
import dataclasses
import math
import re
import sys
import tempfile
import warnings
from pathlib import Path

import numpy as np

FIG_SIZE = (6.4, 4.8)     # inches; with DPI every PNG is 640 x 480 pixels
DPI = 100
FACE_NAMES = {-1: "xlo", -2: "xhi", -3: "ylo", -4: "yhi", -5: "zlo", -6: "zhi"}
_TIME_COLUMN = re.compile(r"^f_[A-Za-z0-9_]+$")


class AnalyzeError(Exception):
    """Bad input: reported as one line "epd analyze: ..." and exit status 1."""


def _warn(msg: str) -> None:
    print(f"epd analyze: warning: {msg}", file=sys.stderr)


# ------------------------------------------------------------------------------------------
# statistics and geometry (pure numpy)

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


# ------------------------------------------------------------------------------------------
# reading the dump

@dataclasses.dataclass
class _Frame:
    step: int
    time: float | None
    natoms: int
    box: np.ndarray          # (3, 2) lo, hi
    columns: list[str]
    core_start: int          # byte offset of "ITEM: TIMESTEP"
    end: int                 # byte offset after the last atom line
    has_extra_items: bool    # ITEM: TIME / ITEM: UNITS before ITEM: TIMESTEP


@dataclasses.dataclass
class DumpScan:
    frames: list[_Frame]
    truncated: str | None    # why the tail was dropped, or None


def scan_dump(path: Path) -> DumpScan:
    """Frame headers and byte ranges of a `dump custom` text file; finds a truncated last frame.

    The whole frames are handed to MDAnalysis; this pass only reads the headers (and the line
    count and the last line of each frame), for the frame times (ITEM: TIME, which MDAnalysis
    does not parse), the box origin (MDAnalysis shifts it to 0) and a clean error message.
    """
    frames: list[_Frame] = []
    with open(path, "rb") as f:
        pos = 0
        lineno = 0

        def readline() -> bytes:
            """The next line; EOFError at the end of the file or on a line cut short (LAMMPS
            ends every line with a newline)."""
            nonlocal pos, lineno
            line = f.readline()
            if not line.endswith(b"\n"):
                raise EOFError
            pos += len(line)
            lineno += 1
            return line

        while True:
            start = pos
            try:
                line = readline()
            except EOFError:
                if f.tell() == pos:      # clean end of the file
                    break
                return DumpScan(frames, f"the file ends inside a frame (byte {start})")
            if not line.strip():
                continue
            extra = False
            time = None
            try:
                while True:
                    text = line.decode("ascii", "replace").strip()
                    if text == "ITEM: TIMESTEP":
                        break
                    if text == "ITEM: TIME":
                        time = float(readline())
                        extra = True
                    elif text == "ITEM: UNITS":
                        readline()
                        extra = True
                    else:
                        raise AnalyzeError(
                            f"{path}: line {lineno} is not a LAMMPS dump header "
                            f"(expected 'ITEM: TIMESTEP', found {text[:40]!r}): "
                            "DUMP must be a `dump custom` text file")
                    line = readline()
                core_start = pos - len(line)
                head = [readline() for _ in range(8)]
                step = int(head[0])
                if head[1].strip() != b"ITEM: NUMBER OF ATOMS":
                    raise AnalyzeError(f"{path}: line {lineno - 6}: expected "
                                       "'ITEM: NUMBER OF ATOMS'")
                natoms = int(head[2])
                bounds = head[3].decode("ascii", "replace").split()
                if bounds[:3] != ["ITEM:", "BOX", "BOUNDS"]:
                    raise AnalyzeError(f"{path}: line {lineno - 4}: expected 'ITEM: BOX BOUNDS'")
                if "xy" in bounds or "abc" in bounds:
                    raise AnalyzeError(f"{path}: triclinic boxes are not supported")
                box = np.array([[float(v) for v in h.split()[:2]] for h in head[4:7]])
                atoms = head[7].decode("ascii", "replace").split()
                if atoms[:2] != ["ITEM:", "ATOMS"]:
                    raise AnalyzeError(f"{path}: line {lineno}: expected 'ITEM: ATOMS ...'")
                columns = atoms[2:]
                last = b""
                for _ in range(natoms):
                    last = readline()
                if natoms and len(last.split()) != len(columns):
                    if f.read(1):
                        raise AnalyzeError(f"{path}: line {lineno} has {len(last.split())} "
                                           f"fields, the header names {len(columns)} columns")
                    raise EOFError
            except EOFError:
                return DumpScan(frames, f"the last frame (from byte {start}) is incomplete")
            except ValueError as err:
                raise AnalyzeError(f"{path}: malformed frame header near line {lineno}: "
                                   f"{err}") from None
            frames.append(_Frame(step, time, natoms, box, columns, core_start, pos, extra))
    return DumpScan(frames, None)


@dataclasses.dataclass
class Trajectory:
    path: Path
    ids: np.ndarray              # (n,) sorted atom ids
    types: np.ndarray            # (n,)
    radius: np.ndarray           # (n,) from the first frame
    steps: np.ndarray            # (nf,)
    times: np.ndarray            # (nf,) s
    time_source: str
    positions: np.ndarray        # (nf, n, 3) float64 (from MDAnalysis float32), box origin restored
    velocities: np.ndarray | None  # (nf, n, 3)
    deptime: np.ndarray | None   # (nf, n) deposition time column, -1 = not deposited
    time_column: str | None
    box: np.ndarray              # (3, 2) of the last frame
    columns: list[str]
    truncated: str | None


def _frame_times(scan: DumpScan, dt: float | None, thermo: Path | None,
                 dump: Path) -> tuple[np.ndarray, str]:
    steps = np.array([fr.step for fr in scan.frames], dtype=float)
    if all(fr.time is not None for fr in scan.frames):
        return np.array([fr.time for fr in scan.frames]), "ITEM: TIME of the dump"
    if dt is not None:
        return steps * dt, f"step * --dt {dt:g}"
    candidates = [thermo] if thermo is not None else [dump.parent / "log.lammps"]
    for log in candidates:
        if log is None or not log.is_file():
            if thermo is not None:
                raise AnalyzeError(f"no such thermo log: {log}")
            continue
        try:
            from lammps.formats import LogFile
            runs = LogFile(str(log)).runs
            pairs = [(float(s), float(t)) for run in runs if "Step" in run and "Time" in run
                     for s, t in zip(run["Step"], run["Time"])]
        except Exception as err:  # noqa: BLE001 - any unreadable log: fall back, with a note
            _warn(f"cannot read the thermo log {log}: {err}")
            continue
        if len(pairs) >= 1:
            st, tt = np.array(sorted(set(pairs))).T
            if steps.min() >= st.min() and steps.max() <= st.max():
                exact = np.isin(steps, st).all()
                times = np.interp(steps, st, tt)
                how = "" if exact else " (interpolated between thermo steps)"
                return times, f"Step/Time of the thermo log {log}{how}"
            _warn(f"the thermo log {log} does not cover the dump's steps")
        elif thermo is not None:
            raise AnalyzeError(f"{log}: no thermo output with Step and Time columns")
    _warn("the dump has no ITEM: TIME (add `dump_modify ID time yes`) and no --dt or thermo "
          "log was found: frame 'times' are step numbers")
    return steps, "step numbers (no time information)"


def read_dump(path: Path, time_column: str | None = None, dt: float | None = None,
              thermo: Path | None = None) -> Trajectory:
    """All whole frames of the dump, read with MDAnalysis (positions, velocities, extra columns)."""
    path = Path(path)
    if not path.exists():
        raise AnalyzeError(f"no such dump file: {path}")
    if not path.is_file():
        raise AnalyzeError(f"{path} is not a file")
    try:
        scan = scan_dump(path)
    except OSError as err:
        raise AnalyzeError(f"cannot read {path}: {err.strerror or err}") from None
    if not scan.frames:
        if scan.truncated:
            raise AnalyzeError(f"{path}: the dump has no complete frame: the file is cut off "
                               "inside its first frame")
        raise AnalyzeError(f"{path}: empty dump (no frames)")
    if scan.truncated:
        _warn(f"{path}: truncated trajectory: {scan.truncated}; analysing the "
              f"{len(scan.frames)} whole frame(s) up to step {scan.frames[-1].step}")
    first = scan.frames[0]
    if first.natoms == 0:
        raise AnalyzeError(f"{path}: empty dump (0 atoms in the first frame)")
    for k, fr in enumerate(scan.frames):
        if fr.natoms != first.natoms:
            raise AnalyzeError(f"{path}: the number of atoms changes from {first.natoms} to "
                               f"{fr.natoms} at frame {k} (step {fr.step}): not supported")
        if fr.columns != first.columns:
            raise AnalyzeError(f"{path}: the columns change at frame {k} (step {fr.step})")
    cols = first.columns
    if "id" not in cols:
        raise AnalyzeError(f"{path}: the dump has no id column (columns: {' '.join(cols)})")
    if "radius" in cols:
        radius_col = "radius"
    elif "diameter" in cols:
        radius_col = "diameter"
    else:
        raise AnalyzeError(f"{path}: the dump has no radius column (columns: {' '.join(cols)}); "
                           "dump custom ... id type radius x y z vx vy vz f_ID")
    if not any(all(c in cols for c in trio) for trio in
               (("x", "y", "z"), ("xs", "ys", "zs"), ("xu", "yu", "zu"), ("xsu", "ysu", "zsu"))):
        raise AnalyzeError(f"{path}: the dump has no x y z columns (columns: {' '.join(cols)})")
    if time_column is not None:
        if time_column not in cols:
            raise AnalyzeError(f"{path}: no column {time_column!r} (columns: {' '.join(cols)})")
    else:
        found = [c for c in cols if _TIME_COLUMN.match(c)]
        if len(found) > 1:
            raise AnalyzeError(f"{path}: several f_ columns ({' '.join(found)}): choose the "
                               "deposition time with --time-column NAME")
        time_column = found[0] if found else None

    times, time_source = _frame_times(scan, dt, thermo, path)
    extra = [radius_col] + ([time_column] if time_column else [])

    tmpdir = None
    source = path
    try:
        if scan.truncated or any(fr.has_extra_items for fr in scan.frames):
            # MDAnalysis expects exactly 9 header lines per frame and whole frames: hand it a
            # copy without ITEM: TIME / UNITS and without the cut-off tail.
            tmpdir = tempfile.TemporaryDirectory(prefix="epd_analyze_")
            source = Path(tmpdir.name) / "frames.lammpsdump"
            with open(path, "rb") as src, open(source, "wb") as dst:
                for fr in scan.frames:
                    src.seek(fr.core_start)
                    dst.write(src.read(fr.end - fr.core_start))
        ids, types, positions, velocities, columns, convention = _read_with_mdanalysis(
            source, extra, len(scan.frames))
    finally:
        if tmpdir is not None:
            tmpdir.cleanup()
    # MDAnalysis moves the box origin to 0: x - xlo for x y z columns.  For scaled columns
    # (xs ys zs) MDAnalysis 2.11 returns s*L - xlo (it subtracts xlo from coordinates that are
    # already relative to xlo), so xlo is added twice there.
    lo = np.array([fr.box[:, 0] for fr in scan.frames])
    shift = 2.0 if convention.startswith("scaled") else 1.0
    positions = positions.astype(float) + shift * lo[:, None, :]
    radius = columns[radius_col][0].astype(float)
    if radius_col == "diameter":
        radius = radius / 2
    if not np.all(radius > 0):
        raise AnalyzeError(f"{path}: non-positive radius in the first frame")
    return Trajectory(path=path, ids=ids, types=types, radius=radius,
                      steps=np.array([fr.step for fr in scan.frames]), times=times,
                      time_source=time_source, positions=positions,
                      velocities=None if velocities is None else velocities.astype(float),
                      deptime=columns[time_column] if time_column else None,
                      time_column=time_column, box=scan.frames[-1].box, columns=cols,
                      truncated=scan.truncated)


def _read_with_mdanalysis(source: Path, extra: list[str], nframes: int):
    try:
        import MDAnalysis as mda
    except ImportError as err:
        raise AnalyzeError(f"MDAnalysis is not installed ({err}): pip install MDAnalysis")
    with warnings.catch_warnings():
        # "Guessed all Masses to 1.0", "Reader has no dt information": irrelevant here
        warnings.simplefilter("ignore")
        try:
            u = mda.Universe(str(source), topology_format="LAMMPSDUMP", format="LAMMPSDUMP",
                             additional_columns=extra)
            traj = u.trajectory
            if traj.n_frames != nframes:
                raise AnalyzeError(f"{source}: MDAnalysis sees {traj.n_frames} frames, the dump "
                                   f"has {nframes}: is the file a plain `dump custom` file?")
            n = traj.n_atoms
            pos = np.empty((nframes, n, 3), dtype=np.float32)
            vel = np.empty((nframes, n, 3), dtype=np.float32)
            has_vel = True
            cols = {c: np.empty((nframes, n)) for c in extra}
            for k, ts in enumerate(traj):
                pos[k] = ts.positions
                if ts.has_velocities:
                    vel[k] = ts.velocities
                else:
                    has_vel = False
                for c in extra:
                    cols[c][k] = ts.data[c]
            convention = str(traj.lammps_coordinate_convention)
            ids = np.sort(np.asarray(u.atoms.ids))
            types = np.asarray(u.atoms.types)[np.argsort(np.asarray(u.atoms.ids), kind="stable")]
        except AnalyzeError:
            raise
        except (ValueError, IndexError, KeyError, EOFError, OSError) as err:
            raise AnalyzeError(f"cannot read the dump with MDAnalysis: {err}") from None
    if len(np.unique(ids)) != ids.size:
        raise AnalyzeError("the dump has duplicate atom ids")
    return ids, types, pos, vel if has_vel else None, cols, convention


# ------------------------------------------------------------------------------------------
# reading the deposition log

@dataclasses.dataclass
class DepositionLog:
    path: Path
    time: np.ndarray
    id: np.ndarray
    radius: np.ndarray
    x: np.ndarray            # (n, 3)
    touched: np.ndarray


def read_deposition_log(path: Path) -> DepositionLog:
    """The deposition log of fix epd/integrate: "# header", then "time id radius x y z touched".

    fix epd/integrate appends to an existing log (a new "#" header per run).  Segments that
    continue each other (a restart: no atom deposited twice) are joined; if atom ids repeat, the
    log holds separate runs and only the last one is used, with a warning.
    """
    path = Path(path)
    if not path.is_file():
        raise AnalyzeError(f"no such deposition log: {path}")
    try:
        text = path.read_text(errors="replace")
    except OSError as err:
        raise AnalyzeError(f"cannot read {path}: {err.strerror or err}") from None
    segments: list[list[str]] = [[]]
    bad = 0
    for line in text.splitlines():
        stripped = line.strip()
        if not stripped:
            continue
        if stripped.startswith("#"):
            if segments[-1]:
                segments.append([])
            continue
        if len(stripped.split()) != 7:
            bad += 1
            continue
        segments[-1].append(stripped)
    blocks = []
    for seg in segments:
        if not seg:
            continue
        try:
            data = np.loadtxt(seg, dtype=float, ndmin=2)
        except ValueError as err:
            raise AnalyzeError(f"{path}: not a deposition log (time id radius x y z touched): "
                               f"{err}") from None
        blocks.append(data)
    if bad:
        _warn(f"{path}: skipped {bad} malformed line(s) (not 7 columns)")
    if not blocks:
        if bad:
            raise AnalyzeError(f"{path}: not a deposition log: no line has the 7 columns "
                               "time id radius x y z touched")
        data = np.empty((0, 7))
    else:
        data = np.vstack(blocks)
        if len(np.unique(data[:, 1])) != data.shape[0] and len(blocks) > 1:
            _warn(f"{path}: the log holds {len(blocks)} runs (fix epd/integrate appends to an "
                  "existing log) with repeated atom ids: using the last one")
            data = blocks[-1]
    if not np.isfinite(data).all():
        raise AnalyzeError(f"{path}: non-finite numbers in the deposition log")
    return DepositionLog(path, data[:, 0], data[:, 1].astype(int), data[:, 2], data[:, 3:6],
                         data[:, 6].astype(int))


# ------------------------------------------------------------------------------------------
# analysis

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
        order = np.lexsort((log.id, log.time))
        seen = set()
        from_dump = time.copy()
        for j in order:                      # the first event of each atom
            i = int(log.id[j])
            if i in seen or i not in index:
                continue
            seen.add(i)
            k = index[i]
            time[k] = log.time[j]
            touched[k] = log.touched[j]
            if not (traj.deptime is not None and traj.deptime[-1][k] >= 0):
                xdep[k] = log.x[j]           # deposited after the last frame: the event position
            xevent[k] = log.x[j]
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


# ------------------------------------------------------------------------------------------
# output

def _write_csv(path: Path, header: list[str], rows, fmt: list[str]) -> None:
    with open(path, "w") as out:
        out.write(",".join(header) + "\n")
        for row in rows:
            out.write(",".join("" if (isinstance(v, float) and not np.isfinite(v)) else f % v
                               for f, v in zip(fmt, row)) + "\n")


def _figure():
    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig = plt.figure(figsize=FIG_SIZE, dpi=DPI)
    return plt, fig


def _save(plt, fig, path: Path) -> None:
    fig.savefig(path, dpi=DPI)   # no bbox_inches="tight": every PNG is FIG_SIZE * DPI pixels
    plt.close(fig)


def plot_history(path: Path, t, ndep, thick, ntotal: int, t_end: float) -> None:
    # hold the last state to the end of the trajectory (or a bit past the last event)
    span = float(t[-1] - t[0]) if len(t) > 1 else 1.0
    t_end = max(t_end, float(t[-1]) + 0.03 * span)
    t, ndep, thick = np.r_[t, t_end], np.r_[ndep, ndep[-1]], np.r_[thick, thick[-1]]
    plt, fig = _figure()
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
    _save(plt, fig, path)


def plot_profile(path: Path, edges, phi, electrode: float) -> None:
    plt, fig = _figure()
    ax = fig.add_subplot(111)
    ax.stairs(phi, (edges - electrode) * 1e6, fill=True, alpha=0.4, color="C0")
    ax.stairs(phi, (edges - electrode) * 1e6, color="C0")
    ax.set_xlabel("distance from the electrode x - x_e (um)")
    ax.set_ylabel("packing fraction phi(x)")
    ax.set_ylim(0, max(1e-3, float(np.max(phi)) * 1.1) if phi.size else 1)
    ax.set_title("Packing-fraction profile of the deposit")
    fig.tight_layout()
    _save(plt, fig, path)


def plot_velocity(path: Path, t, vnorm, ids, radius, tau0) -> None:
    plt, fig = _figure()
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
    _save(plt, fig, path)


def plot_snapshot(path: Path, label: str, time: float, xy, z, radius, deposited, box,
                  electrode: float, rrange) -> None:
    from matplotlib.collections import PatchCollection
    from matplotlib.patches import Circle

    plt, fig = _figure()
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
    _save(plt, fig, path)


# ------------------------------------------------------------------------------------------
# the command

def _floats(text: str, what: str) -> list[float]:
    try:
        return [float(v) for v in text.split(",") if v.strip()]
    except ValueError:
        raise AnalyzeError(f"{what}: expected comma-separated numbers, got {text!r}") from None


def _vinf(args) -> tuple[float | None, str, object]:
    """v_inf (Eq 3 through the C++ core, or --vinf) and the Scene for tau0."""
    field = [args.efield, args.zeta, args.viscosity, args.permittivity]
    if args.vinf is not None and any(v is not None for v in field):
        raise AnalyzeError("give either --vinf or --efield/--zeta/--viscosity/--permittivity")
    scene = None
    try:
        from . import core
        kw = {}
        if args.efield is not None:
            kw["efield"] = abs(args.efield)
        if args.zeta is not None:
            kw["zeta"] = abs(args.zeta)
        if args.viscosity is not None:
            kw["viscosity"] = args.viscosity
        if args.permittivity is not None:
            kw["rel_permittivity"] = args.permittivity
        kw["particle_density"] = args.density
        kw["fluid_density"] = args.fluid_density
        scene = core.Scene(**kw)
    except ImportError:
        core = None
    if args.vinf is not None:
        if not args.vinf > 0:
            raise AnalyzeError("--vinf must be positive")
        return args.vinf, "--vinf", scene
    if core is None:
        return None, "unavailable", None
    try:
        v = float(core.smoluchowski_speed(scene))
    except (RuntimeError, OSError) as err:
        _warn(f"no v_inf ({err}); give --vinf")
        return None, "unavailable", scene
    how = "Eq 3 (C++ core)"
    if all(f is None for f in field):
        how += ": the paper's scene defaults (100 V/m, 1 mV, 1 mPa s, eps 78); set --efield ..."
    return v, how, scene


def _tau0(scene, radius) -> np.ndarray | None:
    if scene is None:
        return None
    try:
        from . import core
        return np.asarray(core.speed_up_time(scene, radius), dtype=float)
    except (RuntimeError, OSError, ImportError) as err:
        _warn(f"no tau0 for the Eq 24 curves: {err}")
        return None


def _find_log(traj: Trajectory) -> Path | None:
    names = []
    if traj.time_column:
        names.append(f"deposition.{traj.time_column[2:]}.log")
    names.append("deposition.log")
    for name in names:
        p = traj.path.parent / name
        if p.is_file():
            return p
    return None


def _snapshot_frames(spec: str, traj: Trajectory, dep: Deposition) -> list[tuple[float, int]]:
    """(requested time, frame index) pairs."""
    times = traj.times
    if spec.strip().lower() == "auto":
        # Fig 2: the start, two frames during deposition (1/3 and 2/3 of the final number
        # deposited), the end
        nd = np.array([np.sum(dep.time <= t) for t in times])  # deposited by each frame
        frames = [0]
        final = nd[-1]
        for frac in (1 / 3, 2 / 3):
            if final > 0:
                k = int(np.searchsorted(nd, math.ceil(frac * final)))
                frames.append(min(k, times.size - 1))
        frames.append(times.size - 1)
        uniq = sorted(set(frames))
        return [(float(times[k]), k) for k in uniq]
    out = []
    for t in _floats(spec, "--snapshots"):
        k = int(np.argmin(np.abs(times - t)))
        span = times[-1] - times[0]
        if t < times[0] - 1e-9 * abs(span) or t > times[-1] + 1e-9 * abs(span):
            _warn(f"snapshot time {t:g} s is outside the dump ({times[0]:g} .. {times[-1]:g} s); "
                  f"nearest frame at {times[k]:g} s")
        out.append((t, k))
    return out


def analyze(args) -> str:
    nclasses = args.classes
    if nclasses < 1:
        raise AnalyzeError("--classes must be at least 1")
    if args.slabs < 1:
        raise AnalyzeError("--slabs must be at least 1")
    traj = read_dump(Path(args.dump), args.time_column, args.dt,
                     Path(args.thermo) if args.thermo else None)
    log_path = Path(args.log) if args.log else _find_log(traj)
    log = read_deposition_log(log_path) if log_path else None
    if traj.deptime is None and log is None:
        raise AnalyzeError(f"{traj.path}: no deposition times: the dump has no f_ column "
                           "(or give --time-column) and no deposition log was given (--log)")
    electrode = float(traj.box[0, 0]) if args.electrode is None else float(args.electrode)
    vinf, vinf_how, scene = _vinf(args)
    out = Path(args.out) if args.out else traj.path.parent / "analysis"
    try:
        out.mkdir(parents=True, exist_ok=True)
    except OSError as err:
        raise AnalyzeError(f"cannot create the output folder {out}: {err.strerror or err}")

    dep = deposition_table(traj, log, electrode, nclasses, vinf)
    isdep = np.isfinite(dep.time)
    n = dep.ids.size
    written = []

    # deposition.csv
    rows = [(int(i), r, x0, t, int(o), int(c), int(tc), d) for i, r, x0, t, o, c, tc, d in
            zip(dep.ids, dep.radius, dep.x0, dep.time, dep.order, dep.size_class, dep.touched,
                dep.delay)]
    _write_csv(out / "deposition.csv",
               ["id", "radius_m", "x0_m", "deposition_time_s", "order", "size_class", "touched",
                "delay_s"], rows, ["%d", "%.17g", "%.7g", "%.17g", "%d", "%d", "%d", "%.7g"])
    written.append("deposition.csv")

    # correlations
    rho_r = spearman(dep.radius[isdep], dep.time[isdep])
    rho_x = spearman(dep.x0[isdep], dep.time[isdep])
    rho_d = spearman(dep.radius[isdep], dep.delay[isdep])
    ndep = int(isdep.sum())
    _write_csv(out / "correlation.csv", ["quantity", "versus", "spearman", "n"],
               [("deposition_time", "radius", rho_r, ndep), ("deposition_time", "x0", rho_x, ndep),
                ("delay", "radius", rho_d, int(np.isfinite(dep.delay[isdep]).sum()))],
               ["%s", "%s", "%.6f", "%d"])
    written.append("correlation.csv")

    # size classes
    table = class_table(dep, nclasses)
    _write_csv(out / "size_classes.csv",
               ["size_class", "r_lo_m", "r_hi_m", "n", "n_deposited", "mean_deposition_time_s",
                "mean_order", "mean_delay_s"],
               [tuple(row.values()) for row in table],
               ["%d", "%.6g", "%.6g", "%d", "%d", "%.10g", "%.4f", "%.6g"])
    written.append("size_classes.csv")

    # number deposited and thickness vs time
    t_hist, n_hist, thick = deposition_history(dep, electrode)
    _write_csv(out / "deposited_vs_time.csv", ["time_s", "n_deposited", "thickness_m"],
               zip(t_hist, n_hist, thick), ["%.17g", "%d", "%.10g"])
    plot_history(out / "deposited_vs_time.png", t_hist, n_hist, thick, n, float(traj.times[-1]))
    written += ["deposited_vs_time.csv", "deposited_vs_time.png"]

    # packing profile
    area = float(np.prod(traj.box[1:, 1] - traj.box[1:, 0]))
    phi_mean = float("nan")
    thick_final = 0.0
    if ndep:
        # final positions (they differ from the event positions with deposit contact)
        xf, rf = dep.xdep[isdep, 0], dep.radius[isdep]
        thick_final = float(np.max(xf + rf)) - electrode
        low = float(np.min(xf - rf)) - electrode      # below 0: overlap with the electrode
        low = low if low < -1e-6 * float(rf.max()) else 0.0   # (not float32 noise)
    if ndep and thick_final > 0:
        edges = electrode + np.linspace(low, thick_final, args.slabs + 1)
        phi = packing_profile(xf, rf, edges, area)
        vol = float(np.sum(4.0 / 3.0 * np.pi * rf ** 3))
        phi_mean = vol / (area * (thick_final - low))
        mid = 0.5 * (edges[1:] + edges[:-1])
        _write_csv(out / "packing_profile.csv",
                   ["x_lo_m", "x_hi_m", "x_mid_m", "distance_from_electrode_m", "phi"],
                   zip(edges[:-1], edges[1:], mid, mid - electrode, phi),
                   ["%.10g", "%.10g", "%.10g", "%.10g", "%.8g"])
        plot_profile(out / "packing_profile.png", edges, phi, electrode)
        written += ["packing_profile.csv", "packing_profile.png"]
    else:
        _warn("no deposited particle: no packing profile")

    # velocity (Fig 3)
    if args.particles:
        try:
            chosen = [int(v) for v in args.particles.split(",") if v.strip()]
        except ValueError:
            raise AnalyzeError(f"--particles: expected comma-separated atom ids, "
                               f"got {args.particles!r}") from None
        missing = [i for i in chosen if i not in set(dep.ids.tolist())]
        if missing:
            raise AnalyzeError(f"--particles: no atom id(s) {missing} in the dump")
    else:
        order_r = np.argsort(dep.radius, kind="stable")
        picks = sorted({order_r[0], order_r[len(order_r) // 2], order_r[-1]},
                       key=lambda k: dep.radius[k])
        chosen = [int(dep.ids[k]) for k in picks]
    vel_note = ""
    if traj.velocities is None:
        vel_note = "no vx vy vz in the dump: no velocity plot"
        _warn(vel_note)
    elif vinf is None:
        vel_note = "no v_inf: no velocity plot (give --vinf)"
        _warn(vel_note)
    else:
        kk = [int(np.flatnonzero(dep.ids == i)[0]) for i in chosen]
        vnorm = -traj.velocities[:, kk, 0] / vinf      # towards the electrode at x = xlo
        tau0 = _tau0(scene, dep.radius[kk])
        rows = [(t, int(dep.ids[k]), dep.radius[k], traj.velocities[f, k, 0], vnorm[f, j])
                for f, t in enumerate(traj.times) for j, k in enumerate(kk)]
        _write_csv(out / "velocity.csv", ["time_s", "id", "radius_m", "vx_m_s", "v_over_vinf"],
                   rows, ["%.17g", "%d", "%.10g", "%.8g", "%.8g"])
        plot_velocity(out / "velocity.png", traj.times, vnorm, [int(dep.ids[k]) for k in kk],
                      dep.radius[kk], tau0)
        written += ["velocity.csv", "velocity.png"]
        if (traj.times > 0).sum() < 2:
            _warn("fewer than 2 frames with t > 0: the velocity plot is nearly empty "
                  "(dump more often)")

    # snapshots (Fig 2)
    snaps = _snapshot_frames(args.snapshots, traj, dep)
    rrange = (float(dep.radius.min()), float(dep.radius.max()))
    snap_rows = []
    for k, (treq, f) in enumerate(snaps):
        label = chr(ord("a") + k) if k < 26 else str(k)
        tf = float(traj.times[f])
        if traj.deptime is not None:
            deposited = traj.deptime[f] >= 0
        else:
            deposited = np.isfinite(dep.time) & (dep.time <= tf)
        name = f"snapshots_{k:02d}.png"
        plot_snapshot(out / name, label, tf, traj.positions[f][:, :2], traj.positions[f][:, 2],
                      dep.radius, deposited,
                      traj.box, electrode, rrange)
        snap_rows.append((k, treq, f, int(traj.steps[f]), tf, int(deposited.sum()), name))
        written.append(name)
    _write_csv(out / "snapshots.csv",
               ["index", "requested_time_s", "frame", "step", "frame_time_s", "n_deposited",
                "file"], snap_rows, ["%d", "%.10g", "%d", "%d", "%.17g", "%d", "%s"])
    written.append("snapshots.csv")

    # summary
    L = []
    L.append(f"epd analyze: {traj.path}")
    L.append(f"  frames: {traj.times.size} (steps {traj.steps[0]} .. {traj.steps[-1]}, "
             f"t = {traj.times[0]:.6g} .. {traj.times[-1]:.6g} s; times from {traj.time_source})"
             + ("  [TRUNCATED: last whole frame used]" if traj.truncated else ""))
    L.append(f"  atoms: {n}, radius {dep.radius.min() * 1e6:.4g} .. {dep.radius.max() * 1e6:.4g} "
             f"um; electrode at x = {electrode:.6g} m; box y-z area {area:.6g} m^2")
    L.append(f"  deposition times from: "
             + (f"deposition log {log.path} ({log.time.size} events)" if log else
                f"dump column {traj.time_column} (last frame)"))
    L.append(f"  v_inf = {vinf:.6g} m/s ({vinf_how})" if vinf else "  v_inf: unavailable")
    L.append(f"  deposited: {ndep} of {n}"
             + (f", first at t = {np.nanmin(dep.time):.6g} s, last at t = "
                f"{np.nanmax(dep.time):.6g} s" if ndep else ""))
    if ndep:
        faces = {}
        for tc in dep.touched[isdep]:
            key = "unknown" if tc == 0 else FACE_NAMES.get(int(tc), "particle")
            faces[key] = faces.get(key, 0) + 1
        L.append("  touched: " + ", ".join(f"{k} {v}" for k, v in sorted(faces.items())))
    def _rho(v: float) -> str:
        return f"{v:+.3f}" if np.isfinite(v) else "n/a"

    L.append(f"  Spearman rank correlation over the {ndep} deposited particles: deposition time "
             f"vs radius {_rho(rho_r)}, vs initial x {_rho(rho_x)}, delay vs radius "
             f"{_rho(rho_d)}" + (" (needs 3 or more)" if ndep < 3 else ""))
    L.append(f"  size classes ({nclasses}, equal width in R):")
    L.append("    class   R range (um)        n  dep   mean t_dep (s)   mean order"
             "   mean delay (s)")
    for row in table:
        L.append(f"    {row['size_class']:5d}   {row['r_lo'] * 1e6:7.3f}-{row['r_hi'] * 1e6:<8.3f}"
                 f"  {row['n']:4d} {row['n_deposited']:4d}   {row['mean_deposition_time']:14.6g}"
                 f"   {row['mean_order']:10.3f}   {row['mean_delay']:14.6g}")
    L.append(f"  deposit thickness: {thick[-1] * 1e6:.6g} um at the events, "
             f"{thick_final * 1e6:.6g} um in the final positions; mean packing fraction over "
             f"it {phi_mean:.4g}")
    if vel_note:
        L.append(f"  velocity: {vel_note}")
    else:
        L.append(f"  velocity plot for ids {','.join(map(str, chosen))}")
    L.append("  snapshots: " + ", ".join(f"{r[6]} (t = {r[4]:.4g} s, {r[5]} deposited)"
                                          for r in snap_rows))
    L.append(f"  outputs in {out}: {' '.join(written)} summary.txt")
    text = "\n".join(L)
    (out / "summary.txt").write_text(text + "\n")
    return text


def cmd_analyze(args: argparse.Namespace) -> int:
    try:
        print(analyze(args))
    except AnalyzeError as err:
        print(f"epd analyze: {err}", file=sys.stderr)
        return 1
    except OSError as err:
        where = f"{err.filename}: " if err.filename else ""
        print(f"epd analyze: {where}{err.strerror or err}", file=sys.stderr)
        return 1
    return 0


def register(subparsers) -> None:
    p = subparsers.add_parser(
        "analyze", help="analyse a deposition run: dump + deposition log -> CSV, PNG, summary",
        description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument("dump", help="LAMMPS dump custom file (id type radius x y z vx vy vz f_ID)")
    p.add_argument("--log", help="deposition log of fix epd/integrate "
                   "(default: deposition.ID.log or deposition.log next to the dump, if present)")
    p.add_argument("--out", help="output folder (default: DUMP's folder/analysis)")
    p.add_argument("--electrode", type=float, metavar="XLO",
                   help="x of the electrode plane (default: the box's xlo)")
    p.add_argument("--vinf", type=float, help="terminal speed v_inf (m/s) for v/v_inf")
    p.add_argument("--efield", type=float, help="|E| (V/m) for v_inf by Eq 3 (default 100)")
    p.add_argument("--zeta", type=float, help="zeta potential (V) (default 1e-3; sign ignored)")
    p.add_argument("--viscosity", type=float, help="viscosity (Pa s) (default 1e-3)")
    p.add_argument("--permittivity", type=float, help="relative permittivity (default 78)")
    p.add_argument("--density", type=float, default=2500.0,
                   help="particle density (kg/m^3) for tau0 of the Eq 24 curves (default 2500)")
    p.add_argument("--fluid-density", type=float, default=1000.0,
                   help="fluid density (kg/m^3) for tau0 (default 1000)")
    p.add_argument("--particles", help="atom ids for the velocity plot, e.g. 3,17,42 "
                   "(default: the smallest, the median and the largest particle)")
    p.add_argument("--snapshots", default="auto",
                   help="times (s) of the snapshot pictures, e.g. 0,1.5,3, or auto (default: "
                   "start, 1/3 and 2/3 of the final number deposited, end)")
    p.add_argument("--classes", type=int, default=5, help="number of radius classes (default 5)")
    p.add_argument("--slabs", type=int, default=50,
                   help="number of slabs of the packing profile (default 50)")
    p.add_argument("--time-column", help="dump column with the deposition time "
                   "(default: the only f_NAME column)")
    p.add_argument("--dt", type=float, help="time step, when the dump has no ITEM: TIME")
    p.add_argument("--thermo", help="LAMMPS log with Step and Time thermo columns, when the "
                   "dump has no ITEM: TIME (default: log.lammps next to the dump)")
    # argparse takes "-1e-3" for an option (its negative-number pattern has no exponent):
    # widen the pattern so that --zeta -1e-3 and --electrode -2e-4 work (--zeta=-1e-3 always does)
    if hasattr(p, "_negative_number_matcher"):
        p._negative_number_matcher = re.compile(
            r"^-(\d+\.?\d*|\.\d+)([eE][-+]?\d+)?$")
    p.set_defaults(func=cmd_analyze)


def main(argv: list[str] | None = None) -> int:
    """`epd analyze ...` on its own (python -m epd_tools.analyze ARGS), without the other
    subcommands of epd_tools.cli."""
    parser = argparse.ArgumentParser(prog="epd")
    register(parser.add_subparsers(dest="command", required=True))
    args = parser.parse_args(["analyze", *(sys.argv[1:] if argv is None else argv)])
    return args.func(args)


if __name__ == "__main__":
    sys.exit(main())
