"""Coulomb friction at the contacts of fix epd/integrate (deposit contact friction MU), SI units.

Overdamped (inertia no), so that the stored velocity is the terminal one of the constrained
motion and every case has a closed form, computed here with numpy from the field force of Eq 7
(q_eff E = 6 pi mu R v_inf) and the Stokes resistance of the sliding sphere (the pair and the
electrode lubrication act along the normal only):

* a sphere on the electrode pressed on with F_n and pushed along the plane with F_t sticks
  (tangential velocity 0) for MU > |F_t| / F_n and slides along F_t at (|F_t| - MU F_n) / gamma;
* a sphere on a fixed sphere under a field inclined by theta to the line of centres sticks for
  tan(theta) < MU and slides above, the onset at tan(theta) = MU;
* a sphere held on a fixed sphere by its van der Waals adhesion alone (a field along the plane)
  resists sliding up to MU times the adhesion: the load N is the normal reaction, adhesion
  included;
* a held doublet of unequal spheres with friction moves at v_inf in a field and rests without;
* friction 0 gives the same bits as no friction keyword.
"""

from __future__ import annotations

import math

import numpy as np
import pytest

import epd_reference as ref
from lammps_runner import read_dump, write_sphere_data
from test_constraints import chain, run_cluster
from test_integrate import (A_H, HMIN_DEFAULT, MU, RHO_P, field_line, fmt, header, pair_lines,
                            positions, run, v_inf_vec, velocities)

HMIN = HMIN_DEFAULT
ZETA = -1e-3


def gamma(R):
    return 6.0 * math.pi * MU * R


def friction_deck(workdir, R, X, efield, *, mu_f, nsteps, dt=None, group="all", pair="",
                  walls="", boundary="f p p", keyword=True):
    """Atoms of radii R at X (at rest); the atoms of `group` integrated, overdamped; per-atom
    results dumped with %.17g after the run."""
    box = ((0.0, 200e-6), (-100e-6, 100e-6), (-100e-6, 100e-6))
    write_sphere_data(workdir / "data.txt", box, R, RHO_P, X, v=np.zeros_like(np.asarray(X)))
    step = f"timestep {fmt(dt)}\n" if dt else "timestep 1e-6\n"
    adapt = "" if dt else "adapt 0.05 1e-12 1.0"
    fric = f"friction {fmt(mu_f)}" if keyword else ""
    deck = (header(boundary, skin=1e-6) + pair + step
            + (f"group mobile id {group}\n" if group != "all" else "")
            + field_line(efield=efield, zeta=ZETA, extra=walls)
            + f"fix int {'mobile' if group != 'all' else 'all'} epd/integrate {adapt} "
              f"inertia no deposit contact {fric} log dep.log\n"
            + "thermo_style custom step time dt f_int[8] f_int[9]\n"
            + "thermo_modify format float %.17g\nthermo 1\n"
            + f"run {nsteps}\n"
            + "write_dump all custom dump.final id x y z vx vy vz modify format float %.17g "
              "sort id\n")
    res = run(deck, workdir)
    return res, read_dump(workdir / "dump.final")[-1]


# ------------------------------------------------------------------------------- the electrode
E_PLANE = (100.0, 40.0, -30.0)    # |E_t| / E_n = 0.5


