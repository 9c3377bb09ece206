#include "epd_lammps_common.h"

#include "atom.h"
#include "error.h"
#include "update.h"
#include "utils.h"

#include <cstring>
#include <mpi.h>

using namespace LAMMPS_NS;

double EPD::parse_number(LAMMPS *lmp, const std::string &style, const std::string &keyword,
                         int narg, char **arg, int index)
{
  if (index >= narg)
    lmp->error->all(FLERR, "Illegal {} command: missing value for {}", style, keyword);
  if (!utils::is_double(arg[index]))
    lmp->error->all(FLERR, "Illegal {} command: {} expects a number, got '{}'", style, keyword,
                    arg[index]);
  return utils::numeric(FLERR, arg[index], false, lmp);
}

double EPD::parse_positive(LAMMPS *lmp, const std::string &command, const std::string &style,
                           const std::string &keyword, int narg, char **arg, int index,
                           bool allow_zero)
{
  const double value = parse_number(lmp, command, keyword, narg, arg, index);
  if (!(value > 0.0 || (allow_zero && value == 0.0)))
    lmp->error->all(FLERR, "{} {} must be {} 0, got {}", style, keyword, allow_zero ? ">=" : ">",
                    arg[index]);
  return value;
}

void EPD::require_si_and_spheres(LAMMPS *lmp, const std::string &style)
{
  if (strcmp(lmp->update->unit_style, "si") != 0)
    lmp->error->all(FLERR, "{} requires units si, not units {}", style, lmp->update->unit_style);
  if (!lmp->atom->radius_flag || !lmp->atom->rmass_flag)
    lmp->error->all(FLERR, "{} requires atom attributes radius and rmass (atom_style sphere)",
                    style);
}

std::vector<double> EPD::max_radius_per_type(LAMMPS *lmp)
{
  Atom *atom = lmp->atom;
  std::vector<double> local(atom->ntypes + 1, 0.0), global(atom->ntypes + 1, 0.0);
  for (int i = 0; i < atom->nlocal; i++)
    local[atom->type[i]] = std::max(local[atom->type[i]], atom->radius[i]);
  MPI_Allreduce(local.data(), global.data(), atom->ntypes + 1, MPI_DOUBLE, MPI_MAX, lmp->world);
  return global;
}
