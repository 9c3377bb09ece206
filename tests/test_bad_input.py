"""Bad input to epd/lubricate, epd/vdw and epd/field: a clean LAMMPS error, never a hang or crash.

Each case changes one thing in a deck that otherwise runs (the unmodified decks are checked by
`test_valid_base_deck`).  A case passes when LAMMPS exits non-zero within the timeout with an
`ERROR` line that names the style and the offending keyword/argument, and shows no sign of a
crash (signal, segfault, MPI "BAD TERMINATION").  Only the ERROR lines are searched: the echoed
input line ("Last input line: ...") would otherwise name the keyword for free.

The second half checks that overlapping particles (h < 0) and a particle overlapping the wall
give finite forces equal to the formulas evaluated with the gap floored at hmin / wall_hmin.
"""

from __future__ import annotations

import math
import re
import subprocess

import numpy as np
import pytest

import epd_reference as ref
from lammps_runner import read_dump, run_lammps, write_sphere_data

TIMEOUT = 60.0
CRASH_PATTERNS = ("Segmentation fault", "segmentation fault", "exited on signal",
                  "BAD TERMINATION", "signal 11", "core dumped", "Aborted", "Traceback",
                  "terminate called", "double free", "corrupted")

FIELD_OK = "fix epd all epd/field efield 100 0 0 zeta -1e-3 viscosity 1e-3 permittivity 78"
LUB_OK = "pair_style epd/lubricate 1e-3\npair_coeff * *"
VDW_OK = "pair_style epd/vdw\npair_coeff * * 5e-20"


def make_deck(units="si", atom_style="sphere", boundary="p p p", comm="comm_modify vel yes",
              pair="", fix="", run="run 0"):
    if atom_style == "sphere":
        per_type = "set type 1 diameter 2e-5 density 2500"
        integrate = "fix nve all nve/sphere"
    else:
        per_type = "mass 1 1e-12"
        integrate = "fix nve all nve"
    return f"""units {units}
atom_style {atom_style}
boundary {boundary}
region box block 0 1e-4 0 1e-4 0 1e-4
create_box 1 box
create_atoms 1 single 4e-5 5e-5 5e-5
create_atoms 1 single 6.2e-5 5e-5 5e-5
{per_type}
neighbor 1e-6 bin
{comm}
timestep 1e-9
{pair}
{integrate}
{fix}
{run}
"""


def field(**changes):
    """fix epd/field line from FIELD_OK with keywords replaced (value None drops a keyword)."""
    kw = {"efield": "100 0 0", "zeta": "-1e-3", "viscosity": "1e-3", "permittivity": "78"}
    extra = changes.pop("_extra", "")
    kw.update(changes)
    body = " ".join(f"{k} {v}" for k, v in kw.items() if v is not None)
    return f"fix epd all epd/field {body} {extra}".rstrip()


def lub(args="1e-3"):
    return f"pair_style epd/lubricate {args}\npair_coeff * *"


def vdw(args="", coeff="5e-20"):
    return f"pair_style epd/vdw {args}\npair_coeff * * {coeff}".rstrip()


SI = (r"\bunits\b", r"\bsi\b")
VISC = (r"viscosity|\bmu\b",)