@pytest.mark.parametrize("mu_f", [0.0, 0.3, 0.45, 0.55, 1.0])
def test_sphere_on_electrode(mu_f, tmp_path):
    """R = 3 um at the gap hmin on the electrode xlo, E = (100, 40, -30) V/m (|F_t| / F_n = 0.5),
    20 adaptive steps: the tangential velocity is max(0, 1 - MU F_n / |F_t|) v_inf,t (zero to
    round-off when it sticks), the normal one zero, the gap hmin, the displacement v t."""
    R = 3e-6
    res, fr = friction_deck(tmp_path, [R], [[R + HMIN, 0.0, 0.0]], E_PLANE, mu_f=mu_f,
                            nsteps=20, walls="wall xlo 0.0")
    vinf = v_inf_vec(E_PLANE, zeta=ZETA)
    force = gamma(R) * vinf
    fn, ft = -force[0], force[1:]
    slide = max(0.0, np.linalg.norm(ft) - mu_f * fn) / gamma(R)
    want = slide * ft / np.linalg.norm(ft)
    t = res.thermo()["Time"][-1]
    v, x = velocities(fr)[0], positions(fr)[0]
    tol = 1e-12 * abs(vinf[0])
    np.testing.assert_allclose(v[1:], want, rtol=1e-9, atol=tol)
    np.testing.assert_allclose(x[1:], want * t, rtol=1e-10, atol=tol * t)
    assert abs(v[0]) <= tol
    assert x[0] - R == pytest.approx(HMIN, rel=1e-9)


# ----------------------------------------------------------------------- on a fixed sphere
R_TOP, R_BASE = 4e-6, 10e-6


def inclined_field(theta_deg, magnitude=100.0):
    """A field whose force on the top sphere points at theta from -x (the line of centres)
    toward +y."""
    th = math.radians(theta_deg)
    return (magnitude * math.cos(th), -magnitude * math.sin(th), 0.0)


def on_sphere(workdir, theta_deg, mu_f, *, vdw=False, efield=None, nsteps=1, dt=1e-4):
    """The top sphere (atom 1, integrated) at the gap hmin on a fixed one (atom 2, not
    integrated: at rest) along +x."""
    workdir.mkdir(parents=True, exist_ok=True)
    X = [[R_BASE + R_TOP + HMIN + 50e-6, 0.0, 0.0], [50e-6, 0.0, 0.0]]
    efield = efield or inclined_field(theta_deg)
    return friction_deck(workdir, [R_TOP, R_BASE], X, efield, mu_f=mu_f, nsteps=nsteps, dt=dt,
                         group="1", pair=pair_lines(lub=True, vdw=vdw), boundary="p p p")


def slide_velocity(efield, mu_f, load_extra=0.0):
    """Closed form of the top sphere's velocity at the start geometry (normal +x): the
    tangential part of its field force less MU (normal load + load_extra), over Stokes."""
    force = gamma(R_TOP) * v_inf_vec(efield, zeta=ZETA)
    fn = -force[0] + load_extra
    ft = np.array([0.0, force[1], force[2]])
    slide = max(0.0, np.linalg.norm(ft) - mu_f * fn) / gamma(R_TOP)
    return slide * ft / np.linalg.norm(ft)


@pytest.mark.parametrize("mu_f", [0.3, 0.5])
@pytest.mark.parametrize("side", [-1.0, 1.0])
def test_onset_on_fixed_sphere(mu_f, side, tmp_path):
    """A 4-um sphere on a fixed 10-um sphere, the field inclined by theta to the line of
    centres, one step of 1e-4 s (the line of centres turns by 1e-6 rad): it sticks (velocity 0)
    1 degree below the friction angle atan(MU) and slides 1 degree above it at
    (F sin theta - MU F cos theta) / gamma along the plane, to 1e-5."""
    theta = math.degrees(math.atan(mu_f)) + side
    efield = inclined_field(theta)
    res, fr = on_sphere(tmp_path, theta, mu_f)
    v = velocities(fr)[0]
    want = slide_velocity(efield, mu_f)
    vinf = np.linalg.norm(v_inf_vec(efield, zeta=ZETA))
    if side < 0:
        assert np.all(want == 0.0)
        assert np.max(np.abs(v)) <= 1e-12 * vinf
    else:
        assert want[1] > 0.01 * vinf
        np.testing.assert_allclose(v, want, rtol=1e-5, atol=1e-5 * np.linalg.norm(want))


