/* Host-independent physics of the EPD model (Lavrov, "Discrete-element model of electrophoretic
   deposition in systems with small Debye length"). Equation numbers refer to that paper.

   No LAMMPS (or LIGGGHTS) header is included here: the host adapters pass radii, gaps,
   velocities and parameters and receive forces, energies and resistance coefficients.
   All quantities are SI. */

#ifndef EPD_PHYSICS_H
#define EPD_PHYSICS_H

#include "epd_resistance.h"

#include <algorithm>
#include <cmath>

namespace epd {

constexpr double kPi = 3.14159265358979323846;
constexpr double kVacuumPermittivity = 8.8541878128e-12;    // F/m, CODATA 2018

// Default gap floor (m) of all singular surface forces: a molecular-roughness / Stern-layer scale.
constexpr double kDefaultGapFloor = 4.0e-10;

inline double sphere_volume(double radius)
{
  return 4.0 / 3.0 * kPi * radius * radius * radius;
}

// ---------------------------------------------------------------------------------------------
// Single-particle terms
// ---------------------------------------------------------------------------------------------

// Eq 6 (kappa > 0) or Eq 7 (kappa <= 0, the kappa R >> 1 limit).
inline double effective_charge(double radius, double rel_permittivity, double zeta, double kappa)
{
  const double smoluchowski = 6.0 * kPi * radius * kVacuumPermittivity * rel_permittivity * zeta;
  if (kappa <= 0.0) return smoluchowski;
  const double kr = kappa * radius;
  return smoluchowski * (6.0 + kr) / (9.0 + kr);
}

// Eq 3 (kappa <= 0) or Eq 4, per unit field: the electrophoretic mobility (m^2/(V s)).
inline double mobility(double radius, double rel_permittivity, double zeta, double viscosity,
                       double kappa)
{
  const double smoluchowski = kVacuumPermittivity * rel_permittivity * zeta / viscosity;
  if (kappa <= 0.0) return smoluchowski;
  const double kr = kappa * radius;
  return smoluchowski * (6.0 + kr) / (9.0 + kr);
}

// Eq 5: the drag force is -stokes_resistance * v.
inline double stokes_resistance(double viscosity, double radius)
{
  return 6.0 * kPi * viscosity * radius;
}

// Half the displaced fluid mass (Eq 1).
inline double added_mass(double radius, double fluid_density)
{
  return 0.5 * fluid_density * sphere_volume(radius);
}

// Eq 13 per unit gravitational acceleration: particle mass minus displaced fluid mass.
inline double buoyant_mass(double particle_mass, double radius, double fluid_density)
{
  return particle_mass - fluid_density * sphere_volume(radius);
}

// Eq 25 generalised to any mass: (m_p + m_a) / (6 pi mu R); equals 2 rho R^2/(9 mu),
// rho = rho_p + rho_f/2, for a homogeneous sphere.
inline double speed_up_time(double particle_mass, double radius, double fluid_density,
                            double viscosity)
{
  return (particle_mass + added_mass(radius, fluid_density)) / stokes_resistance(viscosity, radius);
}

// The single-particle forces of Eq 15 (field Eq 2/6/7, Stokes drag Eq 5, gravity + buoyancy
// Eq 13) and the factor that turns the particle mass into the inertia m_p + m_a.
struct FieldParameters {
  double efield[3] = {0.0, 0.0, 0.0};    // V/m
  double zeta = 0.0;                     // V
  double viscosity = 0.0;                // Pa s
  double rel_permittivity = 0.0;
  double kappa = 0.0;                     // 1/m; <= 0 selects Eq 7
  double gravity[3] = {0.0, 0.0, 0.0};    // m/s^2
  double fluid_density = 0.0;             // kg/m^3
};

// The field-driven speed |mu_e(R) E| of a free sphere (Eq 3/4).
inline double field_speed(double radius, const FieldParameters &p)
{
  const double e =
      std::sqrt(p.efield[0] * p.efield[0] + p.efield[1] * p.efield[1] + p.efield[2] * p.efield[2]);
  return std::fabs(mobility(radius, p.rel_permittivity, p.zeta, p.viscosity, p.kappa)) * e;
}

// An atom is at rest when slower than this fraction of its field-driven speed: the criterion of
// the rest count (f_ID[11]) and of sleeping (fix epd/integrate).
constexpr double kRestSpeedFraction = 1e-3;
inline double rest_speed(double radius, const FieldParameters &p)
{
  return kRestSpeedFraction * field_speed(radius, p);
}

struct FieldForces {
  double field[3];
  double drag[3];
  double gravity[3];
  double inertia_ratio;    // m_p / (m_p + m_a)
};

inline FieldForces field_forces(const FieldParameters &p, double radius, double mass,
                                const double v[3])
{
  FieldForces out;
  const double q = effective_charge(radius, p.rel_permittivity, p.zeta, p.kappa);
  const double zeta_drag = stokes_resistance(p.viscosity, radius);
  const double mb = buoyant_mass(mass, radius, p.fluid_density);
  for (int d = 0; d < 3; d++) {
    out.field[d] = q * p.efield[d];
    out.drag[d] = -zeta_drag * v[d];
    out.gravity[d] = mb * p.gravity[d];
  }
  out.inertia_ratio = mass / (mass + added_mass(radius, p.fluid_density));
  return out;
}

// ---------------------------------------------------------------------------------------------
// Pair terms. h is the surface gap r - Ri - Rj (negative on overlap).
// ---------------------------------------------------------------------------------------------

// The surface gap of two spheres whose centres are r apart (negative on overlap). The radii are
// summed first, which is commutative in floating point, so that both atoms of a pair, on any
// rank and in any host, get the same bits: the attraction at contact is steep (dF/dh = 2F/h)
// and a one-ulp difference in h would leave a 1e-11 share of it uncancelled in a held pair.
inline double surface_gap(double r, double ri, double rj)
{
  return r - (ri + rj);
}

// Line of centres of a pair: del = xi - xj, its length r, the surface gap and the unit normal n
// from j to i (zero for coincident centres, which have no line of centres).
struct PairGeometry {
  double del[3], r, gap, n[3];
};

inline PairGeometry pair_geometry(const double xi[3], const double xj[3], double ri, double rj)
{
  PairGeometry g;
  for (int d = 0; d < 3; d++) g.del[d] = xi[d] - xj[d];
  g.r = std::sqrt(g.del[0] * g.del[0] + g.del[1] * g.del[1] + g.del[2] * g.del[2]);
  g.gap = surface_gap(g.r, ri, rj);
  for (int d = 0; d < 3; d++) g.n[d] = (g.r > 0.0) ? g.del[d] / g.r : 0.0;
  return g;
}

// The gap of a sphere to an electrode plane: side +1 for a lo face (fluid at larger
// coordinates), -1 for a hi face.
inline double wall_gap(double x, double coord, int side, double radius)
{
  return side * (x - coord) - radius;
}

// An electrode plane: dimension, side (+1: the fluid is at larger coordinates, a lo face; -1: a
// hi face), coordinate, and face 0..5 = xlo xhi ylo yhi zlo zhi. The one electrode type of every
// adapter and of the integrator; made by make_electrode() or electrode_from_face().
struct Electrode {
  int dim;
  int side;
  double coord;
  int face;
};
inline int electrode_face(int dim, int side)
{
  return 2 * dim + (side > 0 ? 0 : 1);
}
inline Electrode make_electrode(int dim, int side, double coord)
{
  return {dim, side, coord, electrode_face(dim, side)};
}
inline Electrode electrode_from_face(int face, double coord)
{
  return make_electrode(face / 2, (face % 2 == 0) ? 1 : -1, coord);
}
// Gap of a sphere (centre x, radius) to the electrode.
inline double electrode_gap(const Electrode &w, const double *x, double radius)
{
  return wall_gap(x[w.dim], w.coord, w.side, radius);
}
// What an atom deposited on, as the deposition log writes it: -1 - face for an electrode.
inline double electrode_touched(const Electrode &w)
{
  return -1.0 - w.face;
}

// Eq 18.
inline double reduced_radius(double ri, double rj)
{
  return 2.0 * ri * rj / (ri + rj);
}

// Eq 20 with a user factor: the forces act for h <= factor * max(Ri, Rj).
inline double pair_cutoff_gap(double ri, double rj, double factor)
{
  return factor * std::max(ri, rj);
}

// Normal squeeze-film lubrication, Eq 17. The force on i is
//   F_i = -resistance * ((v_i - v_j) . n) n,   n = (x_i - x_j) / r,
// with the gap floored at gap_floor so that contact and overlap stay finite.
// model = accurate: Jeffrey & Onishi's near-contact X11A, X12A (epd_resistance.h) as the
// resistance to relative motion under equal and opposite forces, less the two isolated Stokes
// drags in series, tapered smoothly to 0 over the outer half of the cut-off. Depends on the radii
// only through ri + rj, min and max: the same bits from either side of a pair.
struct PairLubrication {
  double viscosity = 0.0;
  double cutoff_factor = 1.0;
  double gap_floor = kDefaultGapFloor;
  ResistanceModel model = ResistanceModel::paper;

