"""Reading LAMMPS `dump custom` text files: a header scan of our own (frame times from
ITEM: TIME, the box origin, truncated last frames, clean messages), then MDAnalysis's
LAMMPSDUMP reader for the per-atom data."""

from __future__ import annotations

import dataclasses
import re
import tempfile
import warnings
from pathlib import Path

import numpy as np

from .errors import AnalyzeError, warn as _warn

_TIME_COLUMN = re.compile(r"^f_[A-Za-z0-9_]+$")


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
