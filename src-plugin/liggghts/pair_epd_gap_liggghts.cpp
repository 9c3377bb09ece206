#include "pair_epd_gap_liggghts.h"

#include "epd_liggghts_common.h"

#include "comm.h"
#include "error.h"
#include "memory.h"
#include "neighbor.h"

#include <algorithm>
#include <cstring>
#include <mpi.h>

using namespace LAMMPS_NS;
using namespace LAMMPS_NS::LigEPD;

PairGapBase::PairGapBase(LAMMPS *lmp, const char *style_name) :
    Pair(lmp), name(style_name), style(std::string("Pair style ") + style_name), cutoff_factor(1.0),
    gap_floor(epd::kDefaultGapFloor)
{
  restartinfo = 1;
  single_enable = 1;
}

PairGapBase::~PairGapBase()
{
  if (allocated) {
    memory->destroy(setflag);
    memory->destroy(cutsq);
  }
}

void PairGapBase::allocate()
{
  allocated = 1;
  const int n = atom->ntypes + 1;
  memory->create(setflag, n, n, "pair:setflag");
  for (int i = 0; i < n; i++)
    for (int j = 0; j < n; j++) setflag[i][j] = 0;
  memory->create(cutsq, n, n, "pair:cutsq");
}

void PairGapBase::parse_gap_keywords(int narg, char **arg, int iarg)
{
  const std::string command = "pair_style " + name;
  while (iarg < narg) {
    if (strcmp(arg[iarg], "cutoff") == 0)
      cutoff_factor = positive(lmp, command, style, "cutoff", narg, arg, iarg + 1);
    else if (strcmp(arg[iarg], "hmin") == 0)
      gap_floor = positive(lmp, command, style, "hmin", narg, arg, iarg + 1);
    else
      fail(lmp, FLERR, text("Unknown pair_style ", name, " keyword: ", arg[iarg]));
    iarg += 2;
  }
}

void PairGapBase::coeff_types(int narg, char **arg, int nextra, int &ilo, int &ihi, int &jlo,
                              int &jhi)
{
  if (narg != 2 + nextra)
    fail(lmp, FLERR,
         text("Incorrect args for pair coefficients of ", name, ": expected ", nextra,
              " value(s) after I J"));
  if (!allocated) allocate();
  force->bounds(arg[0], atom->ntypes, ilo, ihi);
  force->bounds(arg[1], atom->ntypes, jlo, jhi);
  if (ilo > ihi || jlo > jhi || std::max(jlo, ilo) > jhi)
    fail(lmp, FLERR, text("Incorrect args for pair coefficients of ", name));
}

void PairGapBase::coeff_without_values(int narg, char **arg)
{
  int ilo, ihi, jlo, jhi;
  coeff_types(narg, arg, 0, ilo, ihi, jlo, jhi);
  for (int i = ilo; i <= ihi; i++)
    for (int j = std::max(jlo, i); j <= jhi; j++) setflag[i][j] = 1;
}

void PairGapBase::init_style()
{
  require_si_and_spheres(lmp, style);
  // Atoms of every type this style may compute (set explicitly, or mixed from I,I and J,J).
  std::vector<char> uses(atom->ntypes + 1, 0);
  for (int i = 1; i <= atom->ntypes; i++)
    for (int j = 1; j <= atom->ntypes; j++) {
      const int lo = std::min(i, j), hi = std::max(i, j);
      if (allocated && (setflag[lo][hi] || (setflag[i][i] && setflag[j][j]))) uses[i] = 1;
    }
  require_extended_particles(lmp, style, [&](int k) { return uses[atom->type[k]] != 0; });
  neighbor->request(this);
  maxrad = max_radius_per_type(lmp);
}

double PairGapBase::init_one(int i, int j)
{
  if (setflag[i][j] == 0 && !(setflag[i][i] && setflag[j][j]))
    fail(lmp, FLERR, text(style, ": pair coefficients for types ", i, " ", j, " are not set"));
  if ((int) maxrad.size() <= atom->ntypes) maxrad = max_radius_per_type(lmp);
  // Largest centre distance at which two atoms of these types can interact.
  double cut = maxrad[i] + maxrad[j] + epd::pair_cutoff_gap(maxrad[i], maxrad[j], cutoff_factor);
  // A type without atoms (yet) must not make the neighbor cut-off vanish.
  if (cut <= 0.0) cut = gap_floor;
  cover_ghosts_for(lmp, cut);
  return cut;
}

void PairGapBase::read_restart_bytes(FILE *fp, void *value, int bytes)
{
  if (comm->me == 0 && fread(value, bytes, 1, fp) != 1)
    fail(lmp, FLERR, text(style, ": the restart file ends early"));
  MPI_Bcast(value, bytes, MPI_BYTE, 0, world);
}

void PairGapBase::write_restart(FILE *fp)
{
  write_restart_settings(fp);
  for (int i = 1; i <= atom->ntypes; i++)
    for (int j = i; j <= atom->ntypes; j++) {
      restart_write(fp, setflag[i][j]);
      if (setflag[i][j]) write_pair_restart(fp, i, j);
    }
}

void PairGapBase::read_restart(FILE *fp, const int major, const int minor)
{
  read_restart_settings(fp, major, minor);
  allocate();
  for (int i = 1; i <= atom->ntypes; i++)
    for (int j = i; j <= atom->ntypes; j++) {
      restart_read(fp, setflag[i][j]);
      if (setflag[i][j]) read_pair_restart(fp, i, j);
    }
}

void PairGapBase::write_restart_settings(FILE *fp)
{
  restart_write(fp, cutoff_factor);
  restart_write(fp, gap_floor);
  restart_write(fp, offset_flag);
  restart_write(fp, mix_flag);
  write_style_settings(fp);
}

void PairGapBase::read_restart_settings(FILE *fp, const int, const int)
{
  restart_read(fp, cutoff_factor);
  restart_read(fp, gap_floor);
  restart_read(fp, offset_flag);
  restart_read(fp, mix_flag);
  read_style_settings(fp);
}