  bool acts(double ri, double rj, double gap) const
  {
    return gap <= pair_cutoff_gap(ri, rj, cutoff_factor);
  }

  double resistance(double ri, double rj, double gap) const
  {
    if (model == ResistanceModel::accurate) return accurate_resistance(ri, rj, gap);
    const double rr = reduced_radius(ri, rj);
    return 3.0 * kPi * viscosity * rr * rr / (2.0 * std::max(gap, gap_floor));
  }

  double accurate_resistance(double ri, double rj, double gap) const
  {
    const double large = std::max(ri, rj), small = std::min(ri, rj);
    const double h = std::max(gap, gap_floor);
    const double half_cut = 0.5 * pair_cutoff_gap(ri, rj, cutoff_factor);
    const double w = taper_weight((h - half_cut) / half_cut);
    if (w == 0.0) return 0.0;
    return w * stokes_resistance(viscosity, large) *
           pair_relative_factor(2.0 * h / (ri + rj), small / large);
  }

  // Scalar f such that F_i = f * del, del = x_i - x_j, dv = v_i - v_j (the LAMMPS fpair).
  double force_over_r_vector(double ri, double rj, double gap, const double del[3],
                             const double dv[3], double rsq) const
  {
    const double vn = del[0] * dv[0] + del[1] * dv[1] + del[2] * dv[2];
    return -resistance(ri, rj, gap) * vn / rsq;
  }
};

// Sphere-sphere van der Waals attraction (Hamaker), Eq 16 for the force.
//   U(h) = -(A/6) [2RiRj/(h(h+2Ri+2Rj)) + 2RiRj/((h+2Ri)(h+2Rj)) +
//   ln(h(h+2Ri+2Rj)/((h+2Ri)(h+2Rj)))]
// and F = dU/dh > 0 (attraction). Below gap_floor the force is held at F(gap_floor) and the
// energy continued linearly, so that F = dU/dh everywhere.
struct PairVanDerWaals {
  double hamaker = 0.0;
  double cutoff_factor = 1.0;
  double gap_floor = kDefaultGapFloor;

