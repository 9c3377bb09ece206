"""`epd plan`, the scene planner (tools/epd_tools/plan.py).

The planner takes every physics number from the C++ core; the checks here are independent:
the paper's printed values (Table 2, the host notes' scales) and the paper's formulas
(Table 1, Eqs 3-14, 25) evaluated by hand with numpy.  The deck tests run the generated deck
with .venv/bin/lmp; everything else is marked no_plugin.
"""

from __future__ import annotations

import argparse
import json
import math
import subprocess

import numpy as np
import pytest

from epd_tools import plan as planmod
from lammps_runner import LMP, REPO, read_dump

EPD = REPO / ".venv" / "bin" / "epd"

# the paper's parameters (section 2.3; zeta magnitude 1 mV)
EPS0 = 8.8541878128e-12
KB = 1.380649e-23
E, ZETA, MU, EPS_R = 100.0, 1e-3, 1e-3, 78.0
RHO_P, RHO_F, A_H, G, T = 2500.0, 1000.0, 5e-20, 9.81, 298.15
V_INF = EPS0 * EPS_R * ZETA * E / MU                                       # Eq 3


def parse(argv):
    """The `plan` parser alone (independent of the other subcommands' modules)."""
    parser = argparse.ArgumentParser(prog="epd")
    sub = parser.add_subparsers(dest="command", required=True)
    planmod.register(sub)
    return parser.parse_args(["plan", *argv])


def make(argv=()):
    return planmod.make_plan(planmod.settings_from(parse(list(argv))))


def run_cli(argv, cwd=None):
    return subprocess.run([str(EPD), "plan", *argv], capture_output=True, text=True, cwd=cwd,
                          timeout=120)


@pytest.fixture(scope="module")
def paper():
    return make()


def per_radius(plan, radius):
    return next(p for p in plan["per_radius"] if math.isclose(p["radius"], radius))


def entry(plan, radius, debye, gap):
    return next(e for e in plan["force_ratios"]["entries"]
                if math.isclose(e["radius"], radius) and math.isclose(e["debye_length"], debye)
                and math.isclose(e["gap"], gap))


def force(plan, prefix):
    return next(f for f in plan["forces"] if f["name"].startswith(prefix))


# ------------------------------------------------------------------ paper's printed numbers

@pytest.mark.no_plugin
def test_table2_speed_up_times(paper):
    """Table 2: 0.67 us (1 um), 16.7 us (5 um), 1.67 ms (50 um), to the printed digits."""
    assert f"{per_radius(paper, 1e-6)['tau0'] * 1e6:.2f}" == "0.67"
    assert f"{per_radius(paper, 5e-6)['tau0'] * 1e6:.1f}" == "16.7"
    assert f"{per_radius(paper, 50e-6)['tau0'] * 1e3:.2f}" == "1.67"
    for r in (1e-6, 5e-6, 50e-6):     # Eq 25 by hand, rho = rho_p + rho_f/2
        hand = 2.0 * (RHO_P + RHO_F / 2.0) * r ** 2 / (9.0 * MU)
        assert per_radius(paper, r)["tau0"] == pytest.approx(hand, rel=1e-12)


@pytest.mark.no_plugin
def test_terminal_velocity_and_charge(paper):
    assert f"{paper['v_inf']:.2g}" == "6.9e-08"
    assert paper["v_inf"] == pytest.approx(V_INF, rel=1e-12)
    for e in paper["terminal_velocity_eq4"]:            # Eq 4 and Eq 6 by hand
        kr = e["radius"] / e["debye_length"]
        assert e["kappa_radius"] == pytest.approx(kr, rel=1e-12)
        assert e["v_inf_eq4"] == pytest.approx((6 + kr) / (9 + kr) * V_INF, rel=1e-12)
        q6 = 6 * np.pi * e["radius"] * EPS0 * EPS_R * ZETA * (6 + kr) / (9 + kr)
        assert e["q_eff_eq6"] == pytest.approx(q6, rel=1e-12)
    for p in paper["per_radius"]:                       # Eq 7
        assert p["q_eff_eq7"] == pytest.approx(6 * np.pi * p["radius"] * EPS0 * EPS_R * ZETA,
                                               rel=1e-12)