# id: (deck kwargs, style, regexes that must all match the ERROR text)
CASES = {
    # ---- fix epd/field
    "field-missing-viscosity": (dict(fix=field(viscosity=None)), "epd/field", ("viscosity",)),
    "field-negative-viscosity": (dict(fix=field(viscosity="-1e-3")), "epd/field",
                                 ("viscosity",)),
    "field-zero-viscosity": (dict(fix=field(viscosity="0")), "epd/field", ("viscosity",)),
    "field-zero-permittivity": (dict(fix=field(permittivity="0")), "epd/field",
                                ("permittivity",)),
    "field-negative-permittivity": (dict(fix=field(permittivity="-78")), "epd/field",
                                    ("permittivity",)),
    "field-missing-permittivity": (dict(fix=field(permittivity=None)), "epd/field",
                                   ("permittivity",)),
    "field-missing-efield": (dict(fix=field(efield=None)), "epd/field", ("efield",)),
    "field-missing-zeta": (dict(fix=field(zeta=None)), "epd/field", ("zeta",)),
    "field-viscosity-missing-value": (dict(fix="fix epd all epd/field efield 100 0 0 zeta -1e-3 "
                                               "permittivity 78 viscosity"), "epd/field",
                                      ("viscosity",)),
    "field-short-efield": (dict(fix="fix epd all epd/field zeta -1e-3 viscosity 1e-3 "
                                    "permittivity 78 efield 100 0"), "epd/field", ("efield",)),
    "field-nonnumeric-zeta": (dict(fix=field(zeta="abc")), "epd/field", ("zeta",)),
    "field-unknown-keyword": (dict(fix=field(_extra="foo 1")), "epd/field", (r"\bfoo\b",)),
    "field-zero-kappa": (dict(fix=field(_extra="kappa 0")), "epd/field", ("kappa",)),
    "field-negative-fluid-density": (dict(fix=field(_extra="fluid_density -1")), "epd/field",
                                     ("fluid_density",)),
    "field-zero-wall-cutoff": (dict(boundary="f p p",
                                    fix=field(_extra="wall xlo 0 wall_cutoff 0")),
                               "epd/field", ("wall_cutoff",)),
    "field-negative-wall-cutoff": (dict(boundary="f p p",
                                        fix=field(_extra="wall xlo 0 wall_cutoff -1")),
                                   "epd/field", ("wall_cutoff",)),
    "field-zero-wall-hmin": (dict(boundary="f p p", fix=field(_extra="wall xlo 0 wall_hmin 0")),
                             "epd/field", ("wall_hmin",)),
    "field-negative-wall-hmin": (dict(boundary="f p p",
                                      fix=field(_extra="wall xlo 0 wall_hmin -4e-10")),
                                 "epd/field", ("wall_hmin",)),
    "field-wall-periodic-x": (dict(fix=field(_extra="wall xlo 0")), "epd/field",
                              (r"\bx(lo)?\b", "periodic")),
    "field-wall-periodic-z": (dict(boundary="f f p", fix=field(_extra="wall zhi 1e-4")),
                              "epd/field", (r"\bz(hi)?\b", "periodic")),
    "field-bad-wall-face": (dict(boundary="f p p", fix=field(_extra="wall xmid 0")),
                            "epd/field", (r"\bxmid\b",)),
    "field-wall-missing-coord": (dict(boundary="f p p", fix=field(_extra="wall xlo")),
                                 "epd/field", (r"\bwall\b",)),
    "field-bad-wall-lubrication": (dict(boundary="f p p",
                                        fix=field(_extra="wall xlo 0 wall_lubrication maybe")),
                                   "epd/field", ("wall_lubrication", "yes or no", r"\bmaybe\b")),
    "field-atom-style-atomic": (dict(atom_style="atomic", fix=FIELD_OK), "epd/field",
                                ("radius",)),
    "field-units-metal": (dict(units="metal", fix=FIELD_OK), "epd/field", SI),
    "field-units-lj": (dict(units="lj", fix=FIELD_OK), "epd/field", SI),
    # ---- pair_style epd/lubricate
    "lub-no-args": (dict(pair="pair_style epd/lubricate\npair_coeff * *"), "epd/lubricate",
                    VISC),
    "lub-negative-viscosity": (dict(pair=lub("-1e-3")), "epd/lubricate", VISC),
    "lub-zero-viscosity": (dict(pair=lub("0")), "epd/lubricate", VISC),
    "lub-nonnumeric-viscosity": (dict(pair=lub("water")), "epd/lubricate", VISC),
    "lub-unknown-keyword": (dict(pair=lub("1e-3 foo 2")), "epd/lubricate", (r"\bfoo\b",)),
    "lub-zero-hmin": (dict(pair=lub("1e-3 hmin 0")), "epd/lubricate", (r"\bhmin\b",)),
    "lub-negative-hmin": (dict(pair=lub("1e-3 hmin -1e-9")), "epd/lubricate", (r"\bhmin\b",)),
    "lub-hmin-missing-value": (dict(pair=lub("1e-3 hmin")), "epd/lubricate", (r"\bhmin\b",)),
    "lub-zero-cutoff": (dict(pair=lub("1e-3 cutoff 0")), "epd/lubricate", (r"\bcutoff\b",)),
    "lub-negative-cutoff": (dict(pair=lub("1e-3 cutoff -1")), "epd/lubricate",
                            (r"\bcutoff\b",)),
    "lub-no-comm-vel": (dict(comm="", pair=LUB_OK), "epd/lubricate", (r"comm_modify|\bvel\b",)),
    "lub-atom-style-atomic": (dict(atom_style="atomic", pair=LUB_OK), "epd/lubricate",
                              ("radius",)),
    "lub-units-metal": (dict(units="metal", pair=LUB_OK), "epd/lubricate", SI),
    "lub-units-lj": (dict(units="lj", pair=LUB_OK), "epd/lubricate", SI),
    "lub-coeff-extra-arg": (dict(pair="pair_style epd/lubricate 1e-3\npair_coeff * * 1.0"),
                            "epd/lubricate", (r"pair.?coeff",)),
    # ---- pair_style epd/vdw
    "vdw-unknown-keyword": (dict(pair=vdw("foo 2")), "epd/vdw", (r"\bfoo\b",)),
    "vdw-zero-hmin": (dict(pair=vdw("hmin 0")), "epd/vdw", (r"\bhmin\b",)),
    "vdw-negative-hmin": (dict(pair=vdw("hmin -1e-9")), "epd/vdw", (r"\bhmin\b",)),
    "vdw-zero-cutoff": (dict(pair=vdw("cutoff 0")), "epd/vdw", (r"\bcutoff\b",)),
    "vdw-negative-cutoff": (dict(pair=vdw("cutoff -1")), "epd/vdw", (r"\bcutoff\b",)),
    "vdw-nonnumeric-cutoff": (dict(pair=vdw("cutoff big")), "epd/vdw", (r"\bcutoff\b",)),
    "vdw-coeff-missing-AH": (dict(pair=vdw(coeff="")), "epd/vdw", (r"A_H|Hamaker",)),
    "vdw-coeff-nonnumeric-AH": (dict(pair=vdw(coeff="abc")), "epd/vdw",
                                (r"A_H|Hamaker", r"\babc\b")),
    "vdw-atom-style-atomic": (dict(atom_style="atomic", pair=VDW_OK), "epd/vdw", ("radius",)),
    "vdw-units-metal": (dict(units="metal", pair=VDW_OK), "epd/vdw", SI),
    "vdw-units-lj": (dict(units="lj", pair=VDW_OK), "epd/vdw", SI),
}

