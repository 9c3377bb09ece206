#include "epd_lammps_common.h"

#include "epd_host_checks.h"

#include "atom.h"
#include "comm.h"
#include "error.h"
#include "modify.h"
#include "neighbor.h"
#include "update.h"
#include "utils.h"

#include <cmath>
#include <cstring>
#include <mpi.h>

using namespace LAMMPS_NS;
using EPD::LammpsHost;

const char *const LammpsHost::comm_velocity_command = "comm_modify vel yes";

void LammpsHost::fail(LAMMPS *lmp, const char *file, int line, const std::string &message)
{
  lmp->error->all(file, line, message);
}

bool LammpsHost::is_number(const char *word)
{
  return utils::is_double(word);
}

double LammpsHost::numeric(LAMMPS *lmp, const char *word)
{
  return utils::numeric(FLERR, word, false, lmp);
}

void LammpsHost::bounds(LAMMPS *lmp, const char *word, int ntypes, int &lo, int &hi)
{
  utils::bounds(FLERR, word, 1, ntypes, lo, hi, lmp->error);
}

void LammpsHost::request_half_list(LAMMPS *lmp, Pair *pair)
{
  lmp->neighbor->add_request(pair);
}

bool LammpsHost::logical(LAMMPS *lmp, const std::string &command, const std::string &keyword,
                         int narg, char **arg, int index)
{
  if (index >= narg)
    fail(lmp, FLERR,
         epd_host::text("Illegal ", command, " command: ", keyword, " expects yes or no"));
  return utils::logical(FLERR, arg[index], false, lmp) == 1;
}

// LAMMPS sends ghost atoms the whole ghost cut-off.
void LammpsHost::cover_ghosts(LAMMPS *, double) {}

std::vector<Fix *> LammpsHost::fixes_of_style(LAMMPS *lmp, const char *style)
{
  return lmp->modify->get_fix_by_style(std::string("^") + style);
}

double EPD::parse_number(LAMMPS *lmp, const std::string &style, const std::string &keyword,
                         int narg, char **arg, int index)
{
  return epd_host::parse_number<LammpsHost>(lmp, style, keyword, narg, arg, index);
}

double EPD::parse_positive(LAMMPS *lmp, const std::string &command, const std::string &style,
                           const std::string &keyword, int narg, char **arg, int index,
                           bool allow_zero)
{
  return epd_host::parse_positive<LammpsHost>(lmp, command, style, keyword, narg, arg, index,
                                              allow_zero);
}

epd::ResistanceModel EPD::parse_resistance_model(LAMMPS *lmp, const std::string &command,
                                                 const std::string &style,
                                                 const std::string &keyword, int narg, char **arg,
                                                 int index)
{
  return epd_host::parse_resistance_model<LammpsHost>(lmp, command, style, keyword, narg, arg,
                                                      index);
}

void EPD::require_si_and_spheres(LAMMPS *lmp, const std::string &style)
{
  epd_host::require_si_and_spheres<LammpsHost>(lmp, style);
}

std::vector<double> EPD::max_radius_per_type(LAMMPS *lmp)
{
  return epd_host::max_radius_per_type(lmp);
}

std::string EPD::particle_error(const std::string &style, tagint tag, double radius, double mass,
                                epd::ParticleDefect defect)
{
  return epd_host::particle_error(style, tag, radius, mass, defect);
}

bool EPD::lowest_flagged_atom(LAMMPS *lmp, tagint mine, const double data[2], tagint &tag,
                              double all[2])
{
  double local = mine > 0 ? (double) mine : HUGE_VAL, first = HUGE_VAL;
  MPI_Allreduce(&local, &first, 1, MPI_DOUBLE, MPI_MIN, lmp->world);
  if (first == HUGE_VAL) return false;
  // Its owner sends its data; the others add zeros.
  const double send[2] = {local == first ? data[0] : 0.0, local == first ? data[1] : 0.0};
  MPI_Allreduce(send, all, 2, MPI_DOUBLE, MPI_SUM, lmp->world);
  tag = (tagint) first;
  return true;
}

void EPD::stop_at_lowest(LAMMPS *lmp, tagint mine, const std::string &message)
{
  epd_host::stop_at_lowest<LammpsHost>(lmp, mine, message);
}

void EPD::require_extended_particles(LAMMPS *lmp, const std::string &style,
                                     const std::function<bool(int)> &select)
{
  epd_host::require_extended_particles<LammpsHost>(lmp, style, select);
}

void EPD::max_radius_and_mass(LAMMPS *lmp, const std::function<bool(int)> &select, double &rmax,
                              double &mmax)
{
  epd_host::max_radius_and_mass(lmp, select, rmax, mmax);
}

void EPD::require_within_limit(LAMMPS *lmp, const std::string &style, const std::string &what,
                               double bound, double limit, const std::string &unit,
                               const std::string &cause)
{
  epd_host::require_within_limit<LammpsHost>(lmp, style, what, bound, limit, unit, cause);
}
