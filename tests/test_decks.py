"""The example decks of inputs/: each runs (a short variant, through -var overrides of its
scene parameters), gives one physical number that is cheap to check, has its scene parameters
as `variable NAME index VALUE` lines at the top, and has a reference log of a real run.

The full-length runs are the reference logs inputs/log.DATE.NAME.g++.1 (see the main job).
"""

from __future__ import annotations

import math
import re
from pathlib import Path

import numpy as np
import pytest

import epd_reference as ref
from lammps_runner import REPO, read_dump, run_lammps

INPUTS = REPO / "inputs"
DECKS = ["demo", "terminal_velocity", "speedup", "wall_approach", "headon", "paper_epd",
         "polydisperse_10k", "dense_2k"]

# the paper's parameters (section 3.1), the defaults of every deck
MU, EPS_R, ZETA, EX = 1e-3, 78.0, -1e-3, 100.0
RHO_P, RHO_F = 2500.0, 1000.0
V_INF = float(ref.v_inf(EX, ZETA, EPS_R, MU))       # Eq 3, signed (negative: towards -x)


def deck_text(name: str) -> str:
    return (INPUTS / f"in.{name}").read_text()


def run_deck(name: str, workdir: Path, extra: str = "", **variables):
    """Runs inputs/in.NAME (plus `extra` commands appended) with -var overrides."""
    args: list[str] = []
    for key, value in variables.items():
        args += ["-var", key, str(value)]
    res = run_lammps(deck_text(name) + extra, workdir, args=tuple(args), timeout=120)
    assert res.returncode == 0
    assert not res.error_lines, res.error_lines
    return res


# --------------------------------------------------------------------------------------------
# deck conventions
# --------------------------------------------------------------------------------------------

def strip_comment(line: str) -> str:
    """The line up to a `#` that is not inside quotes (LAMMPS comment rule)."""
    quote = None
    for k, ch in enumerate(line):
        if quote:
            if ch == quote:
                quote = None
        elif ch in "\"'":
            quote = ch
        elif ch == "#":
            return line[:k]
    return line


def commands(text: str) -> list[str]:
    """The deck's commands: comments stripped, & continuations joined, blank lines dropped."""
    out, buf = [], ""
    for line in text.splitlines():
        line = strip_comment(line).rstrip()
        if line.endswith("&"):
            buf += line[:-1] + " "
            continue
        line = (buf + line).strip()
        buf = ""
        if line:
            out.append(line)
    return out


@pytest.mark.no_plugin
@pytest.mark.parametrize("name", DECKS)
def test_deck_scene_parameters_at_top(name):
    """The deck opens with its scene parameters: `variable NAME index VALUE` lines before any
    other command, and no index variable further down (everything is overridable with -var)."""
    cmds = commands(deck_text(name))
    index_re = re.compile(r"^variable\s+(\w+)\s+index\s+\S+")
    head = []
    for c in cmds:
        m = index_re.match(c)
        if not m:
            break
        head.append(m.group(1))
    assert len(head) >= 5, f"in.{name}: only {len(head)} index variables at the top"
    assert len(set(head)) == len(head), f"in.{name}: duplicate scene parameters"
    later = [c for c in cmds[len(head):] if index_re.match(c)]
    assert not later, f"in.{name}: index variables after the scene parameters: {later}"


@pytest.mark.no_plugin
@pytest.mark.parametrize("name", DECKS)
def test_deck_has_reference_log(name):
    """A reference log of a real run, LAMMPS naming: log.DATE.NAME.g++.1 (one rank)."""
    logs = sorted(INPUTS.glob(f"log.*.{name}.g++.1"))
    assert logs, f"no inputs/log.*.{name}.g++.1"
    text = logs[-1].read_text()
    assert text.startswith("LAMMPS ("), logs[-1]
    assert "ERROR" not in text, logs[-1]
    assert re.search(r"^Loop time of \S+ on 1 procs for \d+ steps", text, re.M), logs[-1]
    assert "Total wall time" in text, f"{logs[-1]} is not a complete run"
    assert logs[-1].stat().st_size < 1_000_000, f"{logs[-1]} is larger than 1 MB"


# --------------------------------------------------------------------------------------------
# short runs with one physical check each
# --------------------------------------------------------------------------------------------