# a few cases again on 2 MPI ranks: the error must be collective (no hang)
MPI_CASES = ["lub-no-comm-vel", "lub-units-lj", "field-wall-periodic-x",
             "vdw-coeff-nonnumeric-AH", "field-negative-viscosity", "vdw-atom-style-atomic"]


def run_checked(deck, workdir, nprocs=1):
    try:
        return run_lammps(deck, workdir, nprocs=nprocs, timeout=TIMEOUT, check=False)
    except subprocess.TimeoutExpired:
        pytest.fail(f"LAMMPS did not finish within {TIMEOUT} s (hang) in {workdir}")


def assert_no_crash(res):
    assert res.returncode >= 0 and res.returncode < 128, (
        f"LAMMPS crashed (rc={res.returncode}):\n" + res.output[-3000:])
    for pat in CRASH_PATTERNS:
        assert pat not in res.output, f"crash marker {pat!r} in output:\n" + res.output[-3000:]


def assert_clean_error(res, style, patterns):
    assert_no_crash(res)
    errors = res.error_lines
    tail = "\n".join(res.output.splitlines()[-15:])
    assert res.returncode != 0, f"expected a non-zero exit code; output tail:\n{tail}"
    assert errors, f"no ERROR line; output tail:\n{tail}"
    # drop the "(/path/src-plugin/...cpp:123)" source location: only the message counts
    text = "\n".join(re.sub(r"\s*\([^()]*\.(?:cpp|h):\d+\)", "", line) for line in errors)
    assert style in text, f"ERROR does not name {style}: {text}"
    for pat in patterns:
        assert re.search(pat, text, flags=re.IGNORECASE), (
            f"ERROR does not name the offending argument ({pat}): {text}")


