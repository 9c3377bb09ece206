#include "pair_epd_gap_base.h"

#include "epd_lammps_common.h"
#include "epd_physics.h"

#include "atom.h"
#include "comm.h"
#include "error.h"
#include "force.h"
#include "memory.h"
#include "neighbor.h"
#include "utils.h"

#include <cmath>
#include <cstring>

using namespace LAMMPS_NS;

PairEPDGapBase::PairEPDGapBase(LAMMPS *lmp, const char *style_name) :
    Pair(lmp), style(std::string("Pair style ") + style_name), cutoff_factor(1.0),
    gap_floor(epd::kDefaultGapFloor)
{
  restartinfo = 1;
  writedata = 0;
  finitecutflag = 1;
}

PairEPDGapBase::~PairEPDGapBase()
{
  if (allocated) {
    memory->destroy(setflag);
    memory->destroy(cutsq);
  }
}

void PairEPDGapBase::allocate()
{
  allocated = 1;
  const int n = atom->ntypes + 1;
  memory->create(setflag, n, n, "pair:setflag");
  for (int i = 0; i < n; i++)
    for (int j = 0; j < n; j++) setflag[i][j] = 0;
  memory->create(cutsq, n, n, "pair:cutsq");
}

int PairEPDGapBase::parse_gap_keyword(int narg, char **arg, int iarg)
{
  const std::string command = "pair_style " + style.substr(11);
  if (strcmp(arg[iarg], "cutoff") == 0) {
    cutoff_factor = EPD::parse_positive(lmp, command, style, "cutoff", narg, arg, iarg + 1);
    return 2;
  }
  if (strcmp(arg[iarg], "hmin") == 0) {
    gap_floor = EPD::parse_positive(lmp, command, style, "hmin", narg, arg, iarg + 1);
    return 2;
  }
  return 0;
}

void PairEPDGapBase::parse_gap_keywords(int narg, char **arg, int iarg)
{
  while (iarg < narg) {
    const int used = parse_gap_keyword(narg, arg, iarg);
    if (used == 0)
      error->all(FLERR, "Unknown pair_style {} keyword: {}", style.substr(11), arg[iarg]);
    iarg += used;
  }
}

void PairEPDGapBase::coeff_without_values(int narg, char **arg)
{
  int ilo, ihi, jlo, jhi;
  coeff_types(narg, arg, 0, ilo, ihi, jlo, jhi);
  for (int i = ilo; i <= ihi; i++)
    for (int j = std::max(jlo, i); j <= jhi; j++) setflag[i][j] = 1;
}

int PairEPDGapBase::coeff_types(int narg, char **arg, int nextra, int &ilo, int &ihi, int &jlo,
                                int &jhi)
{
  if (narg != 2 + nextra)
    error->all(FLERR, "Incorrect args for pair coefficients of {}: expected {} value(s) after I J",
               style.substr(11), nextra);
  if (!allocated) allocate();
  utils::bounds(FLERR, arg[0], 1, atom->ntypes, ilo, ihi, error);
  utils::bounds(FLERR, arg[1], 1, atom->ntypes, jlo, jhi, error);
  int count = 0;
  for (int i = ilo; i <= ihi; i++)
    for (int j = std::max(jlo, i); j <= jhi; j++) count++;
  if (count == 0) error->all(FLERR, "Incorrect args for pair coefficients of {}", style.substr(11));
  return count;
}

void PairEPDGapBase::init_style()
{
  EPD::require_si_and_spheres(lmp, style);
  // Atoms of every type this style may compute (set explicitly, or mixed from I,I and J,J).
  std::vector<char> uses(atom->ntypes + 1, 0);
  for (int i = 1; i <= atom->ntypes; i++)
    for (int j = 1; j <= atom->ntypes; j++) {
      const int lo = std::min(i, j), hi = std::max(i, j);
      if (allocated && (setflag[lo][hi] || (setflag[i][i] && setflag[j][j]))) uses[i] = 1;
    }
  EPD::require_extended_particles(lmp, style, [&](int k) { return uses[atom->type[k]] != 0; });
  neighbor->add_request(this);
  maxrad = EPD::max_radius_per_type(lmp);
  active.assign(atom->ntypes + 1, std::vector<char>(atom->ntypes + 1, 0));
}

double PairEPDGapBase::init_one(int i, int j)
{
  if (setflag[i][j] == 0 && !(setflag[i][i] && setflag[j][j]))
    error->all(FLERR, "{}: pair coefficients for types {} {} are not set", style, i, j);
  if ((int) maxrad.size() <= atom->ntypes) maxrad = EPD::max_radius_per_type(lmp);
  if ((int) active.size() <= atom->ntypes)
    active.assign(atom->ntypes + 1, std::vector<char>(atom->ntypes + 1, 0));
  active[i][j] = active[j][i] = 1;
  // Largest centre distance at which two atoms of these types can interact.
  double cut = maxrad[i] + maxrad[j] + epd::pair_cutoff_gap(maxrad[i], maxrad[j], cutoff_factor);
  // A type without atoms (yet) must not make the neighbor cut-off vanish.
  if (cut <= 0.0) cut = gap_floor;
  return cut;
}

void PairEPDGapBase::write_restart(FILE *fp)
{
  write_restart_settings(fp);
  for (int i = 1; i <= atom->ntypes; i++)
    for (int j = i; j <= atom->ntypes; j++) {
      fwrite(&setflag[i][j], sizeof(int), 1, fp);
      if (setflag[i][j]) write_pair_restart(fp, i, j);
    }
}

void PairEPDGapBase::read_restart(FILE *fp)
{
  read_restart_settings(fp);
  allocate();
  const int me = comm->me;
  for (int i = 1; i <= atom->ntypes; i++)
    for (int j = i; j <= atom->ntypes; j++) {
      if (me == 0) utils::sfread(FLERR, &setflag[i][j], sizeof(int), 1, fp, nullptr, error);
      MPI_Bcast(&setflag[i][j], 1, MPI_INT, 0, world);
      if (setflag[i][j]) read_pair_restart(fp, i, j);
    }
}

void PairEPDGapBase::write_restart_settings(FILE *fp)
{
  fwrite(&cutoff_factor, sizeof(double), 1, fp);
  fwrite(&gap_floor, sizeof(double), 1, fp);
  fwrite(&offset_flag, sizeof(int), 1, fp);
  fwrite(&mix_flag, sizeof(int), 1, fp);
  write_style_settings(fp);
}

void PairEPDGapBase::read_restart_settings(FILE *fp)
{
  if (comm->me == 0) {
    utils::sfread(FLERR, &cutoff_factor, sizeof(double), 1, fp, nullptr, error);
    utils::sfread(FLERR, &gap_floor, sizeof(double), 1, fp, nullptr, error);
    utils::sfread(FLERR, &offset_flag, sizeof(int), 1, fp, nullptr, error);
    utils::sfread(FLERR, &mix_flag, sizeof(int), 1, fp, nullptr, error);
  }
  MPI_Bcast(&cutoff_factor, 1, MPI_DOUBLE, 0, world);
  MPI_Bcast(&gap_floor, 1, MPI_DOUBLE, 0, world);
  MPI_Bcast(&offset_flag, 1, MPI_INT, 0, world);
  MPI_Bcast(&mix_flag, 1, MPI_INT, 0, world);
  read_style_settings(fp);
}
