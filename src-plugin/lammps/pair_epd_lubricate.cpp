#include "pair_epd_lubricate.h"

#include "epd_lammps_common.h"
#include "epd_physics.h"

#include "atom.h"
#include "comm.h"
#include "error.h"
#include "force.h"
#include "modify.h"
#include "neigh_list.h"
#include "utils.h"

#include <cstring>

using namespace LAMMPS_NS;

PairEPDLubricate::PairEPDLubricate(LAMMPS *lmp) :
    PairEPDGapBase(lmp, "epd/lubricate"), viscosity(0.0), model(epd::ResistanceModel::paper),
    resistance_elsewhere(false)
{
}

void PairEPDLubricate::settings(int narg, char **arg)
{
  if (narg < 1)
    error->all(FLERR, "Illegal pair_style epd/lubricate command: missing viscosity mu (Pa s)");
  viscosity = EPD::parse_positive(lmp, "pair_style epd/lubricate", "Pair style epd/lubricate",
                                  "viscosity", narg, arg, 0);
  model = epd::ResistanceModel::paper;
  int iarg = 1;
  while (iarg < narg) {
    if (strcmp(arg[iarg], "resistance") == 0) {
      model = EPD::parse_resistance_model(lmp, "pair_style epd/lubricate", style, "resistance",
                                          narg, arg, iarg + 1);
      iarg += 2;
      continue;
    }
    const int used = parse_gap_keyword(narg, arg, iarg);
    if (used == 0) error->all(FLERR, "Unknown pair_style epd/lubricate keyword: {}", arg[iarg]);
    iarg += used;
  }
}

void PairEPDLubricate::coeff(int narg, char **arg)
{
  coeff_without_values(narg, arg);
}

void PairEPDLubricate::init_style()
{
  PairEPDGapBase::init_style();
  if (!comm->ghost_velocity)
    error->all(
        FLERR,
        "Pair style epd/lubricate requires ghost atoms store velocity: use comm_modify vel yes");
  resistance_elsewhere = !modify->get_fix_by_style("^epd/integrate").empty();
}

double PairEPDLubricate::init_one(int i, int j)
{
  const double cut = PairEPDGapBase::init_one(i, j);
  EPD::require_within_limit(
      lmp, style, fmt::format("the lubrication resistance of types {} {} at the gap floor", i, j),
      epd::pair_resistance_bound(lubrication(), maxrad[i], maxrad[j]), epd::kResistanceLimit,
      "kg/s",
      fmt::format("mu = {} Pa s, largest radii {} and {} m, hmin {} m", viscosity, maxrad[i],
                  maxrad[j], gap_floor));
  return cut;
}

void PairEPDLubricate::compute(int eflag, int vflag)
{
  if (resistance_elsewhere) {
    ev_init(eflag, vflag);
    return;
  }
  double **v = atom->v;
  const double *radius = atom->radius;
  const epd::PairLubrication lub = lubrication();
  compute_pairs(eflag, vflag,
                [&](int i, int j, const double *del, double rsq, double, double gap, double &) {
                  const double dv[3] = {v[i][0] - v[j][0], v[i][1] - v[j][1], v[i][2] - v[j][2]};
                  return lub.force_over_r_vector(radius[i], radius[j], gap, del, dv, rsq);
                });
}

double PairEPDLubricate::single(int i, int j, int /*itype*/, int /*jtype*/, double rsq,
                                double /*factor_coul*/, double /*factor_lj*/, double &fforce)
{
  fforce = 0.0;
  double **x = atom->x;
  double **v = atom->v;
  const double *radius = atom->radius;
  double r, gap;
  if (!gap_in_range(radius[i], radius[j], rsq, r, gap)) return 0.0;
  const epd::PairLubrication lub = lubrication();
  const double del[3] = {x[i][0] - x[j][0], x[i][1] - x[j][1], x[i][2] - x[j][2]};
  const double dv[3] = {v[i][0] - v[j][0], v[i][1] - v[j][1], v[i][2] - v[j][2]};
  fforce = lub.force_over_r_vector(radius[i], radius[j], gap, del, dv, rsq);
  return 0.0;
}

// The law follows the viscosity as an int (0 paper, 1 accurate).
void PairEPDLubricate::write_style_settings(FILE *fp)
{
  fwrite(&viscosity, sizeof(double), 1, fp);
  const int law = (model == epd::ResistanceModel::accurate) ? 1 : 0;
  fwrite(&law, sizeof(int), 1, fp);
}

void PairEPDLubricate::read_style_settings(FILE *fp)
{
  int law = 0;
  if (comm->me == 0) {
    utils::sfread(FLERR, &viscosity, sizeof(double), 1, fp, nullptr, error);
    utils::sfread(FLERR, &law, sizeof(int), 1, fp, nullptr, error);
  }
  MPI_Bcast(&viscosity, 1, MPI_DOUBLE, 0, world);
  MPI_Bcast(&law, 1, MPI_INT, 0, world);
  model = (law == 1) ? epd::ResistanceModel::accurate : epd::ResistanceModel::paper;
}
