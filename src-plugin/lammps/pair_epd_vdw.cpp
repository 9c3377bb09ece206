#include "pair_epd_vdw.h"

#include "epd_lammps_common.h"
#include "epd_physics.h"

#include "atom.h"
#include "comm.h"
#include "error.h"
#include "force.h"
#include "memory.h"
#include "neigh_list.h"
#include "utils.h"

#include <cmath>
#include <cstring>

using namespace LAMMPS_NS;

PairEPDVdW::PairEPDVdW(LAMMPS *lmp) : PairEPDGapBase(lmp, "epd/vdw"), hamaker(nullptr) {}

PairEPDVdW::~PairEPDVdW()
{
  if (allocated) memory->destroy(hamaker);
}

void PairEPDVdW::allocate()
{
  PairEPDGapBase::allocate();
  const int n = atom->ntypes + 1;
  memory->create(hamaker, n, n, "pair:hamaker");
}

void PairEPDVdW::settings(int narg, char **arg)
{
  parse_gap_keywords(narg, arg, 0);
}

void PairEPDVdW::coeff(int narg, char **arg)
{
  if (narg != 3)
    error->all(FLERR, "Incorrect args for pair coefficients of epd/vdw: expected I J A_H");
  int ilo, ihi, jlo, jhi;
  coeff_types(narg, arg, 1, ilo, ihi, jlo, jhi);
  const double a = EPD::parse_number(lmp, "pair_coeff epd/vdw", "A_H", narg, arg, 2);
  if (!std::isfinite(a)) error->all(FLERR, "Pair style epd/vdw A_H must be finite, got {}", arg[2]);
  for (int i = ilo; i <= ihi; i++)
    for (int j = std::max(jlo, i); j <= jhi; j++) {
      hamaker[i][j] = a;
      setflag[i][j] = 1;
    }
}

double PairEPDVdW::init_one(int i, int j)
{
  const double cut = PairEPDGapBase::init_one(i, j);
  if (setflag[i][j] == 0) {
    // Combining rule for Hamaker constants of two materials across the same medium.
    if (hamaker[i][i] < 0.0 || hamaker[j][j] < 0.0)
      error->all(FLERR,
                 "Pair style epd/vdw cannot mix negative A_H for types {} {}: set "
                 "pair_coeff {} {} explicitly",
                 i, j, i, j);
    hamaker[i][j] = sqrt(hamaker[i][i] * hamaker[j][j]);
  }
  hamaker[j][i] = hamaker[i][j];
  const epd::PairVanDerWaals law = evaluator(i, j);
  EPD::require_within_limit(
      lmp, style, fmt::format("the van der Waals force of types {} {} at the gap floor", i, j),
      epd::vdw_force_bound(law, maxrad[i], maxrad[j]), epd::kForceLimit, "N",
      fmt::format("A_H = {} J, largest radii {} and {} m, hmin {} m", hamaker[i][j], maxrad[i],
                  maxrad[j], gap_floor));
  return cut;
}

void PairEPDVdW::compute(int eflag, int vflag)
{
  compute_surface_force(eflag, vflag,
                        [this](int itype, int jtype) { return evaluator(itype, jtype); });
}

double PairEPDVdW::single(int i, int j, int itype, int jtype, double rsq, double /*factor_coul*/,
                          double /*factor_lj*/, double &fforce)
{
  return single_surface_force(i, j, rsq, evaluator(itype, jtype), fforce);
}

void *PairEPDVdW::extract(const char *str, int &dim)
{
  dim = 2;
  if (strcmp(str, "hamaker") == 0) return (void *) hamaker;
  return nullptr;
}

void PairEPDVdW::write_pair_restart(FILE *fp, int i, int j)
{
  fwrite(&hamaker[i][j], sizeof(double), 1, fp);
}

void PairEPDVdW::read_pair_restart(FILE *fp, int i, int j)
{
  if (comm->me == 0) utils::sfread(FLERR, &hamaker[i][j], sizeof(double), 1, fp, nullptr, error);
  MPI_Bcast(&hamaker[i][j], 1, MPI_DOUBLE, 0, world);
}