@pytest.mark.no_plugin
def test_peclet_and_gravity_field_ratio(paper):
    """Host notes: Pe ~ 0.3 at 1 um; gravity/field ratio 47 (1 um) to 1.2e5 (50 um)."""
    small, large = per_radius(paper, 1e-6), per_radius(paper, 50e-6)
    assert f"{small['peclet']:.1g}" == "0.3"
    assert small["peclet"] == pytest.approx(6 * np.pi * MU * 1e-12 * V_INF / (KB * T), rel=1e-12)
    assert f"{small['gravity_field_ratio']:.2g}" == "47"
    assert f"{large['gravity_field_ratio']:.2g}" == "1.2e+05"


# ------------------------------------------------------------------ Table 1 grid, by hand

@pytest.mark.no_plugin
def test_grid_has_36_combinations(paper):
    fr = paper["force_ratios"]
    assert fr["combinations"] == 36 == len(fr["entries"])
    assert len(fr["radii"]) * len(fr["debye_lengths"]) * len(fr["gaps"]) == 36


@pytest.mark.no_plugin
@pytest.mark.parametrize("radius,debye,gap", [(1e-6, 1e-9, 1e-9), (5e-6, 0.5e-9, 1e-7),
                                              (50e-6, 1e-9, 1e-5), (1e-6, 0.5e-9, 1e-4),
                                              (50e-6, 0.5e-9, 1e-9)])
def test_grid_entries_by_hand(paper, radius, debye, gap):
    """Table 1 and Eq 14 by hand; xi3 as Eq 10 over the Stokes drag at v_inf (Eqs 5, 3)."""
    r, h, kappa = radius, gap, 1.0 / debye
    e = entry(paper, r, debye, h)
    drag = 6 * np.pi * MU * r * V_INF                                          # Eq 5 at Eq 3
    f_vdw = 32 * A_H * r ** 6 / (3 * h ** 2 * (h + 4 * r) ** 2 * (h + 2 * r) ** 3)  # Eq 10
    hand = dict(
        xi1=EPS0 * EPS_R * ZETA * E / (MU * V_INF),
        xi2=3 * ZETA * np.exp(-kappa * h) / (2 * E * kappa * r * (h + 2 * r)),
        xi3=f_vdw / drag,
        xi4=r / (4 * h),
        xi5=2 * r ** 2 * G * (RHO_P - RHO_F) / (9 * EPS0 * EPS_R * ZETA * E),
        xi6=3 * r * ZETA / (2 * E * (h + 2 * r) ** 2),
        wall_lubrication=(6 * np.pi * MU * r ** 2 / h) / (6 * np.pi * MU * r))   # Eq 19 / Eq 5
    for name, value in hand.items():
        assert e[name] == pytest.approx(value, rel=1e-10, abs=1e-300), name
    # Table 1 prints 16/(3 pi) for xi3: three times the consistent 16/(9 pi)
    printed = 16 * A_H * r ** 5 / (3 * np.pi * EPS0 * EPS_R * ZETA * E * h ** 2 * (h + 4 * r) ** 2
                                   * (h + 2 * r) ** 3)
    assert printed == pytest.approx(3 * e["xi3"], rel=1e-10)


@pytest.mark.no_plugin
def test_lubrication_equals_drag_for_40um_particle_at_5um():
    """Section 2.2: for a 40 um diameter particle xi4 ~ 1 at a 5 um gap."""
    p = make(["--radii", "20e-6", "--gaps", "5e-6"])
    assert p["force_ratios"]["entries"][0]["xi4"] == pytest.approx(1.0, rel=1e-12)


# ------------------------------------------------------------------ section 2.3 conclusions

@pytest.mark.no_plugin
def test_double_layer_negligible_at_every_gap(paper):
    thr = paper["scene"]["threshold"]
    assert all(e["xi2"] < thr for e in paper["force_ratios"]["entries"])
    assert paper["conclusions"]["double_layer_negligible"]
    dl = force(paper, "double layer")
    assert not dl["needed"] and dl["max_ratio"] < thr    # also at the gap floor hmin