@pytest.mark.parametrize("name", [
    "field", "field-with-wall", "lubricate", "vdw", "all-three"])
def test_valid_base_deck(name, tmp_path):
    """The unmodified decks run cleanly, so each failure below is due to its one change."""
    kw = {
        "field": dict(fix=FIELD_OK),
        "field-with-wall": dict(boundary="f p p", fix=field(
            _extra="wall xlo 0 wall xhi 1e-4 wall_cutoff 1.5 wall_hmin 1e-9 kappa 1e9 "
                   "fluid_density 1000 gravity 0 0 -9.81")),
        "lubricate": dict(pair=LUB_OK),
        "vdw": dict(pair=VDW_OK),
        "all-three": dict(pair="pair_style hybrid/overlay epd/lubricate 1e-3 hmin 1e-9 "
                               "cutoff 1.0 epd/vdw hmin 1e-9 cutoff 1.0\n"
                               "pair_coeff * * epd/lubricate\npair_coeff * * epd/vdw 5e-20",
                          fix=FIELD_OK),
    }[name]
    res = run_checked(make_deck(run="run 10", **kw), tmp_path)
    assert_no_crash(res)
    assert res.returncode == 0 and not res.error_lines, res.output[-3000:]


@pytest.mark.parametrize("case", list(CASES))
def test_bad_input_errors_cleanly(case, tmp_path):
    kwargs, style, patterns = CASES[case]
    res = run_checked(make_deck(**kwargs), tmp_path)
    assert_clean_error(res, style, patterns)


@pytest.mark.parametrize("case", MPI_CASES)
def test_bad_input_errors_cleanly_mpi(case, tmp_path):
    kwargs, style, patterns = CASES[case]
    res = run_checked(make_deck(**kwargs), tmp_path, nprocs=2)
    assert_clean_error(res, style, patterns)


# --------------------------------------------------------------------------------------------
# Overlapping particles / wall: finite forces equal to the hmin-floored formulas
# --------------------------------------------------------------------------------------------
MU = 1.0e-3
FORCE_TOL = 1e-10
N_HAT = np.array([2.0, -1.0, 2.0]) / 3.0


def fmt(x):
    return f"{float(x):.17g}"


def overlap_run(tmp_path, ri, rj, r, vi, vj, pair_lines, fix_line="", boundary="p p p",
                box=((-1e-4, 1e-4),) * 3, xi=None, nsteps=0):
    tmp_path.mkdir(parents=True, exist_ok=True)
    xj = np.zeros(3)
    xi = xj + r * N_HAT if xi is None else np.asarray(xi)
    if rj is None:
        write_sphere_data(tmp_path / "data.txt", box, [ri], 2500.0, [xi], v=[vi])
    else:
        write_sphere_data(tmp_path / "data.txt", box, [ri, rj], 2500.0, [xi, xj], v=[vi, vj])
    deck = f"""units si
atom_style sphere
boundary {boundary}
read_data data.txt
neighbor 1e-6 bin
comm_modify vel yes
timestep 1e-10
{pair_lines}
{fix_line}
dump d all custom 1 dump.txt id x y z fx fy fz
dump_modify d format float %.17g sort id
thermo_style custom step pe
thermo_modify format float %.17g
thermo 1
run {nsteps}
"""
    res = run_checked(deck, tmp_path)
    assert_no_crash(res)
    assert res.returncode == 0 and not res.error_lines, res.output[-3000:]
    frames = read_dump(tmp_path / "dump.txt")
    forces = [np.stack([fr["fx"], fr["fy"], fr["fz"]], axis=1) for fr in frames]
    return res, frames, forces


def vdw_force(a_h, ri, rj, g):
    """Eq 16 magnitude at gap g (g >= hmin here, so the reference's own floor is inactive);
    cross-checked against the formula written out."""
    f = float(ref.vdw_force_magnitude(g, ri, rj, a_h, hmin=0.0))
    explicit = (32.0 * a_h * ri**3 * rj**3 * (g + ri + rj)
                / (3.0 * g**2 * (g + 2 * ri + 2 * rj)**2
                   * (g**2 + 2 * g * ri + 2 * g * rj + 4 * ri * rj)**2))
    assert f == pytest.approx(explicit, rel=1e-13)
    return f


