#include "epd_liggghts_common.h"

#include "atom.h"
#include "comm.h"
#include "error.h"
#include "force.h"
#include "neighbor.h"
#include "update.h"

#include <algorithm>
#include <cmath>
#include <cstdlib>
#include <cstring>
#include <mpi.h>

using namespace LAMMPS_NS;

void LigEPD::fail(LAMMPS *lmp, const char *file, int line, const std::string &message)
{
  lmp->error->all(file, line, message.c_str());
  std::abort();    // not reached: Error::all ends the run
}

// Whether the whole word is a number (Force::numeric's own error names neither style nor keyword).
static bool is_number(const char *word)
{
  char *end = nullptr;
  std::strtod(word, &end);
  return end != word && *end == '\0';
}

double LigEPD::number(LAMMPS *lmp, const std::string &command, const std::string &keyword, int narg,
                      char **arg, int index)
{
  if (index >= narg)
    fail(lmp, FLERR, text("Illegal ", command, " command: missing value for ", keyword));
  if (!is_number(arg[index]))
    fail(lmp, FLERR,
         text("Illegal ", command, " command: ", keyword, " expects a number, got '", arg[index],
              "'"));
  return lmp->force->numeric(FLERR, arg[index]);
}

double LigEPD::positive(LAMMPS *lmp, const std::string &command, const std::string &style,
                        const std::string &keyword, int narg, char **arg, int index,
                        bool allow_zero)
{
  const double value = number(lmp, command, keyword, narg, arg, index);
  if (!(value > 0.0 || (allow_zero && value == 0.0)))
    fail(lmp, FLERR,
         text(style, " ", keyword, " must be ", allow_zero ? ">=" : ">", " 0, got ", arg[index]));
  return value;
}

bool LigEPD::yes_no(LAMMPS *lmp, const std::string &command, const std::string &keyword, int narg,
                    char **arg, int index)
{
  // The words of LAMMPS's utils::logical
  static const char *const yes[] = {"yes", "on", "true", "1"}, *const no[] = {"no", "off", "false",
                                                                              "0"};
  for (int k = 0; k < 4 && index < narg; k++) {
    if (strcmp(arg[index], yes[k]) == 0) return true;
    if (strcmp(arg[index], no[k]) == 0) return false;
  }
  fail(lmp, FLERR, text("Illegal ", command, " command: ", keyword, " expects yes or no"));
}

void LigEPD::require_si_and_spheres(LAMMPS *lmp, const std::string &style)
{
  if (strcmp(lmp->update->unit_style, "si") != 0)
    fail(lmp, FLERR, text(style, " requires units si, not units ", lmp->update->unit_style));
  if (!lmp->atom->radius_flag || !lmp->atom->rmass_flag)
    fail(lmp, FLERR, text(style, " requires atom attributes radius and rmass (atom_style sphere)"));
}

std::vector<double> LigEPD::max_radius_per_type(LAMMPS *lmp)
{
  Atom *atom = lmp->atom;
  std::vector<double> local(atom->ntypes + 1, 0.0), global(atom->ntypes + 1, 0.0);
  for (int i = 0; i < atom->nlocal; i++)
    local[atom->type[i]] = std::max(local[atom->type[i]], atom->radius[i]);
  MPI_Allreduce(local.data(), global.data(), atom->ntypes + 1, MPI_DOUBLE, MPI_MAX, lmp->world);
  return global;
}

void LigEPD::max_radius_and_mass(LAMMPS *lmp, const std::function<bool(int)> &select, double &rmax,
                                 double &mmax)
{
  Atom *atom = lmp->atom;
  double local[2] = {0.0, 0.0}, global[2];
  for (int i = 0; i < atom->nlocal; i++) {
    if (!select(i)) continue;
    local[0] = std::max(local[0], atom->radius[i]);
    local[1] = std::max(local[1], atom->rmass[i]);
  }
  MPI_Allreduce(local, global, 2, MPI_DOUBLE, MPI_MAX, lmp->world);
  rmax = global[0];
  mmax = global[1];
}

std::string LigEPD::particle_error(const std::string &style, int tag, double radius, double mass,
                                   epd::ParticleDefect defect)
{
  switch (defect) {
    case epd::ParticleDefect::RadiusNotPositive:
      return text(style, ": atom ", tag, " has radius ", radius,
                  " <= 0: a point particle, but the EPD model needs extended particles (set its "
                  "diameter > 0)");
    case epd::ParticleDefect::RadiusNotFinite:
      return text(style, ": atom ", tag, " has radius ", radius, ", not a finite number");
    case epd::ParticleDefect::MassNotPositiveFinite:
      return text(style, ": atom ", tag, " has mass ", mass, ", not a finite number > 0");
    default:
      return text(style, ": atom ", tag, " is valid");
  }
}

void LigEPD::require_extended_particles(LAMMPS *lmp, const std::string &style,
                                        const std::function<bool(int)> &select)
{
  Atom *atom = lmp->atom;
  int mine = 0;
  std::string message;
  for (int i = 0; i < atom->nlocal; i++) {
    const epd::ParticleDefect defect = epd::particle_defect(atom->radius[i], atom->rmass[i]);
    if (!select(i) || defect == epd::ParticleDefect::None) continue;
    if (mine == 0 || atom->tag[i] < mine) {
      mine = atom->tag[i];
      message = particle_error(style, mine, atom->radius[i], atom->rmass[i], defect);
    }
  }
  stop_at_lowest(lmp, mine, message);
}

void LigEPD::stop_at_lowest(LAMMPS *lmp, int mine, const std::string &message)
{
  int local = mine > 0 ? mine : INT32_MAX, first = INT32_MAX;
  MPI_Allreduce(&local, &first, 1, MPI_INT, MPI_MIN, lmp->world);
  if (first == INT32_MAX) return;
  int owner = (local == first) ? lmp->comm->me : lmp->comm->nprocs, root = 0;
  MPI_Allreduce(&owner, &root, 1, MPI_INT, MPI_MIN, lmp->world);
  int length = (lmp->comm->me == root) ? (int) message.size() : 0;
  MPI_Bcast(&length, 1, MPI_INT, root, lmp->world);
  std::string all(length, ' ');
  if (lmp->comm->me == root) all = message;
  MPI_Bcast(&all[0], length, MPI_CHAR, root, lmp->world);
  fail(lmp, FLERR, all);
}

void LigEPD::require_within_limit(LAMMPS *lmp, const std::string &style, const std::string &what,
                                  double bound, double limit, const std::string &unit,
                                  const std::string &cause)
{
  if (epd::within_limit(bound, limit)) return;
  fail(lmp, FLERR,
       text(style, ": ", what, " reaches ", bound, " ", unit, " (", cause, "), above the limit ",
            limit, " ", unit));
}

void LigEPD::cover_ghosts_for(LAMMPS *lmp, double neighbour_cut)
{
  const double needed = 2.0 * (neighbour_cut + lmp->neighbor->skin);
  lmp->comm->cutghostuser = std::max(lmp->comm->cutghostuser, needed);
}
