/* Host-independent checks of what the EPD model can take: particles of positive, finite radius
   and mass, and parameters whose forces and resistances stay far from floating-point overflow.

   The bounds are the largest value a term can take for the largest particle (each term grows
   with the radius) at the gap floor of its singular surface forces; the velocity-dependent
   forces (drag, lubrication) are bounded through their resistances. A bound above the limit,
   or not a number, is refused by the adapters with the limit stated. No LAMMPS header. */

#ifndef EPD_CHECKS_H
#define EPD_CHECKS_H

#include "epd_physics.h"

#include <cmath>

namespace epd {

// Largest force (N) and resistance (kg/s) a term may reach. Forces of the model are below
// 1e-5 N at the paper's scales; the limits leave 1e200 of headroom below overflow (1.8e308) for
// the integrator's products (force / resistance, times the step, squares in norms).
constexpr double kForceLimit = 1.0e100;
constexpr double kResistanceLimit = 1.0e100;

// Why a particle cannot be taken by the model: the forces, resistances and the integrator need
// an extended particle (radius > 0) of positive mass, both finite.
enum class ParticleDefect { None, RadiusNotPositive, RadiusNotFinite, MassNotPositiveFinite };

inline ParticleDefect particle_defect(double radius, double mass)
{
  if (std::isnan(radius) || std::isinf(radius)) return ParticleDefect::RadiusNotFinite;
  if (!(radius > 0.0)) return ParticleDefect::RadiusNotPositive;
  if (!(mass > 0.0) || !std::isfinite(mass)) return ParticleDefect::MassNotPositiveFinite;
  return ParticleDefect::None;
}

// Whether a bound is acceptable (false also for NaN).
inline bool within_limit(double bound, double limit)
{
  return std::fabs(bound) <= limit;
}

// Whether all n values are finite numbers.
inline bool all_finite(const double *values, int n)
{
  for (int k = 0; k < n; k++)
    if (!std::isfinite(values[k])) return false;
  return true;
}

// |q_eff E| for the largest radius (the Eq 6 factor (6 + kR)/(9 + kR) is at most 1).
inline double field_force_bound(const FieldParameters &p, double rmax)
{
  const double e = std::hypot(p.efield[0], p.efield[1], p.efield[2]);
  return std::fabs(effective_charge(rmax, p.rel_permittivity, p.zeta, 0.0)) * e;
}

// |(m - rho_f V) g| for the largest mass and radius.
inline double gravity_force_bound(const FieldParameters &p, double rmax, double mmax)
{
  const double g = std::hypot(p.gravity[0], p.gravity[1], p.gravity[2]);
  return (mmax + p.fluid_density * sphere_volume(rmax)) * g;
}

// Wall lubrication resistance at the gap floor for the largest radius.
inline double wall_resistance_bound(const WallLubrication &w, double rmax)
{
  return w.resistance(rmax, w.gap_floor);
}

// Pair lubrication resistance at the gap floor for the largest radii of a type pair.
inline double pair_resistance_bound(const PairLubrication &l, double rmax_i, double rmax_j)
{
  return l.resistance(rmax_i, rmax_j, l.gap_floor);
}

// Van der Waals attraction at the gap floor for the largest radii of a type pair.
inline double vdw_force_bound(const PairVanDerWaals &v, double rmax_i, double rmax_j)
{
  return v.attraction(rmax_i, rmax_j, v.gap_floor);
}

}    // namespace epd

#endif
