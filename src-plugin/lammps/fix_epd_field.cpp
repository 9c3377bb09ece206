#include "fix_epd_field.h"

#include "epd_lammps_common.h"

#include "atom.h"
#include "comm.h"
#include "domain.h"
#include "error.h"
#include "modify.h"
#include "update.h"

#include <cmath>
#include <cstring>

using namespace LAMMPS_NS;
using namespace FixConst;

static const char *const STYLE = "Fix epd/field";

FixEPDField::FixEPDField(LAMMPS *lmp, int narg, char **arg) :
    Fix(lmp, narg, arg), sums_current(false), resistances_elsewhere(false),
    wall_lubrication_on(true)
{
  vector_flag = 1;
  size_vector = NSUM;
  global_freq = 1;
  extvector = 1;
  for (double &s : sums) s = 0.0;

  bool have_efield = false, have_zeta = false, have_viscosity = false, have_permittivity = false;
  const std::string cmd = "fix epd/field";
  auto number = [&](const char *key, int index) {
    return EPD::parse_number(lmp, cmd, key, narg, arg, index);
  };
  auto positive = [&](const char *key, int index, bool allow_zero = false) {
    return EPD::parse_positive(lmp, cmd, STYLE, key, narg, arg, index, allow_zero);
  };

  int iarg = 3;
  while (iarg < narg) {
    const char *key = arg[iarg];
    if (strcmp(key, "efield") == 0) {
      for (int d = 0; d < 3; d++) params.efield[d] = number(key, iarg + 1 + d);
      have_efield = true;
      iarg += 4;
    } else if (strcmp(key, "zeta") == 0) {
      params.zeta = number(key, iarg + 1);
      have_zeta = true;
      iarg += 2;
    } else if (strcmp(key, "viscosity") == 0) {
      params.viscosity = positive(key, iarg + 1);
      have_viscosity = true;
      iarg += 2;
    } else if (strcmp(key, "permittivity") == 0) {
      params.rel_permittivity = positive(key, iarg + 1);
      have_permittivity = true;
      iarg += 2;
    } else if (strcmp(key, "kappa") == 0) {
      params.kappa = positive(key, iarg + 1);
      iarg += 2;
    } else if (strcmp(key, "gravity") == 0) {
      for (int d = 0; d < 3; d++) params.gravity[d] = number(key, iarg + 1 + d);
      iarg += 4;
    } else if (strcmp(key, "fluid_density") == 0) {
      params.fluid_density = positive(key, iarg + 1, true);
      iarg += 2;
    } else if (strcmp(key, "wall") == 0) {
      if (iarg + 2 >= narg)
        error->all(FLERR, "Illegal fix epd/field command: wall expects FACE COORD");
      const char *face = arg[iarg + 1];
      static const char *const faces[6] = {"xlo", "xhi", "ylo", "yhi", "zlo", "zhi"};
      int which = -1;
      for (int k = 0; k < 6; k++)
        if (strcmp(face, faces[k]) == 0) which = k;
      if (which < 0)
        error->all(FLERR, "{} wall face must be one of xlo xhi ylo yhi zlo zhi, got {}", STYLE,
                   face);
      Wall w{which / 2, (which % 2 == 0) ? 1 : -1, number("wall", iarg + 2)};
      for (const Wall &other : walls)
        if (other.dim == w.dim && other.side == w.side)
          error->all(FLERR, "{} wall {} is given twice", STYLE, face);
      if (domain->periodicity[w.dim])
        error->all(FLERR, "{} wall {} requires a non-periodic {} dimension", STYLE, face,
                   "xyz"[w.dim]);
      walls.push_back(w);
      iarg += 3;
    } else if (strcmp(key, "wall_lubrication") == 0) {
      if (iarg + 1 >= narg)
        error->all(FLERR, "Illegal fix epd/field command: wall_lubrication expects yes or no");
      wall_lubrication_on = utils::logical(FLERR, arg[iarg + 1], false, lmp) == 1;
      iarg += 2;
    } else if (strcmp(key, "wall_cutoff") == 0) {
      wall_lub.cutoff_factor = positive(key, iarg + 1);
      iarg += 2;
    } else if (strcmp(key, "wall_hmin") == 0) {
      wall_lub.gap_floor = positive(key, iarg + 1);
      iarg += 2;
    } else if (strcmp(key, "wall_resistance") == 0) {
      wall_lub.model = EPD::parse_resistance_model(lmp, cmd, STYLE, key, narg, arg, iarg + 1);
      iarg += 2;
    } else {
      error->all(FLERR, "Unknown fix epd/field keyword: {}", key);
    }
  }

  const char *missing = !have_efield         ? "efield"
                        : !have_zeta         ? "zeta"
                        : !have_viscosity    ? "viscosity"
                        : !have_permittivity ? "permittivity"
                                             : nullptr;
  if (missing)
    error->all(FLERR, "Illegal fix epd/field command: missing required keyword {}", missing);
  wall_lub.viscosity = params.viscosity;
  EPD::require_si_and_spheres(lmp, STYLE);
}