  bool acts(double ri, double rj, double gap) const
  {
    return gap <= pair_cutoff_gap(ri, rj, cutoff_factor);
  }

  // Magnitude of the attraction (N), Eq 16.
  double attraction(double ri, double rj, double gap) const
  {
    // Written in ri + rj and ri rj only, so that (ri, rj) and (rj, ri) give the same bits.
    const double h = std::max(gap, gap_floor);
    const double rirj = ri * rj, rsum = ri + rj;
    const double a = h + 2.0 * rsum;
    const double b = h * a + 4.0 * rirj;
    return 32.0 * hamaker * rirj * rirj * rirj * (h + rsum) / (3.0 * h * h * a * a * b * b);
  }

  double energy(double ri, double rj, double gap) const
  {
    const double h = std::max(gap, gap_floor);
    const double rirj = ri * rj;
    const double outer = h * (h + 2.0 * (ri + rj));          // r^2 - (Ri+Rj)^2
    const double inner = (h + 2.0 * ri) * (h + 2.0 * rj);    // r^2 - (Ri-Rj)^2
    const double u =
        -hamaker / 6.0 * (2.0 * rirj / outer + 2.0 * rirj / inner + std::log(outer / inner));
    if (gap >= gap_floor) return u;
    return u + attraction(ri, rj, gap) * (gap - gap_floor);
  }

