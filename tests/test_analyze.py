"""`epd analyze` (tools/epd_tools/analyze.py): trajectory analysis of a deposition run.

Most tests write small dumps and deposition logs with numpy and check the outputs against
independent numpy computations (rank correlation, size-class means, deposition order, number
deposited and thickness against time, packing profile of known arrangements, v/v_inf); they do
not run LAMMPS (marked no_plugin).  The command runs through analyze.main (the `epd analyze`
parser on its own, as `python -m epd_tools.analyze`), so that the tests do not depend on the
other subcommands that epd_tools.cli imports.  Bad input must give one "epd analyze: ..." line
and a non-zero exit, never a traceback; a truncated last frame is dropped with a warning.  One test
runs a short LAMMPS deposition (6 particles, fix epd/field + fix epd/integrate deposit freeze)
and analyses its dump and log.
"""

from __future__ import annotations

import csv
import math
import struct
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

from epd_tools import analyze, core, deplog, deposition, plots
from epd_tools import dump as dumpmod
from lammps_runner import read_dump, run_lammps

COLUMNS = ["id", "type", "radius", "x", "y", "z", "vx", "vy", "vz", "f_dep"]
PNG_SIZE = (640, 480)      # plots.FIG_SIZE * plots.DPI


# ------------------------------------------------------------------------------------------
# helpers

def write_dump(path: Path, frames, columns=COLUMNS, box=((0.0, 1e-3),) * 3, time_item=True):
    """frames: list of (step, time, data) with data an (n, len(columns)) array."""
    with open(path, "w") as out:
        for step, time, data in frames:
            if time_item:
                out.write(f"ITEM: TIME\n{time:.17g}\n")
            out.write(f"ITEM: TIMESTEP\n{step}\nITEM: NUMBER OF ATOMS\n{len(data)}\n")
            out.write("ITEM: BOX BOUNDS ff pp pp\n")
            for lo, hi in box:
                out.write(f"{lo:.17g} {hi:.17g}\n")
            out.write("ITEM: ATOMS " + " ".join(columns) + "\n")
            np.savetxt(out, np.asarray(data, dtype=float), fmt="%.17g")


def write_log(path: Path, time, ids, radius, x, touched):
    rows = np.column_stack([time, ids, radius, x, touched])
    order = np.argsort(time, kind="stable")
    with open(path, "w") as out:
        out.write("# time(s) id radius(m) x y z touched (atom id; -1..-6 electrode xlo xhi ylo "
                  "yhi zlo zhi)\n")
        np.savetxt(out, rows[order], fmt="%.17g")


def read_csv(path: Path) -> dict[str, np.ndarray]:
    with open(path) as f:
        rows = list(csv.reader(f))
    header, body = rows[0], rows[1:]
    out = {}
    for j, name in enumerate(header):
        col = [r[j] for r in body]
        try:
            out[name] = np.array([float(v) if v != "" else np.nan for v in col])
        except ValueError:
            out[name] = np.array(col)
    return out


def png_size(path: Path) -> tuple[int, int]:
    data = Path(path).read_bytes()
    assert data[:8] == b"\x89PNG\r\n\x1a\n", f"{path} is not a PNG"
    assert data[12:16] == b"IHDR"
    return struct.unpack(">II", data[16:24])


def check_png(path: Path) -> None:
    import matplotlib.image as mpimg

    assert path.is_file(), f"missing {path}"
    assert path.stat().st_size > 5000, f"{path} is suspiciously small"
    assert png_size(path) == PNG_SIZE
    img = mpimg.imread(path)
    assert img.shape[:2] == PNG_SIZE[::-1]
    assert float(img[..., :3].std()) > 0.01, f"{path} is blank"


def independent_ranks(values) -> np.ndarray:
    """Ranks without ties (continuous data): argsort of argsort."""
    return np.argsort(np.argsort(values)).astype(float) + 1


def spearman_no_ties(x, y) -> float:
    rx, ry = independent_ranks(x), independent_ranks(y)
    n = len(rx)
    return 1 - 6 * float(np.sum((rx - ry) ** 2)) / (n * (n * n - 1))


def run_cli(*args) -> subprocess.CompletedProcess:
    return subprocess.run([sys.executable, "-m", "epd_tools.analyze", *map(str, args)],
                          capture_output=True, text=True, timeout=300)


def assert_clean_error(res: subprocess.CompletedProcess, *words: str) -> str:
    assert res.returncode != 0, res.stdout + res.stderr
    assert "Traceback" not in res.stderr, res.stderr
    errors = [line for line in res.stderr.splitlines() if line.strip()
              and not line.startswith("epd analyze: warning:")]
    assert len(errors) == 1, res.stderr
    assert errors[0].startswith("epd analyze: "), res.stderr
    for w in words:
        assert w.lower() in errors[0].lower(), errors[0]
    return errors[0]


