#include "fix_epd_field.h"

#include "epd_host_checks.h"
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
      const int which = epd::wall_face_index(face);
      if (which < 0)
        error->all(FLERR, "{} wall face must be one of xlo xhi ylo yhi zlo zhi, got {}", STYLE,
                   face);
      const Wall w = epd::electrode_from_face(which, number("wall", iarg + 2));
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
  epd_host::check_field_particles_and_bounds<EPD::LammpsHost>(
      lmp, STYLE, params, wall_lub, !walls.empty() && wall_lubrication_on,
      [&](int i) { return (atom->mask[i] & groupbit) != 0; });
}

void FixEPDField::setup(int vflag)
{
  post_force(vflag);
}

void FixEPDField::post_force(int /*vflag*/)
{
  sums_current = false;
  const epd::FieldTerms terms{params, wall_lub, walls, wall_lubrication_on, resistances_elsewhere};
  epd_host::apply_field_to_group<EPD::LammpsHost>(lmp, terms, groupbit, STYLE, sums_local);
}

double FixEPDField::compute_vector(int n)
{
  if (!sums_current) {
    MPI_Allreduce(sums_local, sums, NSUM, MPI_DOUBLE, MPI_SUM, world);
    sums_current = true;
  }
  return sums[n];
}