@pytest.mark.no_plugin
def test_lubrication_dominant_at_small_gaps(paper):
    """Conclusion 1: at the smallest gap the lubrication ratio is far above the drag and the
    field (xi1 = 1) and above both double-layer ratios, for every R and Debye length; it grows
    like 1/h; the planner includes it."""
    entries = paper["force_ratios"]["entries"]
    hsmall = min(e["gap"] for e in entries)
    thr = paper["scene"]["threshold"]
    small = [e for e in entries if e["gap"] == hsmall]
    assert len(small) == 6
    for e in small:
        assert e["xi4"] >= 1.0 / thr
        assert e["xi4"] > 10 * max(e["xi1"], e["xi2"], e["xi6"])
        assert e["wall_lubrication"] == pytest.approx(4 * e["xi4"])
    for e in small:       # largest lubrication ratio of each (R, Debye) series at the smallest gap
        series = [x["xi4"] for x in entries
                  if x["radius"] == e["radius"] and x["debye_length"] == e["debye_length"]]
        assert e["xi4"] == max(series)
    assert paper["conclusions"]["lubrication_dominates_drag_at_small_gaps"]
    assert force(paper, "lubrication")["needed"] and force(paper, "lubrication")["in_deck"]


@pytest.mark.no_plugin
def test_vdw_exceeds_lubrication_at_smallest_gap_is_reported(paper):
    """With Eq 10, van der Waals (~1/h^2) beats lubrication (~1/h) at h = 1 nm for every R: the
    paper's 'strongest force' wording does not hold against xi3; the planner says so."""
    small = [e for e in paper["force_ratios"]["entries"] if e["gap"] == 1e-9]
    assert all(e["xi3"] > e["xi4"] and e["largest"] == "xi3" for e in small)
    assert paper["conclusions"]["xi4_exceeds_at_smallest_gap"]["xi3"] is False
    assert any("strongest force at small gaps" in n for n in paper["notes"])
    assert any("16/(9 pi)" in n for n in paper["notes"])


@pytest.mark.no_plugin
def test_needed_forces_at_paper_settings(paper):
    needed = {f["name"].split(" (")[0].split(",")[0]: f["needed"] for f in paper["forces"]}
    assert needed == {"drag": True, "electric field": True, "gravity + buoyancy": True,
                      "lubrication": True, "van der Waals": True, "double layer": False,
                      "Brownian motion": True, "inertia": False, "direct contact": True}
    for f in paper["forces"]:
        assert f["reason"] and f["criterion"]


@pytest.mark.no_plugin
def test_threshold_changes_decisions():
    p = make(["--threshold", "0.5"])        # 1/Pe = 3.2 at 1 um: still needed; 0.126 at 5 um
    assert force(p, "Brownian")["needed"]
    p = make(["--threshold", "0.5", "--rmin", "5e-6"])
    assert not force(p, "Brownian")["needed"]
    assert not force(make(["--gravity", "0"]), "gravity")["needed"]


@pytest.mark.no_plugin
def test_zeta10_variant_includes_the_double_layer():
    """|zeta| = 10 mV: v_inf x10, xi3 and xi5 /10, xi2 x10 (0.028 at R = 1 um, 1/kappa = 1 nm,
    h = 1 nm) -> needed, and in the deck (pair epd/yukawa); --without double_layer leaves it
    out with a warning."""
    p = make(["--zeta10"])
    assert p["scene"]["zeta"] == -10e-3
    assert p["v_inf"] == pytest.approx(10 * V_INF, rel=1e-12)
    assert per_radius(p, 1e-6)["gravity_field_ratio"] == pytest.approx(
        per_radius(make(), 1e-6)["gravity_field_ratio"] / 10, rel=1e-12)
    dl = force(p, "double layer")
    assert dl["needed"] and dl["in_deck"] and dl["status"] == "included"
    assert "epd/yukawa" in dl["style"]
    # the largest xi2 of the scene: Table 1 at the smallest radius, largest Debye length, hmin
    h, R, k = p["scene"]["hmin"], 1e-6, 1e9
    xi2 = 3 * 10e-3 * math.exp(-k * h) / (2 * E * k * R * (h + 2 * R))
    assert dl["max_ratio"] == pytest.approx(xi2, rel=1e-12)
    assert dl["where"]["debye_length"] == pytest.approx(1e-9)
    assert not any("double layer" in w for w in p["warnings"])
    q = make(["--zeta10", "--without", "double_layer"])
    dq = force(q, "double layer")
    assert dq["needed"] and not dq["in_deck"] and "--without" in dq["status"]
    assert any("double layer" in w for w in q["warnings"])


