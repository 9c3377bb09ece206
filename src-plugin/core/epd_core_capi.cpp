/* C interface of the physics core, for the Python tools (ctypes): every function maps arrays of
   n radii (and gaps) to n results, so that the planner computes with the same code as the
   LAMMPS styles. */

#include "epd_scales.h"

extern "C" {

struct epd_scene {
  double efield, zeta, viscosity, rel_permittivity, particle_density, fluid_density, hamaker,
      gravity, temperature;
};

static epd::SceneParameters scene_of(const epd_scene *s)
{
  epd::SceneParameters p;
  p.efield = s->efield;
  p.zeta = s->zeta;
  p.viscosity = s->viscosity;
  p.rel_permittivity = s->rel_permittivity;
  p.particle_density = s->particle_density;
  p.fluid_density = s->fluid_density;
  p.hamaker = s->hamaker;
  p.gravity = s->gravity;
  p.temperature = s->temperature;
  return p;
}

// Layout check of the ctypes interface (tools/epd_tools/core.py): the version of these functions
// signatures and the size of struct epd_scene.  Bump the version when a signature changes.
int epd_capi_version()
{
  return 2;
}

int epd_scene_size()
{
  return static_cast<int>(sizeof(epd_scene));
}

// The core's default scene (epd::SceneParameters), which tests/test_scene.py checks against
// inputs/paper_scene.toml.
void epd_default_scene(epd_scene *out)
{
  const epd::SceneParameters p;
  out->efield = p.efield;
  out->zeta = p.zeta;
  out->viscosity = p.viscosity;
  out->rel_permittivity = p.rel_permittivity;
  out->particle_density = p.particle_density;
  out->fluid_density = p.fluid_density;
  out->hamaker = p.hamaker;
  out->gravity = p.gravity;
  out->temperature = p.temperature;
}

double epd_vacuum_permittivity()
{
  return epd::kVacuumPermittivity;
}

double epd_default_gap_floor()
{
  return epd::kDefaultGapFloor;
}

double epd_smoluchowski_speed(const epd_scene *s)
{
  return epd::smoluchowski_speed(scene_of(s));
}

// Eq 4 (kappa > 0) or Eq 3 terminal speed, and Eq 6/7 charge, per radius.
void epd_terminal_speed(const epd_scene *s, double kappa, const double *radius, int n, double *out)
{
  const epd::SceneParameters p = scene_of(s);
  for (int k = 0; k < n; k++)
    out[k] = epd::mobility(radius[k], p.rel_permittivity, p.zeta, p.viscosity, kappa) * p.efield;
}

void epd_effective_charge(const epd_scene *s, double kappa, const double *radius, int n,
                          double *out)
{
  const epd::SceneParameters p = scene_of(s);
  for (int k = 0; k < n; k++)
    out[k] = epd::effective_charge(radius[k], p.rel_permittivity, p.zeta, kappa);
}

void epd_speed_up_time(const epd_scene *s, const double *radius, int n, double *out)
{
  const epd::SceneParameters p = scene_of(s);
  for (int k = 0; k < n; k++) out[k] = epd::speed_up_time(p, radius[k]);
}

void epd_brownian_peclet(const epd_scene *s, const double *radius, int n, double *out)
{
  const epd::SceneParameters p = scene_of(s);
  for (int k = 0; k < n; k++) out[k] = epd::brownian_peclet(p, radius[k]);
}

// Force ratios of Table 1 / Eq 14 at radius[k], gap[k], kappa[k]:
// out[6k + 0..5] = xi1..xi6, and out is followed by nothing else.
void epd_force_ratios(const epd_scene *s, const double *radius, const double *kappa,
                      const double *gap, int n, double *out)
{
  const epd::SceneParameters p = scene_of(s);
  for (int k = 0; k < n; k++) {
    double *o = out + 6 * k;
    o[0] = epd::xi1_field(p, radius[k]);
    o[1] = epd::xi2_double_layer_yukawa(p, radius[k], kappa[k], gap[k]);
    o[2] = epd::xi3_van_der_waals(p, radius[k], gap[k]);
    o[3] = epd::xi4_lubrication(radius[k], gap[k]);
    o[4] = epd::xi5_gravity(p, radius[k]);
    o[5] = epd::xi6_double_layer_coulomb(p, radius[k], gap[k]);
  }
}

void epd_wall_lubrication_ratio(const double *radius, const double *gap, int n, double *out)
{
  for (int k = 0; k < n; k++) out[k] = epd::wall_lubrication_ratio(radius[k], gap[k]);
}

}    // extern "C"
