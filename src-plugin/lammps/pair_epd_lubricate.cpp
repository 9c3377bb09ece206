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
    PairEPDGapBase(lmp, "epd/lubricate"), viscosity(0.0), resistance_elsewhere(false)
{
}

void PairEPDLubricate::settings(int narg, char **arg)
{
  if (narg < 1)
    error->all(FLERR, "Illegal pair_style epd/lubricate command: missing viscosity mu (Pa s)");
  viscosity = EPD::parse_positive(lmp, "pair_style epd/lubricate", "Pair style epd/lubricate",
                                  "viscosity", narg, arg, 0);
  parse_gap_keywords(narg, arg, 1);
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
  compute_pairs(eflag, vflag, epd::LubricationPair{lubrication(), atom->v, atom->radius});
}

double PairEPDLubricate::single(int i, int j, int /*itype*/, int /*jtype*/, double rsq,
                                double /*factor_coul*/, double /*factor_lj*/, double &fforce)
{
  fforce = 0.0;
  double **x = atom->x;
  double r, gap, no_energy;
  if (!gap_in_range(atom->radius[i], atom->radius[j], rsq, r, gap)) return 0.0;
  const double del[3] = {x[i][0] - x[j][0], x[i][1] - x[j][1], x[i][2] - x[j][2]};
  fforce =
      epd::LubricationPair{lubrication(), atom->v, atom->radius}(i, j, del, rsq, r, gap, no_energy);
  return 0.0;
}

void PairEPDLubricate::write_style_settings(FILE *fp)
{
  fwrite(&viscosity, sizeof(double), 1, fp);
}

void PairEPDLubricate::read_style_settings(FILE *fp)
{
  if (comm->me == 0) utils::sfread(FLERR, &viscosity, sizeof(double), 1, fp, nullptr, error);
  MPI_Bcast(&viscosity, 1, MPI_DOUBLE, 0, world);
}