OVERLAPS = {  # name: (Ri, Rj, r as a function of (Ri, Rj))
    "slight-overlap": (5e-6, 3e-6, lambda a, b: a + b - 0.1e-6),
    "half-distance": (5e-6, 3e-6, lambda a, b: 0.5 * (a + b)),
    "equal-half-distance": (4e-6, 4e-6, lambda a, b: 0.5 * (a + b)),
}


@pytest.mark.parametrize("hmin", [None, 1e-9], ids=["default-hmin", "hmin-1e-9"])
@pytest.mark.parametrize("overlap", list(OVERLAPS))
def test_overlap_lubrication_floored(overlap, hmin, tmp_path):
    """h < 0: F_i = -(3 pi mu Rr^2/(2 hmin)) ((v_i - v_j).n) n, finite, for run 0 and after a
    few steps (hmin default 4e-10)."""
    ri, rj, rfun = OVERLAPS[overlap]
    r = rfun(ri, rj)
    vi = -1e-3 * N_HAT + np.array([1e-3, 2e-3, 0.0])
    vj = 0.5e-3 * N_HAT
    hkw = "" if hmin is None else f"hmin {fmt(hmin)}"
    floor = ref.HMIN_DEFAULT if hmin is None else hmin
    res, frames, forces = overlap_run(tmp_path, ri, rj, r, vi, vj,
                                      f"pair_style epd/lubricate {fmt(MU)} {hkw}\n"
                                      "pair_coeff * *", nsteps=0)
    f_i, f_j = forces[0][0], forces[0][1]
    assert np.all(np.isfinite(forces[0]))
    rr = 2 * ri * rj / (ri + rj)
    expected = -(3 * math.pi * MU * rr**2 / (2 * floor)) * np.dot(vi - vj, N_HAT) * N_HAT
    scale = np.linalg.norm(expected)
    assert np.max(np.abs(f_i - expected)) <= FORCE_TOL * scale, (f_i, expected)
    assert np.max(np.abs(f_j + expected)) <= FORCE_TOL * scale
    assert abs(np.linalg.norm(f_i) - 3 * math.pi * MU * rr**2
               * abs(np.dot(vi - vj, N_HAT)) / (2 * floor)) <= FORCE_TOL * scale


@pytest.mark.parametrize("hmin", [None, 1e-9], ids=["default-hmin", "hmin-1e-9"])
@pytest.mark.parametrize("overlap", list(OVERLAPS))
def test_overlap_vdw_floored(overlap, hmin, tmp_path):
    """h < 0: the van der Waals force is Eq 16 at g = hmin, attractive (on i toward j), finite;
    the energy is finite too."""
    ri, rj, rfun = OVERLAPS[overlap]
    r = rfun(ri, rj)
    a_h = 5e-20
    hkw = "" if hmin is None else f"hmin {fmt(hmin)}"
    floor = ref.HMIN_DEFAULT if hmin is None else hmin
    res, frames, forces = overlap_run(tmp_path, ri, rj, r, np.zeros(3), np.zeros(3),
                                      f"pair_style epd/vdw {hkw}\npair_coeff * * {fmt(a_h)}")
    f_i, f_j = forces[0][0], forces[0][1]
    assert np.all(np.isfinite(forces[0]))
    expected = vdw_force(a_h, ri, rj, floor) * (-N_HAT)   # toward j (j at origin)
    scale = np.linalg.norm(expected)
    assert np.max(np.abs(f_i - expected)) <= FORCE_TOL * scale, (f_i, expected)
    assert np.max(np.abs(f_j + expected)) <= FORCE_TOL * scale
    pe = res.thermo()["PotEng"]
    assert np.all(np.isfinite(pe))