SUBMICRON = ["--rmin", "1e-7", "--rmax", "5e-7", "--radii", "1e-7", "5e-7", "--debye-lengths",
             "1e-9", "--natoms", "5", "--box", "2e-5"]


@pytest.mark.no_plugin
def test_submicron_scene_deck_has_the_double_layer(tmp_path):
    """Submicron particles with a 1 nm Debye length (issue 10): xi2 ~ 0.5 at hmin, so the deck
    has pair epd/yukawa (cut-off Eq 20) and gives fix epd/field the Debye length (Eq 6); the
    paper's scene (xi2 < 1e-3) has neither."""
    deck = tmp_path / "in.sub"
    assert run_cli([*SUBMICRON, "--deck", str(deck)]).returncode == 0
    text = deck.read_text()
    assert "epd/yukawa cutoff ${dlcut} hmin ${hmin}" in text
    assert "pair_coeff      * * epd/yukawa" in text
    assert "variable        debye     index 1e-09" in text and "kappa ${kappa}" in text
    assert "variable        dlcut     index 1.0" in text
    p = make(SUBMICRON)
    assert force(p, "double layer")["in_deck"]
    assert any("selects Eq 6" in n for n in p["notes"])
    paper_deck = tmp_path / "in.paper"
    assert run_cli(["--deck", str(paper_deck)]).returncode == 0
    text = paper_deck.read_text()
    assert "epd/yukawa" not in text
    assert "${kappa}" not in text and "variable        debye" not in text
    lean = tmp_path / "in.lean"
    assert run_cli([*SUBMICRON, "--without", "double_layer", "--deck", str(lean)]).returncode == 0
    assert "epd/yukawa" not in lean.read_text() and "${kappa}" not in lean.read_text()


@pytest.mark.no_plugin
def test_cutoffs_and_time_steps(paper):
    c = paper["cutoffs"]
    assert c["pair_cutoff_factor"] == 1.0 and c["wall_cutoff_factor"] == 1.0
    assert c["largest_pair_gap"] == 50e-6 and c["neighbor_cutoff"] == pytest.approx(150e-6)
    for row in c["per_radius"]:
        assert row["xi4_at_cutoff"] == pytest.approx(0.25)
        assert row["wall_at_cutoff"] == pytest.approx(1.0)
        # R/(4h) = 0.01 at h = 25 R (dense scan: within its grid spacing)
        assert row["xi4_threshold_gap"] == pytest.approx(25 * row["radius"], rel=1e-2)
    t = paper["time_steps"]
    tau_min = 2.0 * (RHO_P + RHO_F / 2.0) * 1e-12 / (9.0 * MU)
    assert t["explicit"]["dt_tau0"] == pytest.approx(tau_min / 10)
    assert t["explicit"]["dt_surface"] == pytest.approx(tau_min * 4e-10 / 1e-6)
    assert t["explicit"]["steps"] > 1e11                # hours of deposition, sub-ns steps
    a = t["epd_integrate"]
    assert 0 < a["dtmin"] < a["dtmax"]
    # without gravity and Brownian motion dtmax = xfrac Rmin / v_inf
    p = make(["--without", "gravity", "brownian"])
    assert p["time_steps"]["epd_integrate"]["dtmax"] == pytest.approx(0.05 * 1e-6 / V_INF)


# ------------------------------------------------------------------ output formats

@pytest.mark.no_plugin
def test_text_output(capsys):
    assert planmod.cmd_plan(parse([])) == 0
    out = capsys.readouterr().out
    for word in ("Terminal velocity (Eq 3)", "Table 2", "36 combinations", "Cut-offs",
                 "Time steps", "Forces", "xi6", "Notes", "6.67e-07", "0.00167"):
        assert word in out, word


