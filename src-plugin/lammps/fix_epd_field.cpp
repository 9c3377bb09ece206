#include "fix_epd_field.h"

#include "epd_field_args.h"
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

  epd::ElectrodeField parsed;
  epd_host::parse_field_args<EPD::LammpsHost>(lmp, narg, arg, domain->periodicity, parsed);
  params = parsed.params;
  wall_lub = parsed.wall;
  wall_lubrication_on = parsed.wall_lubrication_on;
  walls = parsed.walls;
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