int FixEPDField::setmask()
{
  return POST_FORCE;
}

void FixEPDField::init()
{
  EPD::require_si_and_spheres(lmp, STYLE);
  for (const Wall &w : walls)
    if (domain->periodicity[w.dim])
      error->all(FLERR, "{} wall requires a non-periodic {} dimension", STYLE, "xyz"[w.dim]);

  resistances_elsewhere = !modify->get_fix_by_style("^epd/integrate").empty();
  check_particles_and_bounds();

  // The added-mass rescaling must see every force: warn if a later fix still adds some.
  if (params.fluid_density > 0.0 && !resistances_elsewhere) {
    bool after = false;
    for (int k = 0; k < modify->nfix; k++) {
      if (modify->fix[k] == this) {
        after = true;
      } else if (after && (modify->fmask[k] & POST_FORCE)) {
        if (comm->me == 0)
          error->warning(FLERR,
                         "{} {}: fix {} adds forces after the added-mass rescaling; define "
                         "it before fix {}",
                         STYLE, id, modify->fix[k]->id, id);
      }
    }
  }
}

// Refuses atoms of the group the model cannot take, and parameters whose forces or resistances
// overflow for the largest particle of the group (see epd_checks.h).
void FixEPDField::check_particles_and_bounds()
{
  auto in_group = [&](int i) { return (atom->mask[i] & groupbit) != 0; };
  EPD::require_extended_particles(lmp, STYLE, in_group);
  double rmax, mmax;
  EPD::max_radius_and_mass(lmp, in_group, rmax, mmax);
  const std::string largest = fmt::format("largest radius {} m", rmax);
  EPD::require_within_limit(
      lmp, STYLE, "the field force q_eff E", epd::field_force_bound(params, rmax), epd::kForceLimit,
      "N",
      fmt::format("zeta = {} V, |E| = {} V/m, permittivity {}, {}", params.zeta,
                  std::hypot(params.efield[0], params.efield[1], params.efield[2]),
                  params.rel_permittivity, largest));
  EPD::require_within_limit(lmp, STYLE, "gravity + buoyancy",
                            epd::gravity_force_bound(params, rmax, mmax), epd::kForceLimit, "N",
                            fmt::format("largest mass {} kg, fluid_density {} kg/m^3, {}", mmax,
                                        params.fluid_density, largest));
  EPD::require_within_limit(lmp, STYLE, "the Stokes drag resistance",
                            epd::stokes_resistance(params.viscosity, rmax), epd::kResistanceLimit,
                            "kg/s",
                            fmt::format("viscosity {} Pa s, {}", params.viscosity, largest));
  if (!walls.empty() && wall_lubrication_on)
    EPD::require_within_limit(lmp, STYLE, "the wall lubrication resistance at wall_hmin",
                              epd::wall_resistance_bound(wall_lub, rmax), epd::kResistanceLimit,
                              "kg/s",
                              fmt::format("viscosity {} Pa s, wall_hmin {} m, {}", params.viscosity,
                                          wall_lub.gap_floor, largest));
}

