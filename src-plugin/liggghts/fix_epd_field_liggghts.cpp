#include "fix_epd_field_liggghts.h"

#include "epd_field_args.h"
#include "epd_host_checks.h"
#include "epd_liggghts_common.h"

#include "atom.h"
#include "comm.h"
#include "domain.h"
#include "error.h"
#include "modify.h"
#include "update.h"

#include <cmath>
#include <cstring>
#include <mpi.h>

using namespace LAMMPS_NS;
using namespace LAMMPS_NS::LigEPD;
using namespace FixConst;
using epd_host::text;

static const char *const STYLE = "Fix epd/field";

[[noreturn]] static void fail(LAMMPS *lmp, const char *file, int line, const std::string &message)
{
  LiggghtsHost::fail(lmp, file, line, message);
}

FixField::FixField(LAMMPS *lmp, int narg, char **arg) :
    Fix(lmp, narg, arg), wall_lubrication_on(true), resistances_elsewhere(false),
    sums_current(false)
{
  vector_flag = 1;
  size_vector = epd::kFieldSums;
  global_freq = 1;
  extvector = 1;
  for (double &s : sums) s = 0.0;
  for (double &s : sums_local) s = 0.0;

  epd::ElectrodeField parsed;
  epd_host::parse_field_args<LiggghtsHost>(lmp, narg, arg, domain->periodicity, parsed);
  params = parsed.params;
  wall_lub = parsed.wall;
  wall_lubrication_on = parsed.wall_lubrication_on;
  walls = parsed.walls;
  epd_host::require_si_and_spheres<LiggghtsHost>(lmp, STYLE);
}

int FixField::setmask()
{
  return POST_FORCE;
}

void FixField::init()
{
  epd_host::require_si_and_spheres<LiggghtsHost>(lmp, STYLE);
  for (const epd::Electrode &w : walls)
    if (domain->periodicity[w.dim])
      fail(lmp, FLERR, text(STYLE, " wall requires a non-periodic ", "xyz"[w.dim], " dimension"));
  resistances_elsewhere = LiggghtsHost::count_fixes(lmp, "epd/integrate") > 0;
  check_particles_and_bounds();

  // The added-mass rescaling must see every force: warn if a later fix still adds some.
  if (params.fluid_density > 0.0 && !resistances_elsewhere) {
    bool after = false;
    for (int k = 0; k < modify->nfix; k++) {
      if (modify->fix[k] == this)
        after = true;
      else if (after && (modify->fmask[k] & POST_FORCE) && comm->me == 0)
        error->warning(FLERR, text(STYLE, " ", id, ": fix ", modify->fix[k]->id,
                                   " adds forces after the added-mass rescaling; define it "
                                   "before fix ",
                                   id)
                                  .c_str());
    }
  }
}

void FixField::check_particles_and_bounds()
{
  epd_host::check_field_particles_and_bounds<LiggghtsHost>(
      lmp, STYLE, params, wall_lub, !walls.empty() && wall_lubrication_on,
      [&](int i) { return (atom->mask[i] & groupbit) != 0; });
}

void FixField::setup(int vflag)
{
  post_force(vflag);
}

void FixField::post_force(int)
{
  sums_current = false;
  const epd::FieldTerms terms{params, wall_lub, walls, wall_lubrication_on, resistances_elsewhere};
  epd_host::apply_field_to_group<LiggghtsHost>(lmp, terms, groupbit, STYLE, sums_local);
}

double FixField::compute_vector(int n)
{
  if (!sums_current) {
    MPI_Allreduce(sums_local, sums, epd::kFieldSums, MPI_DOUBLE, MPI_SUM, world);
    sums_current = true;
  }
  return sums[n];
}