def test_terminal_velocity_eq3_eq4(workdir):
    """in.terminal_velocity, fix epd/integrate: the three particles (1, 5, 50 um) end at the
    terminal velocity of Eq 3 (run 1) and Eq 4 (run 2) to round-off; the thermo's own v_inf
    (LAMMPS variables) agree with the numpy reference."""
    kappa = 2e5
    radii = np.array([1e-6, 5e-6, 50e-6])
    res = run_deck("terminal_velocity", workdir, kappa=kappa)
    v3 = V_INF
    v4 = ref.v_inf(EX, ZETA, EPS_R, MU, kappa=kappa, R=radii)
    for run, expect in ((0, np.full(3, v3)), (1, v4)):
        th = res.thermo(run)
        for k in range(3):
            assert th[f"v_vinf{k + 1}"][-1] == pytest.approx(expect[k], rel=1e-13)
            assert th[f"v_vx{k + 1}"][-1] == pytest.approx(expect[k], rel=1e-9)
        # exact speed-up curve (Eq 24) at every step, not only at the end
        assert np.max(th["v_err"]) < 1e-12
    # Eq 4 differs from Eq 3 for kappa R = 0.2 .. 10
    assert np.all(np.abs(v4 / v3 - 1.0) > 1e-2)


def test_terminal_velocity_explicit(workdir):
    """The same deck with fix nve/sphere: the small particle reaches v_inf as well."""
    res = run_deck("terminal_velocity", workdir, scheme="explicit", tend_tau0=0.05)
    th = res.thermo(0)
    assert th["v_vx1"][-1] == pytest.approx(V_INF, rel=1e-9)
    th = res.thermo(1)
    assert th["v_vx1"][-1] == pytest.approx(th["v_vinf1"][-1], rel=1e-9)


TABLE2_TAU0 = {1e-6: 0.67e-6, 5e-6: 16.7e-6, 50e-6: 1.67e-3}    # paper, Table 2 (3 digits)


@pytest.mark.parametrize("radius", sorted(TABLE2_TAU0))
def test_speedup_tau0(workdir, radius):
    """in.speedup with fix epd/integrate at dt = tau0: v and x follow Eq 24, and the speed-up
    time read off the velocity at t = tau0 is tau0 of Eq 25 (with the added mass), the value
    of the paper's Table 2."""
    res = run_deck("speedup", workdir, scheme="fixed", R=radius, dt_tau0=1.0)
    th = res.thermo()
    tau = float(ref.tau0(radius, RHO_P, MU, RHO_F))
    t, x, v = th["Time"], th["v_xp"], th["v_vp"]
    assert t[-1] == pytest.approx(10 * tau, rel=1e-12)
    k = int(np.argmin(np.abs(t - tau)))
    assert t[k] == pytest.approx(tau, rel=1e-12)
    tau_measured = -t[k] / math.log(1.0 - v[k] / V_INF)
    assert tau_measured == pytest.approx(tau, rel=1e-9)
    assert tau_measured == pytest.approx(TABLE2_TAU0[radius], rel=6e-3)
    np.testing.assert_allclose(v, ref.free_particle_velocity(t, V_INF, tau), rtol=0,
                               atol=1e-12 * abs(V_INF))
    np.testing.assert_allclose(x, ref.free_particle_position(t, 0.0, V_INF, tau), rtol=0,
                               atol=1e-12 * abs(V_INF) * tau)


def test_speedup_explicit(workdir):
    """in.speedup, explicit nve/sphere: first-order accurate speed-up (error ~ dt/tau0)."""
    res = run_deck("speedup", workdir, scheme="explicit", tend_tau0=2, dt_tau0=0.01)
    th = res.thermo()
    tau = float(ref.tau0(1e-6, RHO_P, MU, RHO_F))
    err = np.max(np.abs(th["v_vp"] - ref.free_particle_velocity(th["Time"], V_INF, tau)))
    assert err / abs(V_INF) < 0.02


def read_deposition_log(path: Path) -> dict[int, list[float]]:
    out = {}
    for line in path.read_text().splitlines():
        if line.startswith("#") or not line.strip():
            continue
        w = line.split()
        out[int(w[1])] = [float(v) for v in w]
    return out


def test_wall_approach_time(workdir):
    """in.wall_approach (default: R = 50 um, adapt xfrac 0.05): the time to reach h = 1e-3 R
    is the overdamped t(h) = [(h0 - h) + R ln(h0/h)] / v_inf (Eqs 5, 19) within 1e-3, in
    well under 1000 steps."""
    res = run_deck("wall_approach", workdir, nthermo=10)
    R, h0, h = 50e-6, 50e-6, 50e-9
    tref = ((h0 - h) + R * math.log(h0 / h)) / abs(V_INF)
    dep = read_deposition_log(workdir / "deposition.log")
    assert list(dep) == [1]
    t = dep[1][0]
    assert abs(t / tref - 1.0) < 1e-3
    assert dep[1][3] == pytest.approx(R + h, rel=1e-12)       # frozen at the target gap
    steps = res.thermo()["Step"][-1]
    assert steps < 1000