  // Scalar f such that F_i = f * del, del = x_i - x_j (attraction pulls i toward j).
  double force_over_r(double ri, double rj, double gap, double r) const
  {
    return -attraction(ri, rj, gap) / r;
  }
};

// Screened double-layer repulsion between spheres (Eqs 11-12, Yukawa), generalised to unequal
// radii. Eq 11 is the screened potential of a sphere of effective charge q (Eq 6/7) and radius R,
//   V(r) = q/(4 pi eps0 eps_r) * e^{kappa R}/(1 + kappa R) * e^{-kappa r}/r;
// for two spheres each carries its own screening factor (the DLVO linear superposition form):
//   U(h) = q_i q_j/(4 pi eps0 eps_r) * e^{kappa Ri} e^{kappa Rj}/((1 + kappa Ri)(1 + kappa Rj))
//          * e^{-kappa r}/r,   r = h + Ri + Rj,
// which is q_j V_i(r) = q_i V_j(r) and for Ri = Rj is q times Eq 11. The force is
//   F = -dU/dr = U (1 + kappa r)/r   (> 0: repulsion, the charges share the sign of zeta);
// Eq 12 is its kappa R >> 1 limit (1 + kappa R -> kappa R). The exponentials e^{kappa R} (which
// overflow for kappa R > 709) cancel against e^{-kappa r}: everything is written with
// e^{-kappa h}, h >= gap_floor > 0, and the factors q/(1 + kappa R) ~ 6 pi eps0 eps_r zeta/kappa,
// so that no term overflows. Below gap_floor the force is held at F(gap_floor) and the energy
// continued linearly (as for van der Waals): an overlap stays finite. The interface is that of
// PairVanDerWaals; attraction() is -F.
struct PairDoubleLayer {
  double zeta = 0.0;                // V
  double rel_permittivity = 0.0;    //
  double kappa = 0.0;               // 1/m (> 0 selects Eq 6 for the charges, as fix epd/field)
  double cutoff_factor = 1.0;
  double gap_floor = kDefaultGapFloor;

  bool acts(double ri, double rj, double gap) const
  {
    return gap <= pair_cutoff_gap(ri, rj, cutoff_factor);
  }

  // q_i q_j/((1 + kappa Ri)(1 + kappa Rj) 4 pi eps0 eps_r) (J m): U = strength e^{-kappa h}/r.
  double strength(double ri, double rj) const
  {
    const double qi = effective_charge(ri, rel_permittivity, zeta, kappa) / (1.0 + kappa * ri);
    const double qj = effective_charge(rj, rel_permittivity, zeta, kappa) / (1.0 + kappa * rj);
    return qi * qj / (4.0 * kPi * kVacuumPermittivity * rel_permittivity);
  }

  // Magnitude of the repulsion (N).
  double repulsion(double ri, double rj, double gap) const
  {
    const double h = std::max(gap, gap_floor);
    const double r = (ri + rj) + h;
    return strength(ri, rj) * std::exp(-kappa * h) * (1.0 + kappa * r) / (r * r);
  }

  // The attraction in the sense of PairVanDerWaals (negative: a repulsion).
  double attraction(double ri, double rj, double gap) const { return -repulsion(ri, rj, gap); }

  double energy(double ri, double rj, double gap) const
  {
    const double h = std::max(gap, gap_floor);
    const double u = strength(ri, rj) * std::exp(-kappa * h) / ((ri + rj) + h);
    if (gap >= gap_floor) return u;
    return u - repulsion(ri, rj, gap) * (gap - gap_floor);
  }

  // Scalar f such that F_i = f * del, del = x_i - x_j (repulsion pushes i away from j).
  double force_over_r(double ri, double rj, double gap, double r) const
  {
    return -attraction(ri, rj, gap) / r;
  }
};

// ---------------------------------------------------------------------------------------------
// Particle-electrode lubrication, Eq 19 with the cut-off of Eq 21:
//   F = -resistance * (v . n) n for h <= factor * R, n the wall normal into the fluid.
// model = accurate: Brenner's exact 6 pi mu R (lambda(h/R) - 1) (epd_resistance.h) within the
// cut-off; it steps from 6 pi mu R (lambda(factor) - 1) to 0 there, as Eq 19 from 6 pi mu R/factor.
// ---------------------------------------------------------------------------------------------
struct WallLubrication {
  double viscosity = 0.0;
  double cutoff_factor = 1.0;
  double gap_floor = kDefaultGapFloor;
  ResistanceModel model = ResistanceModel::paper;

  bool acts(double radius, double gap) const { return gap <= cutoff_factor * radius; }

  double resistance(double radius, double gap) const
  {
    if (model == ResistanceModel::accurate)
      return stokes_resistance(viscosity, radius) *
             (wall_drag_factor(std::max(gap, gap_floor) / radius) - 1.0);
    return 6.0 * kPi * viscosity * radius * radius / std::max(gap, gap_floor);
  }
};

}    // namespace epd

#endif
