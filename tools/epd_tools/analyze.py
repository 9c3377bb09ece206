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
  coordination.csv/.png   per deposited sphere: contacts with other deposited spheres (surface
                          gap <= --contact-gap), touches the electrode; histogram (freud)
  rdf.csv/.png            g(r) and n(r) of the deposited centres (freud)
  deposit_3d_radius.png, deposit_3d_time.png, deposition_3d.gif
                          rendered spheres coloured by radius / deposition time, and a movie of
                          the dump frames (OVITO, headless; --no-3d: none; without a renderer a
                          warning says why and everything else is written)
  summary.txt             the printed summary

Bad input (missing file, dump without a radius column, empty dump, ...) gives one message
"epd analyze: ..." and exit status 1; a truncated last frame is dropped with a warning.
"""

from __future__ import annotations

import argparse
import math
import re
import sys
from pathlib import Path

import numpy as np

from . import scene as _scene
from .deplog import read_deposition_log
from .deposition import (Deposition, class_table, deposition_history, deposition_table,
                         packing_profile, spearman)
from .dump import Trajectory, read_dump
from . import render, structure
from .analyze_io import write_csv
from .errors import AnalyzeError, warn as _warn
from .plots import plot_history, plot_profile, plot_snapshot, plot_velocity

FACE_NAMES = {-1: "xlo", -2: "xhi", -3: "ylo", -4: "yhi", -5: "zlo", -6: "zhi"}
PAPER = _scene.paper()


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
        how += (": the paper's scene defaults (inputs/paper_scene.toml); set --efield ...")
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
    write_csv(out / "deposition.csv",
               ["id", "radius_m", "x0_m", "deposition_time_s", "order", "size_class", "touched",
                "delay_s"], rows, ["%d", "%.17g", "%.7g", "%.17g", "%d", "%d", "%d", "%.7g"])
    written.append("deposition.csv")

    # correlations
    rho_r = spearman(dep.radius[isdep], dep.time[isdep])
    rho_x = spearman(dep.x0[isdep], dep.time[isdep])
    rho_d = spearman(dep.radius[isdep], dep.delay[isdep])
    ndep = int(isdep.sum())
    write_csv(out / "correlation.csv", ["quantity", "versus", "spearman", "n"],
               [("deposition_time", "radius", rho_r, ndep), ("deposition_time", "x0", rho_x, ndep),
                ("delay", "radius", rho_d, int(np.isfinite(dep.delay[isdep]).sum()))],
               ["%s", "%s", "%.6f", "%d"])
    written.append("correlation.csv")

    # size classes
    table = class_table(dep, nclasses)
    write_csv(out / "size_classes.csv",
               ["size_class", "r_lo_m", "r_hi_m", "n", "n_deposited", "mean_deposition_time_s",
                "mean_order", "mean_delay_s"],
               [tuple(row.values()) for row in table],
               ["%d", "%.6g", "%.6g", "%d", "%d", "%.10g", "%.4f", "%.6g"])
    written.append("size_classes.csv")

    # number deposited and thickness vs time
    t_hist, n_hist, thick = deposition_history(dep, electrode)
    write_csv(out / "deposited_vs_time.csv", ["time_s", "n_deposited", "thickness_m"],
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
        write_csv(out / "packing_profile.csv",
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
        write_csv(out / "velocity.csv", ["time_s", "id", "radius_m", "vx_m_s", "v_over_vinf"],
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
    write_csv(out / "snapshots.csv",
               ["index", "requested_time_s", "frame", "step", "frame_time_s", "n_deposited",
                "file"], snap_rows, ["%d", "%.10g", "%d", "%d", "%.17g", "%d", "%s"])
    written.append("snapshots.csv")

    # deposit structure (freud) and 3D pictures (OVITO)
    struct_line = "no deposited particle"
    if ndep:
        files, struct_line = structure.write(out, dep.ids[isdep], dep.xdep[isdep], rf, traj.box, electrode,
                                             args.contact_gap)
        written += files
    render_line = "not asked for (--no-3d)"
    if not args.no_3d:
        files, render_line = render.write(out, traj, dep)
        written += files

    # summary
    L = []
    L.append(f"epd analyze: {traj.path}")
    L.append(f"  frames: {traj.times.size} (steps {traj.steps[0]} .. {traj.steps[-1]}, "
             f"t = {traj.times[0]:.6g} .. {traj.times[-1]:.6g} s; times from {traj.time_source})"
             + ("  [TRUNCATED: last whole frame used]" if traj.truncated else ""))
    L.append(f"  atoms: {n}, radius {dep.radius.min() * 1e6:.4g} .. {dep.radius.max() * 1e6:.4g} "
             f"um; electrode at x = {electrode:.6g} m; box y-z area {area:.6g} m^2")
    L.append("  deposition times from: "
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
    L.append(f"  deposit structure: {struct_line}")
    L.append(f"  3D pictures: {render_line}")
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
    p.add_argument("--efield", type=float, help="|E| (V/m) for v_inf by Eq 3 (default: "
                   f"{PAPER['efield']:g}, inputs/paper_scene.toml as every default here)")
    p.add_argument("--zeta", type=float,
                   help=f"zeta potential (V) (default {abs(PAPER['zeta']):g}; sign ignored)")
    p.add_argument("--viscosity", type=float,
                   help=f"viscosity (Pa s) (default {PAPER['viscosity']:g})")
    p.add_argument("--permittivity", type=float,
                   help=f"relative permittivity (default {PAPER['permittivity']:g})")
    p.add_argument("--density", type=float, default=PAPER["rho_p"],
                   help="particle density (kg/m^3) for tau0 of the Eq 24 curves "
                   "(default %(default)g)")
    p.add_argument("--fluid-density", type=float, default=PAPER["rho_f"],
                   help="fluid density (kg/m^3) for tau0 (default %(default)g)")
    p.add_argument("--particles", help="atom ids for the velocity plot, e.g. 3,17,42 "
                   "(default: the smallest, the median and the largest particle)")
    p.add_argument("--snapshots", default="auto",
                   help="times (s) of the snapshot pictures, e.g. 0,1.5,3, or auto (default: "
                   "start, 1/3 and 2/3 of the final number deposited, end)")
    p.add_argument("--classes", type=int, default=5, help="number of radius classes (default 5)")
    p.add_argument("--slabs", type=int, default=50,
                   help="number of slabs of the packing profile (default 50)")
    p.add_argument("--contact-gap", type=float, default=1e-8, metavar="H",
                   help="largest surface gap of a contact for the coordination numbers (m; "
                   "default %(default)g: the deposit holds contacts at hmin)")
    p.add_argument("--no-3d", action="store_true",
                   help="no 3D pictures and movie (OVITO)")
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