def test_headon_time(workdir):
    """in.headon (default: R = 5 um, lubrication only, adapt): the time to reach h = 1e-2 R
    is the overdamped t(h) = [(h0 - h) + (R/4) ln(h0/h)] / v_inf (Eqs 5, 8) within 2e-3."""
    res = run_deck("headon", workdir)
    th = res.thermo()
    R = 5e-6
    h0, h = R, 1e-2 * R
    tref = ((h0 - h) + 0.25 * R * math.log(h0 / h)) / abs(V_INF)
    t, gap = th["Time"], th["v_gap"]
    assert gap[-1] <= h < gap[-2]
    tc = t[-2] + (t[-1] - t[-2]) * (gap[-2] - h) / (gap[-2] - gap[-1])
    assert abs(tc / tref - 1.0) < 2e-3


def test_headon_vdw_capture(workdir):
    """in.headon -var vdw 1: van der Waals attraction (Eq 16) captures the particle at the gap
    floor (1.001 hmin) in less than half the time lubrication alone would take to get there
    (the attraction outgrows the lubrication resistance at small gaps)."""
    res = run_deck("headon", workdir, vdw=1)
    th = res.thermo()
    R, hmin = 5e-6, 4e-10
    hcap = 1.001 * hmin
    assert th["v_gap"][-1] <= hcap * (1 + 1e-12)
    t_lub = ((R - hcap) + 0.25 * R * math.log(R / hcap)) / abs(V_INF)
    assert 0.5 * R / abs(V_INF) < th["Time"][-1] < 0.5 * t_lub


def test_demo_field_force(workdir):
    """in.demo, short: the total field force (f_epd[1]) is q_eff E summed with Eq 7; the
    particles move towards the electrode and none faster than v_inf."""
    extra = ("\nwrite_dump all custom final.dump id radius x vx modify sort id "
             "format float %.17g\n")
    res = run_deck("demo", workdir, extra=extra, natoms=6, nsteps=2000, nthermo=500)
    th = res.thermo()
    (frame,) = read_dump(workdir / "final.dump")
    assert frame["id"].size == 6
    zeta, ex = -0.02, 1e6
    f_field = float(np.sum(ref.q_eff(frame["radius"], zeta, EPS_R))) * ex
    assert th["f_epd[1]"][0] == pytest.approx(f_field, rel=1e-12)
    assert th["f_epd[1]"][-1] == pytest.approx(f_field, rel=1e-12)
    vinf = abs(float(ref.v_inf(ex, zeta, EPS_R, MU)))
    assert np.all(frame["vx"] < 0.0)
    assert np.all(np.abs(frame["vx"]) <= vinf * (1 + 1e-9))


def test_paper_epd_short(workdir):
    """in.paper_epd with 10 particles for at most 200 steps: the deposition log has one line
    per deposited particle (f_integ of the final dump); those on the electrode are frozen at
    the gap hmin from it, at the overdamped travel time with electrode lubrication,
    (x0 - 2R)/v_inf + [(R - hmin) + R ln(R/hmin)]/v_inf, within 2e-3."""
    run_deck("paper_epd", workdir, natoms=10, maxsteps=200, ndump=0, nthermo=100)
    (final,) = read_dump(workdir / "dump.paper_epd.final")
    dep = read_deposition_log(workdir / "deposition.log")
    assert len(dep) == np.count_nonzero(final["f_integ"] >= 0)
    first = read_dump(workdir / "dump.paper_epd")[0]
    hmin = 4e-10
    on_electrode = {tag: e for tag, e in dep.items() if e[6] == -1}
    assert len(on_electrode) >= 1
    for tag, (t, _, R, x, _, _, touched) in on_electrode.items():
        assert x == pytest.approx(R + hmin, rel=1e-12)
        x0 = first["x"][first["id"] == tag][0]
        t_od = ((x0 - 2 * R) + (R - hmin) + R * math.log(R / hmin)) / abs(V_INF)
        assert abs(t / t_od - 1.0) < 2e-3


def test_polydisperse_short(workdir):
    """in.polydisperse_10k with 300 particles in a 1.5 mm box for 20 steps: it runs, with
    every particle created and the steps taken."""
    res = run_deck("polydisperse_10k", workdir, natoms=300, maxsteps=20, L=1.5e-3, ndump=0,
                   nthermo=10)
    log = res.log.read_text()
    m = re.search(r"^Loop time of \S+ on 1 procs for (\d+) steps with (\d+) atoms", log, re.M)
    assert m and int(m.group(1)) == 20 and int(m.group(2)) == 300
    th = res.thermo()
    assert np.all(th["Dt"] > 0) and np.all(np.isfinite(th["Dt"]))
    (frame,) = read_dump(workdir / "dump.polydisperse_10k.final")
    assert frame["id"].size == 300
    assert np.all((frame["radius"] >= 1e-6) & (frame["radius"] <= 50e-6))
    assert np.mean(frame["vx"]) < 0.0                          # driven towards x = 0