# ------------------------------------------------------------------------------------------
# a synthetic scene with known deposition times

VINF = 1e-4
L = 1e-3


def synthetic_scene(tmp_path: Path, n=40, ndeposit=34, seed=7):
    rng = np.random.default_rng(seed)
    radius = rng.uniform(1e-6, 50e-6, n)
    x0 = rng.uniform(100e-6, 900e-6, n)
    y, z = rng.uniform(0, L, n), rng.uniform(0, L, n)
    # travel time + a size-dependent delay + noise; the last n - ndeposit never arrive
    tdep = (x0 - radius) / VINF + 2e9 * radius ** 2 + rng.uniform(0, 0.5, n)
    never = rng.permutation(n)[: n - ndeposit]
    tdep[never] = np.inf
    ids = np.arange(1, n + 1)
    t_end = float(np.max(tdep[np.isfinite(tdep)])) + 1.0
    times = np.array([0.0, 0.25 * t_end, 0.5 * t_end, t_end])
    tau = 1e-2 * (radius / 50e-6) ** 2
    frames = []
    for k, t in enumerate(times):
        done = tdep <= t
        x = np.where(done, radius, x0 - VINF * t)
        x = np.maximum(x, radius * 1.001)
        x[done] = radius[done]
        vx = np.where(done, 0.0, -VINF * (1 - np.exp(-t / tau)))
        col = np.where(done, tdep, -1.0)
        data = np.column_stack([ids, np.ones(n), radius, x, y, z, vx, np.zeros(n), np.zeros(n),
                                col])
        frames.append((10 * k, t, data))
    dump = tmp_path / "dump.scene"
    write_dump(dump, frames)
    dep = np.isfinite(tdep)
    logdir = tmp_path / "logs"
    logdir.mkdir()
    log = logdir / "events.log"
    write_log(log, tdep[dep], ids[dep], radius[dep],
              np.column_stack([radius[dep], y[dep], z[dep]]), -np.ones(dep.sum()))
    return dict(dump=dump, log=log, radius=radius, x0=x0, tdep=tdep, ids=ids, times=times,
                frames=frames, y=y, z=z)