@pytest.mark.no_plugin
def test_json_output_from_the_cli():
    proc = run_cli(["--json"])
    assert proc.returncode == 0, proc.stderr
    data = json.loads(proc.stdout)
    for key in ("units", "scene", "v_inf", "per_radius", "terminal_velocity_eq4", "force_ratios",
                "cutoffs", "time_steps", "forces", "conclusions", "notes", "warnings"):
        assert key in data, key
    assert data["units"] == "SI"
    assert len(data["force_ratios"]["entries"]) == 36
    assert {"tau0", "q_eff_eq7", "peclet", "gravity_field_ratio"} <= set(data["per_radius"][0])
    assert {"xi1", "xi2", "xi3", "xi4", "xi5", "xi6"} <= set(data["force_ratios"]["entries"][0])
    assert data["v_inf"] == pytest.approx(V_INF, rel=1e-12)


@pytest.mark.no_plugin
def test_config_files(tmp_path):
    toml = tmp_path / "scene.toml"
    toml.write_text('viscosity = 2e-3\nradii = [1e-6, 5e-6]\ngravity-axis = "-x"\n'
                    'without = ["gravity"]\n')
    p = make(["--config", str(toml)])
    assert p["v_inf"] == pytest.approx(V_INF / 2, rel=1e-12)
    assert p["scene"]["gravity_axis"] == "-x" and len(p["force_ratios"]["entries"]) == 24
    p = make(["--config", str(toml), "--viscosity", "1e-3"])      # the command line wins
    assert p["v_inf"] == pytest.approx(V_INF, rel=1e-12)
    other = tmp_path / "other.toml"
    other.write_text("# a scene\nefield = 200   # V/m\ngaps = [1e-9, 1e-8]\n"
                     "debye_lengths = [1e-9]\nzeta10 = true\n")
    p = make(["--config", str(other)])
    assert p["v_inf"] == pytest.approx(20 * V_INF, rel=1e-12)
    assert p["force_ratios"]["combinations"] == 3 * 1 * 2
    # the paper's scene file is a config file, and gives the defaults
    assert make(["--config", str(REPO / "inputs" / "paper_scene.toml")]) == make([])


@pytest.mark.no_plugin
@pytest.mark.parametrize("argv,words", [
    (["--viscosity", "-1e-3"], ["--viscosity", "> 0"]),
    (["--zeta", "0"], ["--zeta", "non-zero"]),
    (["--threshold", "2"], ["--threshold", "(0, 1)"]),
    (["--rmin", "1e-4"], ["--rmin", "--rmax"]),
    (["--gaps", "1e-9", "-1e-8"], ["--gaps", "> 0"]),
    (["--config", "/nonexistent/scene.toml"], ["config file not found"]),
    (["--natoms", "100000", "--deck", "in.x"], ["do not fit"]),
])
def test_bad_input_gives_one_clear_message(tmp_path, argv, words):
    proc = run_cli(argv, cwd=tmp_path)
    assert proc.returncode != 0
    assert "Traceback" not in proc.stderr and proc.stdout == ""
    lines = proc.stderr.strip().splitlines()
    assert len(lines) == 1 and lines[0].startswith("epd plan: error:"), proc.stderr
    for w in words:
        assert w in lines[0]


@pytest.mark.no_plugin
@pytest.mark.parametrize("text,words", [
    ("viscosity = 1e-3\ncolour = 'red'\n", ["unknown key", "colour"]),
    ("viscosity = 'thick'\n", ["viscosity", "number"]),
    ("viscosity = \n", ["invalid TOML"]),
])
def test_bad_config_gives_one_clear_message(tmp_path, text, words):
    cfg = tmp_path / "bad.toml"
    cfg.write_text(text)
    proc = run_cli(["--config", str(cfg)])
    assert proc.returncode != 0 and "Traceback" not in proc.stderr
    lines = proc.stderr.strip().splitlines()
    assert len(lines) == 1 and lines[0].startswith("epd plan: error:"), proc.stderr
    for w in words:
        assert w in lines[0]


# ------------------------------------------------------------------ the deck

