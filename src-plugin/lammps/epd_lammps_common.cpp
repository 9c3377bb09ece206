#include "epd_lammps_common.h"

#include "epd_host_checks.h"

#include "atom.h"
#include "comm.h"
#include "error.h"
#include "fix.h"
#include "force.h"
#include "modify.h"
#include "neighbor.h"
#include "output.h"
#include "pair.h"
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

// LAMMPS sends ghost atoms the whole ghost cut-off.
void LammpsHost::cover_ghosts(LAMMPS *, double) {}

std::vector<Fix *> LammpsHost::fixes_of_style(LAMMPS *lmp, const char *style)
{
  return lmp->modify->get_fix_by_style(std::string("^") + style);
}

Pair *LammpsHost::pair_of_style(LAMMPS *lmp, const char *style)
{
  return lmp->force->pair_match(std::string("^") + style, 0);
}

void LammpsHost::request_full_list(LAMMPS *lmp, Fix *fix)
{
  lmp->neighbor->add_request(fix, NeighConst::REQ_FULL);
}

void LammpsHost::forward_comm(LAMMPS *lmp, Fix *fix, int width)
{
  lmp->comm->forward_comm(fix, width);
}

// As fix dt/reset.
void LammpsHost::change_dt(LAMMPS *lmp, double dt)
{
  lmp->update->update_time();    // the clock up to now with the old step
  retake_dt(lmp, lmp->update->atime, dt);
}

void LammpsHost::retake_dt(LAMMPS *lmp, double t_end, double dt)
{
  lmp->update->atime = t_end;
  lmp->update->atimestep = lmp->update->ntimestep;
  lmp->update->dt = dt;
  lmp->update->dt_default = 0;
  if (lmp->force->pair) lmp->force->pair->reset_dt();
  for (auto &ifix : lmp->modify->get_fix_list()) ifix->reset_dt();
  lmp->output->reset_dt();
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
