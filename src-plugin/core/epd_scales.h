/* Characteristic scales and force ratios of the EPD model (section 2.3, Table 1, Eq 14) used to
   plan a scene: every ratio is a force over the Stokes drag of a particle moving at v_inf (Eq 3).
   Host-independent; SI units. */

#ifndef EPD_SCALES_H
#define EPD_SCALES_H

#include "epd_physics.h"

#include <cmath>

namespace epd {

constexpr double kBoltzmann = 1.380649e-23;    // J/K

struct SceneParameters {
  double efield = 100.0;      // |E|, V/m
  double zeta = 1e-3;         // |zeta|, V
  double viscosity = 1e-3;    // Pa s
  double rel_permittivity = 78.0;
  double particle_density = 2500.0;
  double fluid_density = 1000.0;
  double hamaker = 5e-20;         // J
  double gravity = 9.81;          // m/s^2
  double temperature = 298.15;    // K
};

// Eq 3: drift speed of every particle, whatever its radius (Smoluchowski).
inline double smoluchowski_speed(const SceneParameters &p)
{
  return kVacuumPermittivity * p.rel_permittivity * p.zeta * p.efield / p.viscosity;
}

// Stokes drag at v_inf, the common denominator of the ratios.
inline double drag_at_terminal_speed(const SceneParameters &p, double radius)
{
  return stokes_resistance(p.viscosity, radius) * smoluchowski_speed(p);
}

// xi1: external electric force over drag (Eq 2, 7 over Eq 5); 1 by construction of Eq 7.
inline double xi1_field(const SceneParameters &p, double radius)
{
  return effective_charge(radius, p.rel_permittivity, p.zeta, 0.0) * p.efield /
         drag_at_terminal_speed(p, radius);
}

// xi2: double-layer repulsion (Yukawa, Eq 12) over drag, for kappa R >> 1.
inline double xi2_double_layer_yukawa(const SceneParameters &p, double radius, double kappa,
                                      double gap)
{
  return 3.0 * p.zeta * std::exp(-kappa * gap) /
         (2.0 * p.efield * kappa * radius * (gap + 2.0 * radius));
}

// xi3: van der Waals (Eq 10) over drag. Table 1 prints 16 A R^5/(3 pi ...); Eq 10 over Eq 5 at
// Eq 3 gives 16 A R^5/(9 pi ...), which is what is computed here.
inline double xi3_van_der_waals(const SceneParameters &p, double radius, double gap)
{
  const PairVanDerWaals vdw{p.hamaker, 1.0, 0.0};
  return vdw.attraction(radius, radius, gap) / drag_at_terminal_speed(p, radius);
}

// xi4: pair lubrication (Eq 8) over drag, R/(4h).
inline double xi4_lubrication(double radius, double gap)
{
  const PairLubrication lub{1.0, 1.0, 0.0};
  return lub.resistance(radius, radius, gap) / stokes_resistance(1.0, radius);
}

// Electrode lubrication (Eq 19) over drag, R/h.
inline double wall_lubrication_ratio(double radius, double gap)
{
  const WallLubrication wall{1.0, 1.0, 0.0};
  return wall.resistance(radius, gap) / stokes_resistance(1.0, radius);
}

// xi5: gravity + buoyancy (Eq 13) over drag.
inline double xi5_gravity(const SceneParameters &p, double radius)
{
  const double mass = p.particle_density * sphere_volume(radius);
  return std::fabs(buoyant_mass(mass, radius, p.fluid_density)) * p.gravity /
         drag_at_terminal_speed(p, radius);
}

// xi6: double-layer repulsion with a Coulomb potential (Eq 14) over drag.
inline double xi6_double_layer_coulomb(const SceneParameters &p, double radius, double gap)
{
  return 3.0 * radius * p.zeta / (2.0 * p.efield * (gap + 2.0 * radius) * (gap + 2.0 * radius));
}

// Eq 25 for a homogeneous sphere.
inline double speed_up_time(const SceneParameters &p, double radius)
{
  return speed_up_time(p.particle_density * sphere_volume(radius), radius, p.fluid_density,
                       p.viscosity);
}

// Brownian Peclet number of electrophoresis: v_inf R / D with D = kT/(6 pi mu R).
inline double brownian_peclet(const SceneParameters &p, double radius)
{
  const double diffusion = kBoltzmann * p.temperature / stokes_resistance(p.viscosity, radius);
  return smoluchowski_speed(p) * radius / diffusion;
}

}    // namespace epd

#endif
