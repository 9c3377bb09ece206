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
  int iarg = 0;
  while (iarg < narg) {
    const int used = parse_gap_keyword(narg, arg, iarg);
    if (used == 0) error->all(FLERR, "Unknown pair_style epd/vdw keyword: {}", arg[iarg]);
    iarg += used;
  }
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

double PairEPDVdW::pair_energy(const epd::PairVanDerWaals &vdw, double ri, double rj,
                               double gap) const
{
  double e = vdw.energy(ri, rj, gap);
  if (offset_flag) e -= vdw.energy(ri, rj, epd::pair_cutoff_gap(ri, rj, cutoff_factor));
  return e;
}

void PairEPDVdW::compute(int eflag, int vflag)
{
  ev_init(eflag, vflag);

  double **x = atom->x;
  const double *radius = atom->radius;
  const int *type = atom->type;
  const int nlocal = atom->nlocal;
  const int newton_pair = force->newton_pair;

  epd::PairVanDerWaals vdw{0.0, cutoff_factor, gap_floor};

  const int inum = list->inum;
  const int *ilist = list->ilist;
  const int *numneigh = list->numneigh;
  int **firstneigh = list->firstneigh;

  for (int ii = 0; ii < inum; ii++) {
    const int i = ilist[ii];
    const int *jlist = firstneigh[i];
    const int jnum = numneigh[i];
    for (int jj = 0; jj < jnum; jj++) {
      const int j = jlist[jj] & NEIGHMASK;
      const double del[3] = {x[i][0] - x[j][0], x[i][1] - x[j][1], x[i][2] - x[j][2]};
      const double rsq = del[0] * del[0] + del[1] * del[1] + del[2] * del[2];
      double r, gap;
      if (!gap_in_range(radius[i], radius[j], rsq, r, gap)) continue;
      vdw.hamaker = hamaker[type[i]][type[j]];
      const double fpair = vdw.force_over_r(radius[i], radius[j], gap, r);
      const double evdwl = eflag ? pair_energy(vdw, radius[i], radius[j], gap) : 0.0;
      apply_pair_force(i, j, nlocal, newton_pair, del, fpair, evdwl);
    }
  }
  if (vflag_fdotr) virial_fdotr_compute();
}

double PairEPDVdW::single(int i, int j, int itype, int jtype, double rsq, double /*factor_coul*/,
                          double /*factor_lj*/, double &fforce)
{
  fforce = 0.0;
  const double *radius = atom->radius;
  double r, gap;
  if (!gap_in_range(radius[i], radius[j], rsq, r, gap)) return 0.0;
  const epd::PairVanDerWaals vdw{hamaker[itype][jtype], cutoff_factor, gap_floor};
  fforce = vdw.force_over_r(radius[i], radius[j], gap, r);
  return pair_energy(vdw, radius[i], radius[j], gap);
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