@pytest.mark.no_plugin
def test_deck_contains_only_needed_forces(tmp_path):
    deck = tmp_path / "in.scene"
    assert run_cli(["--deck", str(deck)]).returncode == 0
    text = deck.read_text()
    assert "epd/lubricate" in text and "epd/vdw" in text
    assert "gravity ${gx} ${gy} ${gz}" in text and "temperature ${temp}" in text
    assert "variable        inertia   index no" in text
    assert "units           si" in text and "%.17g" in text
    assert "fix             done all halt" in text
    assert "id type radius x y z vx vy vz f_integ" in text
    assert "variable        Emag      index 100.0" in text
    lean = tmp_path / "in.lean"
    assert run_cli(["--without", "gravity", "brownian", "vdw", "--deck", str(lean)]).returncode == 0
    text = lean.read_text()
    assert "epd/vdw" not in text and "gravity ${gx}" not in text and "temperature" not in text
    assert "epd/lubricate" in text


TINY = ["--natoms", "5", "--box", "2e-4", "--rmin", "2e-6", "--rmax", "5e-6"]


def _run_deck(deck, workdir, steps):
    proc = subprocess.run([str(LMP), "-in", deck.name, "-log", "log.lammps", "-var", "maxsteps",
                           str(steps), "-var", "nthermo", "10"], cwd=workdir,
                          capture_output=True, text=True, timeout=300,
                          stdin=subprocess.DEVNULL)
    out = proc.stdout + proc.stderr
    assert proc.returncode == 0, out[-3000:]
    assert "ERROR" not in out, out[-3000:]
    return out


def test_submicron_deck_with_double_layer_runs(workdir):
    """The deck with granular + epd/lubricate + epd/vdw + epd/yukawa sets up and runs."""
    deck = workdir / "in.sub"
    assert run_cli([*SUBMICRON, "--deck", str(deck)]).returncode == 0
    out = _run_deck(deck, workdir, 100)
    assert "Loop time" in out
    frames = read_dump(workdir / "dump.epd.final")
    assert frames[0]["id"].size == 5 and np.all(np.isfinite(frames[0]["x"]))


@pytest.mark.parametrize("extra", [[], ["--without", "gravity", "brownian", "lubrication", "vdw"],
                                   ["--electrode", "zlo", "--gravity-axis", "-z"],
                                   ["--electrode", "xhi"]])
def test_generated_deck_runs(workdir, extra):
    deck = workdir / "in.plan"
    proc = run_cli([*TINY, *extra, "--deck", str(deck)])
    assert proc.returncode == 0, proc.stderr
    out = _run_deck(deck, workdir, 100)
    assert "Loop time" in out
    frames = read_dump(workdir / "dump.epd.final")
    assert len(frames) == 1 and frames[0]["id"].size == 5
    assert {"radius", "x", "vx", "f_integ"} <= set(frames[0])
    assert np.all((frames[0]["radius"] >= 2e-6) & (frames[0]["radius"] <= 5e-6))
    for c in "xyz":
        assert np.all(np.isfinite(frames[0][c]))


def test_paper_deck_starts(workdir):
    """The full paper scene (100 particles in 1 mm^3) sets up and takes a few steps."""
    deck = workdir / "in.paper"
    assert run_cli(["--deck", str(deck)]).returncode == 0
    out = _run_deck(deck, workdir, 5)
    assert "100 atoms" in out


def test_tiny_deck_deposits_everything_within_the_planned_time(workdir):
    """A small field-only scene runs to full deposition (fix halt); the deposition times and
    the step count stay below the planner's estimates (deposition time of the largest particle
    from the far face, adaptive steps t_dep/dtmax + N ln(Rmax/hmin)/xfrac)."""
    argv = ["--natoms", "5", "--box", "1e-4", "--rmin", "2e-6", "--rmax", "5e-6",
            "--without", "gravity", "brownian"]
    deck = workdir / "in.tiny"
    assert run_cli([*argv, "--deck", str(deck)]).returncode == 0
    p = make(argv)
    out = _run_deck(deck, workdir, 100000)
    assert "Fix halt condition for fix-id done met" in out
    rows = [line.split() for line in (workdir / "deposition.log").read_text().splitlines()
            if not line.startswith("#")]
    assert len(rows) == 5
    times = np.array([float(r[0]) for r in rows])
    assert np.all(times > 0)
    assert times.max() < p["time_steps"]["explicit"]["deposition_time"]
    steps = int(out.split("Fix halt condition for fix-id done met on step ")[1].split()[0])
    assert steps < p["time_steps"]["epd_integrate"]["steps_estimate"]