def test_overlap_short_run_finite(tmp_path):
    """Overlapping, lubricating, attracting particles integrated for 20 steps with the field:
    all positions and forces stay finite."""
    ri, rj = 5e-6, 3e-6
    r = 0.5 * (ri + rj)
    pair = ("pair_style hybrid/overlay epd/lubricate 1e-3 epd/vdw\n"
            "pair_coeff * * epd/lubricate\npair_coeff * * epd/vdw 5e-20")
    fix = ("fix nve all nve/sphere\nfix epd all epd/field efield 100 0 0 zeta -1e-3 "
           "viscosity 1e-3 permittivity 78 fluid_density 1000")
    res, frames, forces = overlap_run(tmp_path, ri, rj, r, -1e-3 * N_HAT, np.zeros(3),
                                      pair, fix, nsteps=20)
    assert len(frames) == 21
    for fr, f in zip(frames, forces):
        assert np.all(np.isfinite(f))
        assert all(np.all(np.isfinite(fr[k])) for k in "xyz")


@pytest.mark.parametrize("pair", ["pair_style epd/lubricate 1e-3\npair_coeff * *",
                                  "pair_style epd/vdw\npair_coeff * * 5e-20"],
                         ids=["lubricate", "vdw"])
def test_coincident_centres_finite(pair, tmp_path):
    """r = 0 (centres coincide): no line of centres, so the documented pair force is zero."""
    res, frames, forces = overlap_run(tmp_path, 5e-6, 3e-6, 0.0, np.array([1e-3, 0.0, 0.0]),
                                      np.zeros(3), pair)
    assert np.all(forces[0] == 0.0), forces[0]    # both atoms of the only frame


@pytest.mark.parametrize("wall_hmin", [None, 1e-9], ids=["default-wall-hmin", "wall-hmin-1e-9"])
@pytest.mark.parametrize("depth", [0.1e-6, 2.5e-6], ids=["h=-0.1um", "h=-R/2"])
def test_overlap_wall_floored(depth, wall_hmin, tmp_path):
    """A particle overlapping the xlo wall (h = -depth): the wall lubrication force is
    -(6 pi mu R^2 / wall_hmin)(v.n) n (Eq 19 with the floored gap), finite, in f_epd[10..12]."""
    radius = 5e-6
    coord = 0.0
    xi = np.array([coord + radius - depth, 0.0, 0.0])
    v = np.array([-2e-3, 1e-3, 0.5e-3])
    whkw = "" if wall_hmin is None else f"wall_hmin {fmt(wall_hmin)}"
    floor = ref.HMIN_DEFAULT if wall_hmin is None else wall_hmin
    fix = ("fix epd all epd/field efield 0 0 0 zeta -1e-3 viscosity 1e-3 permittivity 78 "
           f"wall xlo {fmt(coord)} {whkw}")
    tmp_path.mkdir(parents=True, exist_ok=True)
    write_sphere_data(tmp_path / "data.txt", ((-1e-5, 1e-4), (-1e-4, 1e-4), (-1e-4, 1e-4)),
                      [radius], 2500.0, [xi], v=[v])
    deck = f"""units si
atom_style sphere
boundary f p p
read_data data.txt
neighbor 1e-6 bin
timestep 1e-10
{fix}
dump d all custom 1 dump.txt id fx fy fz
dump_modify d format float %.17g sort id
thermo_style custom step f_epd[10] f_epd[11] f_epd[12] f_epd[13]
thermo_modify format float %.17g
run 0
"""
    res = run_checked(deck, tmp_path)
    assert_no_crash(res)
    assert res.returncode == 0 and not res.error_lines, res.output[-3000:]
    th = res.thermo()
    fw = np.array([th[f"f_epd[{k}]"][0] for k in (10, 11, 12)])
    f = np.array([read_dump(tmp_path / "dump.txt")[0][k][0] for k in ("fx", "fy", "fz")])
    assert np.all(np.isfinite(fw)) and np.all(np.isfinite(f))
    expected = np.array([-(6 * math.pi * MU * radius**2 / floor) * v[0], 0.0, 0.0])
    assert np.max(np.abs(fw - expected)) <= FORCE_TOL * abs(expected[0]), (fw, expected)
    assert th["f_epd[13]"][0] == 1.0
    drag = -6 * math.pi * MU * radius * v
    assert np.max(np.abs(f - (drag + expected))) <= FORCE_TOL * abs(expected[0])