@pytest.mark.no_plugin
@pytest.mark.parametrize("with_log", [True, False])
def test_synthetic_scene_tables(tmp_path, capsys, with_log):
    s = synthetic_scene(tmp_path)
    out = tmp_path / "out"
    args = [str(s["dump"]), "--out", str(out), "--vinf", str(VINF), "--classes", "4"]
    if with_log:
        args += ["--log", str(s["log"])]
    assert analyze.main(args) == 0
    printed = capsys.readouterr().out

    radius, tdep, ids = s["radius"], s["tdep"], s["ids"]
    dep = np.isfinite(tdep)
    table = read_csv(out / "deposition.csv")
    np.testing.assert_array_equal(table["id"], ids)
    np.testing.assert_allclose(table["radius_m"], radius, rtol=1e-15)
    np.testing.assert_allclose(table["x0_m"], s["x0"], rtol=1e-6)   # float32 in MDAnalysis
    np.testing.assert_allclose(table["deposition_time_s"][dep], tdep[dep], rtol=1e-15)
    assert np.isnan(table["deposition_time_s"][~dep]).all()
    # order: 1 = first deposited; 0 for the others
    order = np.zeros(len(ids))
    order[dep] = independent_ranks(tdep[dep])
    np.testing.assert_array_equal(table["order"], order)
    if with_log:
        assert (table["touched"][dep] == -1).all()
    # delay = t - (x0 - R)/v_inf (electrode at the box's xlo = 0, first frame at t = 0)
    np.testing.assert_allclose(table["delay_s"][dep],
                               (tdep - (s["x0"] - radius) / VINF)[dep], rtol=1e-5, atol=1e-4)

    # Spearman rank correlations against an independent formula
    corr = read_csv(out / "correlation.csv")
    rho = dict(zip(zip(corr["quantity"], corr["versus"]), corr["spearman"]))
    assert rho[("deposition_time", "radius")] == pytest.approx(
        spearman_no_ties(radius[dep], tdep[dep]), abs=2e-6)
    assert rho[("deposition_time", "x0")] == pytest.approx(
        spearman_no_ties(s["x0"][dep], tdep[dep]), abs=2e-6)
    delay = tdep - (s["x0"] - radius) / VINF
    assert rho[("delay", "radius")] == pytest.approx(
        spearman_no_ties(radius[dep], delay[dep]), abs=2e-6)
    assert rho[("delay", "radius")] > 0.9          # the built-in size effect is found
    assert f"{rho[('deposition_time', 'radius')]:+.3f}" in printed

    # size classes: 4 equal-width classes over [min R, max R]
    classes = read_csv(out / "size_classes.csv")
    edges = np.linspace(radius.min(), radius.max(), 5)
    for c in range(4):
        member = (radius >= edges[c]) & ((radius < edges[c + 1]) if c < 3 else True)
        np.testing.assert_array_equal(table["size_class"][member], c + 1)
        md = member & dep
        assert classes["n"][c] == member.sum()
        assert classes["n_deposited"][c] == md.sum()
        assert classes["mean_deposition_time_s"][c] == pytest.approx(tdep[md].mean(), rel=1e-9)
        assert classes["mean_order"][c] == pytest.approx(order[md].mean(), abs=1e-4)
    np.testing.assert_allclose(classes["r_lo_m"], edges[:-1], rtol=1e-5)

    # number deposited and thickness (particles rest on the electrode: x + R = 2R)
    hist = read_csv(out / "deposited_vs_time.csv")
    k = np.argsort(tdep[dep])
    np.testing.assert_allclose(hist["time_s"][1:], tdep[dep][k], rtol=1e-15)
    np.testing.assert_array_equal(hist["n_deposited"], np.arange(dep.sum() + 1))
    thick = np.maximum.accumulate(2 * radius[dep][k])
    np.testing.assert_allclose(hist["thickness_m"][1:], thick, rtol=1e-6)
    assert hist["n_deposited"][0] == 0 and hist["thickness_m"][0] == 0

    # packing profile: integrates to the deposited volume / box area
    prof = read_csv(out / "packing_profile.csv")
    dx = prof["x_hi_m"] - prof["x_lo_m"]
    vol = np.sum(4 / 3 * np.pi * radius[dep] ** 3)
    assert np.sum(prof["phi"] * dx) * L * L == pytest.approx(vol, rel=1e-6)
    assert prof["x_lo_m"][0] == 0 and prof["x_hi_m"][-1] == pytest.approx(thick[-1], rel=1e-6)

    # velocity: -vx / v_inf of the default particles (smallest, median, largest)
    vel = read_csv(out / "velocity.csv")
    chosen = sorted(set(vel["id"].astype(int)))
    by_r = np.argsort(radius)
    assert set(chosen) == {ids[by_r[0]], ids[by_r[len(ids) // 2]], ids[by_r[-1]]}
    for step, t, data in s["frames"]:
        for i in chosen:
            row = (vel["id"] == i) & np.isclose(vel["time_s"], t, rtol=1e-15, atol=0)
            assert row.sum() == 1
            expect = -data[i - 1, 6] / VINF
            assert vel["v_over_vinf"][row][0] == pytest.approx(expect, abs=1e-6)

    # pictures
    for name in ("deposited_vs_time.png", "packing_profile.png", "velocity.png"):
        check_png(out / name)
    snaps = read_csv(out / "snapshots.csv")
    assert len(snaps["file"]) >= 3
    assert snaps["frame"][0] == 0 and snaps["frame"][-1] == 3
    for name in snaps["file"]:
        check_png(out / name)
    assert (out / "summary.txt").read_text().strip() == printed.strip()


@pytest.mark.no_plugin
def test_snapshots_at_chosen_times_and_particles(tmp_path, capsys):
    s = synthetic_scene(tmp_path, n=10, ndeposit=10)
    out = tmp_path / "out"
    t = s["times"]
    rc = analyze.main([str(s["dump"]), "--log", str(s["log"]), "--out", str(out),
                   "--efield", "100", "--zeta", "-1e-3", "--viscosity", "1e-3",
                   "--permittivity", "78", "--particles", "3,5",
                   "--snapshots", f"{t[0]},{0.9 * t[1]},{t[3]}"])
    assert rc == 0
    snaps = read_csv(out / "snapshots.csv")
    np.testing.assert_array_equal(snaps["frame"], [0, 1, 3])     # nearest frames
    np.testing.assert_allclose(snaps["frame_time_s"], t[[0, 1, 3]])
    dep_at = [np.sum(s["tdep"] <= t[k]) for k in (0, 1, 3)]
    np.testing.assert_array_equal(snaps["n_deposited"], dep_at)
    for k in range(3):
        check_png(out / f"snapshots_{k:02d}.png")
    vel = read_csv(out / "velocity.csv")
    assert set(vel["id"].astype(int)) == {3, 5}
    # v_inf from Eq 3 through the C++ core
    vinf = core.smoluchowski_speed(core.Scene(efield=100, zeta=1e-3, viscosity=1e-3,
                                              rel_permittivity=78))
    row = (vel["id"] == 3) & (vel["time_s"] == t[1])
    assert vel["v_over_vinf"][row][0] == pytest.approx(-s["frames"][1][2][2, 6] / vinf,
                                                       rel=1e-6)
    assert f"v_inf = {vinf:.6g} m/s" in capsys.readouterr().out


# ------------------------------------------------------------------------------------------
# statistics and geometry

@pytest.mark.no_plugin
def test_rank_correlation_with_ties():
    rng = np.random.default_rng(3)
    x = rng.integers(0, 6, 50).astype(float)        # many ties
    y = x + rng.integers(0, 4, 50)
    ranks = deposition.rankdata(x)
    # average ranks of ties, built by hand
    expect = np.empty(50)
    for v in np.unique(x):
        below = np.sum(x < v)
        count = np.sum(x == v)
        expect[x == v] = below + (count + 1) / 2
    np.testing.assert_array_equal(ranks, expect)
    rx, ry = deposition.rankdata(x), deposition.rankdata(y)
    pearson = np.sum((rx - rx.mean()) * (ry - ry.mean())) / math.sqrt(
        np.sum((rx - rx.mean()) ** 2) * np.sum((ry - ry.mean()) ** 2))
    assert deposition.spearman(x, y) == pytest.approx(pearson, abs=1e-14)
    z = rng.normal(size=30)
    assert deposition.spearman(z, z ** 3) == pytest.approx(1.0)
    assert deposition.spearman(z, -z) == pytest.approx(-1.0)
    assert math.isnan(deposition.spearman([1, 2], [2, 1]))
    assert math.isnan(deposition.spearman([1, 1, 1], [1, 2, 3]))
    stats = pytest.importorskip("scipy.stats")
    assert deposition.spearman(x, y) == pytest.approx(stats.spearmanr(x, y)[0], abs=1e-12)
    np.testing.assert_allclose(deposition.rankdata(y), stats.rankdata(y))


@pytest.mark.no_plugin
def test_sphere_slab_volumes_exact():
    R = 3e-6
    # one sphere at x = R: the slabs over [0, 2R] hold its whole volume
    edges = np.linspace(0.0, 2 * R, 7)
    v = deposition.sphere_slab_volumes([R], [R], edges)[0]
    assert v.sum() == pytest.approx(4 / 3 * np.pi * R ** 3, rel=1e-13)
    # each slab against a fine midpoint quadrature of pi (R^2 - (x - xc)^2)
    for k in range(6):
        xs = np.linspace(edges[k], edges[k + 1], 20001)
        mid = 0.5 * (xs[1:] + xs[:-1])
        quad = np.sum(np.pi * (R ** 2 - (mid - R) ** 2)) * (xs[1] - xs[0])
        assert v[k] == pytest.approx(quad, rel=1e-7)
    # spherical caps: a slab cutting the sphere at its centre holds half of it
    half = deposition.sphere_slab_volumes([0.0], [R], [-5 * R, 0.0, 5 * R])[0]
    np.testing.assert_allclose(half, [2 / 3 * np.pi * R ** 3] * 2, rtol=1e-13)
    # slabs that miss the sphere are empty; many spheres, vectorised
    rng = np.random.default_rng(1)
    xc, r = rng.uniform(0, 1e-4, 200), rng.uniform(1e-6, 1e-5, 200)
    edges = np.linspace(-2e-5, 1.2e-4, 41)
    vol = deposition.sphere_slab_volumes(xc, r, edges)
    assert vol.shape == (200, 40)
    assert (vol >= 0).all()
    np.testing.assert_allclose(vol.sum(axis=1), 4 / 3 * np.pi * r ** 3, rtol=1e-11)
    phi = deposition.packing_profile(xc, r, edges, area=1e-8)
    assert np.sum(phi * np.diff(edges)) * 1e-8 == pytest.approx(np.sum(4 / 3 * np.pi * r ** 3))


@pytest.mark.no_plugin
def test_packing_profile_one_sphere_on_the_electrode(tmp_path):
    """One sphere of radius R at x = R: phi(x) integrates to V / A and follows the circle."""
    R, A_side = 10e-6, 100e-6
    data = np.array([[1, 1, R, R, 50e-6, 50e-6, 0, 0, 0, 0.5]])
    dump = tmp_path / "one.dump"
    write_dump(dump, [(0, 0.0, data)], box=((0.0, 100e-6), (0.0, A_side), (0.0, A_side)))
    out = tmp_path / "out"
    assert analyze.main([str(dump), "--out", str(out), "--vinf", "1e-5",
                     "--slabs", "20"]) == 0
    prof = read_csv(out / "packing_profile.csv")
    dx = prof["x_hi_m"] - prof["x_lo_m"]
    assert len(dx) == 20
    np.testing.assert_allclose(dx, 2 * R / 20, rtol=1e-6)
    V = 4 / 3 * np.pi * R ** 3
    assert np.sum(prof["phi"] * dx) == pytest.approx(V / A_side ** 2, rel=1e-7)
    # slab k: pi [R^2 (b - a) - ((b - R)^3 - (a - R)^3)/3] / (A dx)
    a, b = prof["x_lo_m"], prof["x_hi_m"]
    exact = np.pi * (R ** 2 * (b - a) - ((b - R) ** 3 - (a - R) ** 3) / 3) / (A_side ** 2 * dx)
    np.testing.assert_allclose(prof["phi"], exact, rtol=1e-5)   # centre x is float32
    hist = read_csv(out / "deposited_vs_time.csv")
    assert hist["thickness_m"][-1] == pytest.approx(2 * R)
    check_png(out / "packing_profile.png")


# ------------------------------------------------------------------------------------------
# reading dumps with MDAnalysis

@pytest.mark.no_plugin
@pytest.mark.parametrize("convention", ["x y z", "xs ys zs"])
def test_positions_unscaled_si_with_box_origin(tmp_path, convention):
    """Coordinates come back in metres (no unit conversion), the box origin restored."""
    box = np.array([[-2e-4, 3e-4], [1e-4, 5e-4], [-1e-3, 1e-3]])
    rng = np.random.default_rng(5)
    n = 7
    x = rng.uniform(box[:, 0], box[:, 1], (n, 3))
    ids = rng.permutation(np.arange(1, n + 1))           # unsorted, as a parallel dump
    cols = ["id", "type", "radius", *convention.split(), "vx", "vy", "vz", "f_int"]
    coords = (x - box[:, 0]) / (box[:, 1] - box[:, 0]) if convention == "xs ys zs" else x
    data = np.column_stack([ids, np.ones(n), ids * 1e-6, coords, -ids * 1e-5, np.zeros((n, 2)),
                            -np.ones(n)])
    dump = tmp_path / "d.lammpstrj"
    write_dump(dump, [(0, 0.0, data), (5, 2.5e-3, data)], columns=cols,
               box=[tuple(b) for b in box])
    traj = dumpmod.read_dump(dump)
    order = np.argsort(ids)
    np.testing.assert_array_equal(traj.ids, np.arange(1, n + 1))
    # MDAnalysis keeps x - xlo in float32: absolute error ~ 6e-8 of the box length
    np.testing.assert_allclose(traj.positions[1], x[order], rtol=0, atol=2.4e-7 * 2e-3)
    np.testing.assert_allclose(traj.radius, np.arange(1, n + 1) * 1e-6, rtol=1e-15)
    np.testing.assert_allclose(traj.velocities[0][:, 0], -np.arange(1, n + 1) * 1e-5, rtol=1e-6)
    np.testing.assert_array_equal(traj.times, [0.0, 2.5e-3])
    assert traj.time_column == "f_int"
    np.testing.assert_array_equal(traj.box, box)


@pytest.mark.no_plugin
def test_frame_times_from_dt_without_time_item(tmp_path):
    data = np.array([[1, 1, 1e-6, 5e-4, 5e-4, 5e-4, 0, 0, 0, -1]])
    dump = tmp_path / "d.dump"
    write_dump(dump, [(0, 0, data), (100, 0, data), (250, 0, data)], time_item=False)
    traj = dumpmod.read_dump(dump, dt=1e-6)
    np.testing.assert_allclose(traj.times, [0, 1e-4, 2.5e-4])
    assert "dt" in traj.time_source


@pytest.mark.no_plugin
def test_deposition_log_runs_appended(tmp_path, capsys):
    """fix epd/integrate appends to an existing log: a restart continues it (joined), a rerun
    repeats the atom ids (only the last run is used, with a warning)."""
    head = "# time(s) id radius(m) x y z touched\n"
    first = "1.5 1 1e-6 1e-6 0 0 -1\n2.5 2 2e-6 2e-6 0 0 -1\n"
    cont = "3.5 3 3e-6 3e-6 0 0 -1\n"
    log = tmp_path / "restart.log"
    log.write_text(head + first + head + cont)
    dl = deplog.read_deposition_log(log)
    np.testing.assert_array_equal(dl.id, [1, 2, 3])
    assert "warning" not in capsys.readouterr().err
    rerun = tmp_path / "rerun.log"
    rerun.write_text(head + first + head + "1.25 1 1e-6 1e-6 0 0 -1\n")
    dl = deplog.read_deposition_log(rerun)
    np.testing.assert_array_equal(dl.id, [1])
    np.testing.assert_array_equal(dl.time, [1.25])
    assert "using the last one" in capsys.readouterr().err
    empty = tmp_path / "empty.log"
    empty.write_text(head)
    assert deplog.read_deposition_log(empty).time.size == 0


# ------------------------------------------------------------------------------------------
# bad input

def _one_atom_frames(nframes=3, cols=COLUMNS):
    row = {"id": 1, "type": 1, "radius": 1e-6, "x": 5e-4, "y": 5e-4, "z": 5e-4, "vx": -1e-5,
           "vy": 0, "vz": 0, "f_dep": -1, "f_other": 0, "diameter": 2e-6}
    data = np.array([[row[c] for c in cols], [row[c] if c != "id" else 2 for c in cols]])
    return [(k, 1e-3 * k, data) for k in range(nframes)]


@pytest.mark.no_plugin
def test_bad_input_missing_dump(tmp_path):
    assert_clean_error(run_cli(tmp_path / "nope.dump"), "no such dump file")


@pytest.mark.no_plugin
def test_bad_input_dump_without_radius(tmp_path):
    cols = [c for c in COLUMNS if c != "radius"]
    dump = tmp_path / "d.dump"
    write_dump(dump, _one_atom_frames(cols=cols), columns=cols)
    assert_clean_error(run_cli(dump, "--vinf", 1e-5), "no radius column")


@pytest.mark.no_plugin
@pytest.mark.parametrize("content", ["", "\n\n", "ITEM: TIMESTEP\n0\nITEM: NUMBER OF ATOMS\n0\n"
                                     "ITEM: BOX BOUNDS ff pp pp\n0 1\n0 1\n0 1\n"
                                     "ITEM: ATOMS id type radius x y z\n"])
def test_bad_input_empty_dump(tmp_path, content):
    dump = tmp_path / "empty.dump"
    dump.write_text(content)
    assert_clean_error(run_cli(dump, "--vinf", 1e-5), "empty dump")


@pytest.mark.no_plugin
def test_bad_input_not_a_dump_and_cut_first_frame(tmp_path):
    junk = tmp_path / "junk.dump"
    junk.write_text("this is not a dump\n1 2 3\n")
    assert_clean_error(run_cli(junk, "--vinf", 1e-5), "not a LAMMPS dump")
    good = tmp_path / "good.dump"
    write_dump(good, _one_atom_frames(1))
    cut = tmp_path / "cut.dump"
    cut.write_bytes(good.read_bytes()[:-30])
    assert_clean_error(run_cli(cut, "--vinf", 1e-5), "no complete frame")


@pytest.mark.no_plugin
@pytest.mark.parametrize("cut", [5, 40, 150])
def test_truncated_last_frame_is_dropped_with_a_warning(tmp_path, cut):
    good = tmp_path / "good.dump"
    write_dump(good, _one_atom_frames(4))
    dump = tmp_path / "cut.dump"
    dump.write_bytes(good.read_bytes()[:-cut])          # inside the atoms / the header
    out = tmp_path / "out"
    res = run_cli(dump, "--vinf", 1e-5, "--out", out)
    assert res.returncode == 0, res.stderr
    assert "Traceback" not in res.stderr
    warn = [line for line in res.stderr.splitlines() if "truncated" in line]
    assert len(warn) == 1 and warn[0].startswith("epd analyze: warning:"), res.stderr
    assert "3 whole frame(s)" in warn[0]
    assert "TRUNCATED" in res.stdout
    snaps = read_csv(out / "snapshots.csv")
    assert snaps["frame"][-1] == 2 and snaps["step"][-1] == 2
    assert len(read_csv(out / "velocity.csv")["time_s"]) == 3 * 2


@pytest.mark.no_plugin
def test_bad_input_logs_and_options(tmp_path):
    dump = tmp_path / "d.dump"
    write_dump(dump, _one_atom_frames())
    assert_clean_error(run_cli(dump, "--log", tmp_path / "missing.log"),
                       "no such deposition log")
    bad_log = tmp_path / "bad.log"
    bad_log.write_text("# header\n1 2 3\n4 5 6\n")
    assert_clean_error(run_cli(dump, "--log", bad_log), "not a deposition log")
    words = tmp_path / "words.log"
    words.write_text("# header\na b c d e f g\n")
    assert_clean_error(run_cli(dump, "--log", words), "not a deposition log")
    # no deposition time anywhere
    cols = [c for c in COLUMNS if c != "f_dep"]
    nodep = tmp_path / "nodep" / "d.dump"
    nodep.parent.mkdir()
    write_dump(nodep, _one_atom_frames(cols=cols), columns=cols)
    assert_clean_error(run_cli(nodep, "--vinf", 1e-5), "no deposition times")
    # two f_ columns: ambiguous without --time-column
    cols = COLUMNS + ["f_other"]
    two = tmp_path / "two" / "d.dump"
    two.parent.mkdir()
    write_dump(two, _one_atom_frames(cols=cols), columns=cols)
    assert_clean_error(run_cli(two, "--vinf", 1e-5), "--time-column")
    assert_clean_error(run_cli(two, "--time-column", "f_nope"), "no column")
    assert_clean_error(run_cli(dump, "--vinf", 1e-5, "--efield", 100), "either --vinf")
    assert_clean_error(run_cli(dump, "--vinf", 1e-5, "--particles", "1,99"), "99")
    assert_clean_error(run_cli(dump, "--vinf", 1e-5, "--snapshots", "soon"), "--snapshots")
    res = run_cli(two, "--time-column", "f_dep", "--vinf", 1e-5, "--out", tmp_path / "o")
    assert res.returncode == 0, res.stderr


# ------------------------------------------------------------------------------------------
# end to end: a real LAMMPS deposition

# Six particles at distinct (y, z), electrode at x = 0, a strong field (v_inf = 1.4 mm/s) so
# the run is short; particle 2 is behind particle 1 (same y, z) and lands on it.  The
# integrator is exact for free flight at any step, so a first run of short fixed steps samples
# the speed-up of the large particles (tau0 up to 1.7 ms) for Fig 3; the adaptive run follows.
DECK = """\
units si
atom_style sphere
boundary f p p
newton on
comm_modify vel yes
region box block 0 6e-4 0 4e-4 0 4e-4
create_box 1 box
create_atoms 1 single 1.5e-4 1.0e-4 1.0e-4 units box
create_atoms 1 single 4.0e-4 1.0e-4 1.0e-4 units box
create_atoms 1 single 3.0e-4 3.0e-4 1.0e-4 units box
create_atoms 1 single 2.5e-4 1.0e-4 3.0e-4 units box
create_atoms 1 single 4.5e-4 3.0e-4 3.0e-4 units box
create_atoms 1 single 2.0e-4 2.0e-4 2.0e-4 units box
set atom 1 diameter 4e-5
set atom 2 diameter 2e-5
set atom 3 diameter 1e-4
set atom 4 diameter 1e-5
set atom 5 diameter 6e-5
set atom 6 diameter 3e-5
set group all density 2500
velocity all set 0 0 0
pair_style epd/lubricate 1e-3 cutoff 1.0 hmin 4e-10
pair_coeff * *
neighbor 1e-5 bin
neigh_modify every 1 delay 0 check yes
fix epd all epd/field efield 2e6 0 0 zeta -1e-3 viscosity 1e-3 permittivity 78 &
    fluid_density 1000 wall xlo 0.0
fix int all epd/integrate deposit freeze hmin 4e-10 log deposition.int.log
thermo_style custom step time dt f_int
thermo_modify format float %.17g
thermo 10
dump d all custom 1 dump.epd id type radius x y z vx vy vz f_int
dump_modify d time yes sort id format float %.17g
dump d2 all custom 10 dump.notime id type radius x y z vx vy vz f_int
dump_modify d2 sort id format float %.17g
timestep 1e-4
run 100 post no
unfix int
fix int all epd/integrate adapt 0.05 1e-12 1e-2 deposit freeze hmin 4e-10 log deposition.int.log
variable ndep equal f_int
fix stop all halt 1 v_ndep >= 6 error continue
run 100000
write_dump all custom final.epd id radius f_int modify sort id format float %.17g
"""
E_FIELD, RADII = 2e6, np.array([20, 10, 50, 5, 30, 15]) * 1e-6


def test_end_to_end_lammps_deposition(workdir, capsys):
    run_lammps(DECK, workdir, timeout=300)
    log = np.loadtxt(workdir / "deposition.int.log", ndmin=2)
    assert log.shape == (6, 7), "every particle deposits"
    frames = read_dump(workdir / "dump.epd")
    out = workdir / "analysis"
    rc = analyze.main([str(workdir / "dump.epd"), "--out", str(out),
                   "--efield", str(E_FIELD), "--zeta", "-1e-3", "--viscosity", "1e-3",
                   "--permittivity", "78", "--particles", "4,1,3"])
    assert rc == 0
    printed = capsys.readouterr().out
    assert "deposition.int.log" in printed          # found next to the dump
    assert "deposited: 6 of 6" in printed

    table = read_csv(out / "deposition.csv")
    ids = table["id"].astype(int)
    np.testing.assert_array_equal(ids, np.arange(1, 7))
    np.testing.assert_allclose(table["radius_m"], RADII, rtol=1e-12)
    tlog = dict(zip(log[:, 1].astype(int), log[:, 0]))
    np.testing.assert_allclose(table["deposition_time_s"], [tlog[i] for i in ids], rtol=1e-15)
    # the f_int column of the final state holds the same times
    (final,) = read_dump(workdir / "final.epd")
    np.testing.assert_allclose(final["f_int"], [tlog[i] for i in ids], rtol=1e-12)
    np.testing.assert_array_equal(table["order"], independent_ranks(table["deposition_time_s"]))
    touched = dict(zip(log[:, 1].astype(int), log[:, 6].astype(int)))
    assert touched[2] == 1 and all(touched[i] == -1 for i in (1, 3, 4, 5, 6))
    np.testing.assert_array_equal(table["touched"], [touched[i] for i in ids])
    corr = read_csv(out / "correlation.csv")
    assert corr["spearman"][0] == pytest.approx(
        spearman_no_ties(RADII, table["deposition_time_s"]), abs=2e-6)

    # thickness: particle 3 (R = 50 um) on the electrode, gap hmin
    hist = read_csv(out / "deposited_vs_time.csv")
    top = np.maximum.accumulate((log[:, 3] + log[:, 2])[np.argsort(log[:, 0])])
    np.testing.assert_allclose(hist["thickness_m"][1:], top, rtol=1e-9)
    assert hist["thickness_m"][-1] == pytest.approx(100e-6 + 4e-10, rel=1e-6)
    prof = read_csv(out / "packing_profile.csv")
    vol = np.sum(4 / 3 * np.pi * RADII ** 3)
    assert np.sum(prof["phi"] * (prof["x_hi_m"] - prof["x_lo_m"])) * 16e-8 == pytest.approx(
        vol, rel=1e-5)

    # Fig 3: the large particles' speed-up follows Eq 24 (free particles, far from the wall)
    scene = core.Scene(efield=E_FIELD, zeta=1e-3, viscosity=1e-3, rel_permittivity=78)
    vinf = core.smoluchowski_speed(scene)
    vel = read_csv(out / "velocity.csv")
    assert set(vel["id"].astype(int)) == {1, 3, 4}
    for i in (1, 3):
        tau0 = float(core.speed_up_time(scene, RADII[i - 1]))
        rows = (vel["id"] == i) & (vel["time_s"] > 0) & (vel["time_s"] < 5 * tau0)
        assert rows.sum() >= 2
        expect = 1 - np.exp(-vel["time_s"][rows] / tau0)
        np.testing.assert_allclose(vel["v_over_vinf"][rows], expect, atol=1e-5)
        # and equals the dump's vx (float64 reading, independent of MDAnalysis)
        vx = np.array([f["vx"][i - 1] for f in frames])
        np.testing.assert_allclose(vel["v_over_vinf"][vel["id"] == i], -vx / vinf,
                                   rtol=1e-6, atol=1e-9)

    for name in ("deposited_vs_time.png", "packing_profile.png", "velocity.png"):
        check_png(out / name)
    snaps = read_csv(out / "snapshots.csv")
    assert len(snaps["file"]) == 4 and snaps["n_deposited"][0] == 0
    assert snaps["n_deposited"][-1] == 6
    for name in snaps["file"]:
        check_png(out / name)

    # the second dump has no ITEM: TIME: frame times from the thermo log (Step, Time)
    out2 = workdir / "analysis_notime"
    assert analyze.main([str(workdir / "dump.notime"), "--out", str(out2),
                     "--log", str(workdir / "deposition.int.log"), "--vinf", str(vinf)]) == 0
    assert "times from Step/Time of the thermo log" in capsys.readouterr().out
    blocks = (workdir / "dump.epd").read_text().split("ITEM: TIME\n")[1:]
    step_time = {int(b.split("\n")[2]): float(b.split("\n")[0]) for b in blocks}
    notime = dumpmod.read_dump(workdir / "dump.notime")
    assert notime.time_column == "f_int" and notime.steps.size >= 10
    np.testing.assert_allclose(notime.times, [step_time[int(st)] for st in notime.steps],
                               rtol=1e-12)
    snaps2 = read_csv(out2 / "snapshots.csv")
    np.testing.assert_allclose(snaps2["frame_time_s"],
                               [step_time[int(st)] for st in snaps2["step"]], rtol=1e-12)