// The error message of a number that is not finite in the forces or the velocity of atom i,
// or "" if all are finite.
std::string FixEPDField::non_finite(int i, const epd::FieldForces &ff,
                                    const double wall_force[3]) const
{
  const double *v = atom->v[i], *f = atom->f[i];
  if (epd::all_finite(v, 3) && epd::all_finite(f, 3)) return "";
  const char *term = !epd::all_finite(v, 3)            ? "velocity"
                     : !epd::all_finite(ff.field, 3)   ? "field force"
                     : !epd::all_finite(ff.drag, 3)    ? "Stokes drag"
                     : !epd::all_finite(ff.gravity, 3) ? "gravity + buoyancy"
                     : !epd::all_finite(wall_force, 3) ? "wall lubrication force"
                                                       : "total force (pair styles and fixes)";
  const double *bad = (term[0] == 'v') ? v : f;
  return fmt::format("{}: atom {} has a non-finite {} at step {} ({} {} {})", STYLE, atom->tag[i],
                     term, update->ntimestep, bad[0], bad[1], bad[2]);
}

void FixEPDField::setup(int vflag)
{
  post_force(vflag);
}

void FixEPDField::post_force(int /*vflag*/)
{
  double **x = atom->x;
  double **v = atom->v;
  double **f = atom->f;
  const double *radius = atom->radius;
  const double *rmass = atom->rmass;
  const int *mask = atom->mask;
  const int nlocal = atom->nlocal;

  for (double &s : sums_local) s = 0.0;
  sums_current = false;

  // The first problem (lowest ID) on this rank; all ranks stop together after the loop.
  tagint bad_tag = 0;
  std::string bad_message;
  auto flag = [&](int i, const std::string &message) {
    if (message.empty() || (bad_tag != 0 && atom->tag[i] >= bad_tag)) return;
    bad_tag = atom->tag[i];
    bad_message = message;
  };
  for (int i = 0; i < nlocal; i++) {
    if (!(mask[i] & groupbit)) continue;
    const epd::ParticleDefect defect = epd::particle_defect(radius[i], rmass[i]);
    if (defect != epd::ParticleDefect::None) {
      flag(i, EPD::particle_error(STYLE, atom->tag[i], radius[i], rmass[i], defect) +
                  fmt::format(" at step {}", update->ntimestep));
      continue;
    }
    const epd::FieldForces ff = epd::field_forces(params, radius[i], rmass[i], v[i]);
    double wall_force[3] = {0.0, 0.0, 0.0};
    bool near_wall = false;
    for (const Wall &w : walls) {
      const double gap = epd::wall_gap(x[i][w.dim], w.coord, w.side, radius[i]);
      if (!wall_lubrication_on || !wall_lub.acts(radius[i], gap)) continue;
      near_wall = true;
      wall_force[w.dim] -= wall_lub.resistance(radius[i], gap) * v[i][w.dim];
    }
    for (int d = 0; d < 3; d++) {
      if (resistances_elsewhere)
        f[i][d] += ff.field[d] + ff.gravity[d];
      else
        f[i][d] =
            (f[i][d] + ff.field[d] + ff.drag[d] + ff.gravity[d] + wall_force[d]) * ff.inertia_ratio;
      sums_local[d] += ff.field[d];
      sums_local[3 + d] += ff.drag[d];
      sums_local[6 + d] += ff.gravity[d];
      sums_local[9 + d] += wall_force[d];
    }
    if (near_wall) sums_local[12] += 1.0;
    flag(i, non_finite(i, ff, wall_force));
  }
  EPD::stop_at_lowest(lmp, bad_tag, bad_message);
}

double FixEPDField::compute_vector(int n)
{
  if (!sums_current) {
    MPI_Allreduce(sums_local, sums, NSUM, MPI_DOUBLE, MPI_SUM, world);
    sums_current = true;
  }
  return sums[n];
}
