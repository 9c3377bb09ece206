#include "epd_lammps_common.h"

#include "atom.h"
#include "comm.h"
#include "error.h"
#include "update.h"
#include "utils.h"

#include <cmath>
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

epd::ResistanceModel EPD::parse_resistance_model(LAMMPS *lmp, const std::string &command,
                                                 const std::string &style,
                                                 const std::string &keyword, int narg, char **arg,
                                                 int index)
{
  if (index >= narg)
    lmp->error->all(FLERR, "Illegal {} command: {} expects paper or accurate", command, keyword);
  if (strcmp(arg[index], "paper") == 0) return epd::ResistanceModel::paper;
  if (strcmp(arg[index], "accurate") == 0) return epd::ResistanceModel::accurate;
  lmp->error->all(FLERR, "{} {} must be paper or accurate, got {}", style, keyword, arg[index]);
  return epd::ResistanceModel::paper;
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

std::string EPD::particle_error(const std::string &style, tagint tag, double radius, double mass,
                                epd::ParticleDefect defect)
{
  switch (defect) {
    case epd::ParticleDefect::RadiusNotPositive:
      return fmt::format("{}: atom {} has radius {} <= 0: a point particle, but the EPD model "
                         "needs extended particles (set its diameter > 0)",
                         style, tag, radius);
    case epd::ParticleDefect::RadiusNotFinite:
      return fmt::format("{}: atom {} has radius {}, not a finite number", style, tag, radius);
    case epd::ParticleDefect::MassNotPositiveFinite:
      return fmt::format("{}: atom {} has mass {}, not a finite number > 0", style, tag, mass);
    default:
      return fmt::format("{}: atom {} is valid", style, tag);
  }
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
  double local = mine > 0 ? (double) mine : HUGE_VAL, first = HUGE_VAL;
  MPI_Allreduce(&local, &first, 1, MPI_DOUBLE, MPI_MIN, lmp->world);
  if (first == HUGE_VAL) return;
  int owner = (local == first) ? lmp->comm->me : lmp->comm->nprocs, root = 0;
  MPI_Allreduce(&owner, &root, 1, MPI_INT, MPI_MIN, lmp->world);
  int length = (lmp->comm->me == root) ? (int) message.size() : 0;
  MPI_Bcast(&length, 1, MPI_INT, root, lmp->world);
  std::string text(length, ' ');
  if (lmp->comm->me == root) text = message;
  MPI_Bcast(&text[0], length, MPI_CHAR, root, lmp->world);
  lmp->error->all(FLERR, text);
}

void EPD::require_extended_particles(LAMMPS *lmp, const std::string &style,
                                     const std::function<bool(int)> &select)
{
  Atom *atom = lmp->atom;
  tagint mine = 0;
  double data[2] = {0.0, 0.0}, all[2];
  for (int i = 0; i < atom->nlocal; i++) {
    if (!select(i) ||
        epd::particle_defect(atom->radius[i], atom->rmass[i]) == epd::ParticleDefect::None)
      continue;
    if (mine == 0 || atom->tag[i] < mine) {
      mine = atom->tag[i];
      data[0] = atom->radius[i];
      data[1] = atom->rmass[i];
    }
  }
  tagint tag;
  if (!lowest_flagged_atom(lmp, mine, data, tag, all)) return;
  lmp->error->all(FLERR,
                  particle_error(style, tag, all[0], all[1], epd::particle_defect(all[0], all[1])));
}

void EPD::max_radius_and_mass(LAMMPS *lmp, const std::function<bool(int)> &select, double &rmax,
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

void EPD::require_within_limit(LAMMPS *lmp, const std::string &style, const std::string &what,
                               double bound, double limit, const std::string &unit,
                               const std::string &cause)
{
  if (epd::within_limit(bound, limit)) return;
  lmp->error->all(FLERR, "{}: {} reaches {} {} ({}), above the limit {} {}", style, what, bound,
                  unit, cause, limit, unit);
}