def test_sticks_below_friction_angle_over_a_run(tmp_path):
    """Below the friction angle (MU 0.5, theta 25 deg) the top sphere stays where it was for 50
    adaptive steps (its position to round-off), held at hmin; at MU 0.4 it slides off."""
    theta = 25.0
    X0 = np.array([R_BASE + R_TOP + HMIN + 50e-6, 0.0, 0.0])
    res, fr = on_sphere(tmp_path / "stick", theta, 0.5, nsteps=50, dt=None)
    assert res.thermo()["Time"][-1] > 1.0
    np.testing.assert_allclose(positions(fr)[0], X0, rtol=0, atol=1e-18)
    gap = np.linalg.norm(positions(fr)[0] - positions(fr)[1]) - R_TOP - R_BASE
    assert gap == pytest.approx(HMIN, rel=1e-9)
    res, fr = on_sphere(tmp_path / "slip", theta, 0.4, nsteps=50, dt=None)
    assert positions(fr)[0][1] - X0[1] > 1e-3 * R_TOP


@pytest.mark.parametrize("margin", [-1e-3, 1e-3])
def test_adhesion_is_part_of_the_load(margin, tmp_path):
    """The top sphere held on the fixed one by its van der Waals attraction A at hmin (Eq 16,
    about 1e7 times the field force), the field along the contact plane (no normal load): it
    resists sliding up to MU A. MU = (1 +- 1e-3) F_t / A: it sticks above, and below slides at
    (F_t - MU A) / gamma, about 1e-3 v_inf."""
    efield = (0.0, -100.0, 0.0)
    adhesion = float(ref.vdw_force_magnitude(HMIN, R_TOP, R_BASE, A_H))
    ft = gamma(R_TOP) * np.linalg.norm(v_inf_vec(efield, zeta=ZETA))
    mu_f = (1.0 - margin) * ft / adhesion
    res, fr = on_sphere(tmp_path, 0.0, mu_f, vdw=True, efield=efield)
    v = velocities(fr)[0]
    want = slide_velocity(efield, mu_f, load_extra=adhesion)
    vinf = np.linalg.norm(v_inf_vec(efield, zeta=ZETA))
    if margin < 0:
        assert np.max(np.abs(v)) <= 1e-12 * vinf
    else:
        assert want[1] == pytest.approx(1e-3 * vinf, rel=1e-2)
        np.testing.assert_allclose(v, want, rtol=1e-5, atol=1e-5 * np.linalg.norm(want))


# ------------------------------------------------------------------------- a held doublet
@pytest.mark.parametrize("zeta", [0.0, -1e-3])
def test_held_doublet_with_friction(zeta, tmp_path):
    """A held doublet of R = 2 and 7 um (vdW and lubrication) with friction 0.5, the field
    across its line of centres: with the field both move at v_inf (Eq 7: internal forces and
    their friction cancel) to 1e-9, without it both rest (|v| below 1e-14 m/s, 1e-7 v_inf)."""
    R = np.array([2e-6, 7e-6])
    res, frames = run_cluster(tmp_path, R, chain(R), zeta=zeta, nsteps=100, every=10,
                              extra_int="friction 0.5")
    vinf = v_inf_vec((100.0, 0.0, 0.0), zeta=zeta)
    np.testing.assert_allclose(velocities(frames[-1]), np.tile(vinf, (2, 1)), rtol=1e-9,
                               atol=1e-14)
    assert res.thermo()["f_int[8]"][-1] == 1


# ------------------------------------------------------------------------ friction 0 = none
def test_friction_zero_is_frictionless_bits(tmp_path):
    """friction 0 and no friction keyword give the same dump bits (sphere on the electrode under
    a field with a tangential part, 20 adaptive steps)."""
    R = 3e-6
    out = []
    for keyword in (True, False):
        d = tmp_path / str(keyword)
        d.mkdir()
        friction_deck(d, [R], [[R + HMIN, 0.0, 0.0]], E_PLANE, mu_f=0.0, nsteps=20,
                      walls="wall xlo 0.0", keyword=keyword)
        out.append((d / "dump.final").read_text())
    assert out[0] == out[1]
