#include "fix_epd_field_liggghts.h"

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
static const char *const COMMAND = "fix epd/field";

[[noreturn]] static void fail(LAMMPS *lmp, const char *file, int line, const std::string &message)
{
  LiggghtsHost::fail(lmp, file, line, message);
}

static double number(LAMMPS *lmp, const char *key, int narg, char **arg, int index)
{
  return epd_host::parse_number<LiggghtsHost>(lmp, COMMAND, key, narg, arg, index);
}

static double positive(LAMMPS *lmp, const char *key, int narg, char **arg, int index,
                       bool allow_zero)
{
  return epd_host::parse_positive<LiggghtsHost>(lmp, COMMAND, STYLE, key, narg, arg, index,
                                                allow_zero);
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

  // Keyword -> (count of numbers, where they go, whether they must be > 0 / >= 0).
  struct NumberKey {
    const char *key;
    int count;
    double *target;
    int sign;    // 0: any, 1: > 0, 2: >= 0
    bool required;
    bool seen;
  };
  NumberKey keys[] = {
      {"efield", 3, params.efield, 0, true, false},
      {"zeta", 1, &params.zeta, 0, true, false},
      {"viscosity", 1, &params.viscosity, 1, true, false},
      {"permittivity", 1, &params.rel_permittivity, 1, true, false},
      {"kappa", 1, &params.kappa, 1, false, false},
      {"gravity", 3, params.gravity, 0, false, false},
      {"fluid_density", 1, &params.fluid_density, 2, false, false},
      {"wall_cutoff", 1, &wall_lub.cutoff_factor, 1, false, false},
      {"wall_hmin", 1, &wall_lub.gap_floor, 1, false, false},
  };
  int iarg = 3;
  while (iarg < narg) {
    const char *key = arg[iarg];
    NumberKey *found = nullptr;
    for (NumberKey &k : keys)
      if (strcmp(key, k.key) == 0) found = &k;
    if (found) {
      for (int d = 0; d < found->count; d++)
        found->target[d] = found->sign == 0
                               ? number(lmp, key, narg, arg, iarg + 1 + d)
                               : positive(lmp, key, narg, arg, iarg + 1 + d, found->sign == 2);
      found->seen = true;
      iarg += 1 + found->count;
    } else if (strcmp(key, "wall") == 0) {
      parse_wall(narg, arg, iarg);
      iarg += 3;
    } else if (strcmp(key, "wall_lubrication") == 0) {
      wall_lubrication_on = LiggghtsHost::logical(lmp, COMMAND, key, narg, arg, iarg + 1);
      iarg += 2;
    } else if (strcmp(key, "wall_resistance") == 0) {
      wall_lub.model = epd_host::parse_resistance_model<LiggghtsHost>(lmp, COMMAND, STYLE, key,
                                                                      narg, arg, iarg + 1);
      iarg += 2;
    } else {
      fail(lmp, FLERR, text("Unknown fix epd/field keyword: ", key));
    }
  }
  for (const NumberKey &k : keys)
    if (k.required && !k.seen)
      fail(lmp, FLERR, text("Illegal fix epd/field command: missing required keyword ", k.key));
  wall_lub.viscosity = params.viscosity;
  epd_host::require_si_and_spheres<LiggghtsHost>(lmp, STYLE);
}

void FixField::parse_wall(int narg, char **arg, int iarg)
{
  if (iarg + 2 >= narg) fail(lmp, FLERR, "Illegal fix epd/field command: wall expects FACE COORD");
  const char *face = arg[iarg + 1];
  const int which = epd::wall_face_index(face);
  if (which < 0)
    fail(lmp, FLERR, text(STYLE, " wall face must be one of xlo xhi ylo yhi zlo zhi, got ", face));
  const epd::Electrode w =
      epd::electrode_from_face(which, number(lmp, "wall", narg, arg, iarg + 2));
  for (const epd::Electrode &other : walls)
    if (other.dim == w.dim && other.side == w.side)
      fail(lmp, FLERR, text(STYLE, " wall ", face, " is given twice"));
  if (domain->periodicity[w.dim])
    fail(lmp, FLERR,
         text(STYLE, " wall ", face, " requires a non-periodic ", "xyz"[w.dim], " dimension"));
  walls.push_back(w);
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
