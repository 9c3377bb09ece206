/* Adapter code shared by the LAMMPS (22Jul2025) and LIGGGHTS (3.8) hosts: messages, argument
   parsing and the start-of-run checks of the EPD styles, as templates over the host's LAMMPS
   class and a small `Host` API struct (fail, is_number, numeric; see epd_lammps_common.h and
   epd_liggghts_common.h). No host header is included here: each host compiles these templates
   against its own headers. */

#ifndef EPD_HOST_CHECKS_H
#define EPD_HOST_CHECKS_H

#include "epd_checks.h"
#include "epd_host_loops.h"
#include "epd_physics.h"
#include "epd_resistance.h"

#include <algorithm>
#include <charconv>
#include <cmath>
#include <cstring>
#include <functional>
#include <mpi.h>
#include <string>
#include <type_traits>
#include <vector>

namespace epd_host {

// The parts of a message joined; floating-point numbers in their shortest round-trip form (as
// fmt's {} on LAMMPS), so that both hosts print the same text.
inline void append(std::string &out, double value)
{
  char buffer[32];
  const auto end = std::to_chars(buffer, buffer + sizeof(buffer), value).ptr;
  out.append(buffer, end);
}
inline void append(std::string &out, const std::string &value)
{
  out += value;
}
inline void append(std::string &out, const char *value)
{
  out += value;
}
inline void append(std::string &out, char value)
{
  out += value;
}
template <class Int, std::enable_if_t<std::is_integral_v<Int>, int> = 0>
inline void append(std::string &out, Int value)
{
  out += std::to_string(value);
}

template <class... Parts> std::string text(const Parts &...parts)
{
  std::string out;
  (append(out, parts), ...);
  return out;
}

// A number given after `keyword` in `command`; missing or non-numeric: an error naming both.
template <class Host, class LMP>
double parse_number(LMP *lmp, const std::string &command, const std::string &keyword, int narg,
                    char **arg, int index)
{
  if (index >= narg)
    Host::fail(lmp, __FILE__, __LINE__,
               text("Illegal ", command, " command: missing value for ", keyword));
  if (!Host::is_number(arg[index]))
    Host::fail(lmp, __FILE__, __LINE__,
               text("Illegal ", command, " command: ", keyword, " expects a number, got '",
                    arg[index], "'"));
  return Host::numeric(lmp, arg[index]);
}

// The law after `keyword`: paper or accurate (epd_resistance.h); anything else is an error
// naming `style` and the keyword.
template <class Host, class LMP>
epd::ResistanceModel parse_resistance_model(LMP *lmp, const std::string &command,
                                            const std::string &style, const std::string &keyword,
                                            int narg, char **arg, int index)
{
  if (index >= narg)
    Host::fail(lmp, __FILE__, __LINE__,
               text("Illegal ", command, " command: ", keyword, " expects paper or accurate"));
  if (std::strcmp(arg[index], "paper") == 0) return epd::ResistanceModel::paper;
  if (std::strcmp(arg[index], "accurate") == 0) return epd::ResistanceModel::accurate;
  Host::fail(lmp, __FILE__, __LINE__,
             text(style, " ", keyword, " must be paper or accurate, got ", arg[index]));
}

// yes/no (also on/off, true/false, 1/0, as LAMMPS's utils::logical) after `keyword`.
template <class Host, class LMP>
bool parse_logical(LMP *lmp, const std::string &command, const std::string &style,
                   const std::string &keyword, int narg, char **arg, int index)
{
  if (index >= narg)
    Host::fail(lmp, __FILE__, __LINE__,
               text("Illegal ", command, " command: ", keyword, " expects yes or no"));
  static const char *const yes[] = {"yes", "on", "true", "1"};
  static const char *const no[] = {"no", "off", "false", "0"};
  for (int k = 0; k < 4; k++) {
    if (std::strcmp(arg[index], yes[k]) == 0) return true;
    if (std::strcmp(arg[index], no[k]) == 0) return false;
  }
  Host::fail(lmp, __FILE__, __LINE__,
             text(style, " ", keyword, " must be yes or no, got ", arg[index]));
}

// A number after `keyword` that must be > 0 (or >= 0 with allow_zero); errors name `style`
// ("Fix epd/field", "Pair style epd/vdw") and the keyword.
template <class Host, class LMP>
double parse_positive(LMP *lmp, const std::string &command, const std::string &style,
                      const std::string &keyword, int narg, char **arg, int index,
                      bool allow_zero = false)
{
  const double value = parse_number<Host>(lmp, command, keyword, narg, arg, index);
  if (!(value > 0.0 || (allow_zero && value == 0.0)))
    Host::fail(
        lmp, __FILE__, __LINE__,
        text(style, " ", keyword, " must be ", allow_zero ? ">=" : ">", " 0, got ", arg[index]));
  return value;
}

// Errors unless the run uses units si and atoms carry radius and per-atom mass.
template <class Host, class LMP> void require_si_and_spheres(LMP *lmp, const std::string &style)
{
  if (std::strcmp(lmp->update->unit_style, "si") != 0)
    Host::fail(lmp, __FILE__, __LINE__,
               text(style, " requires units si, not units ", lmp->update->unit_style));
  if (!lmp->atom->radius_flag || !lmp->atom->rmass_flag)
    Host::fail(lmp, __FILE__, __LINE__,
               text(style, " requires atom attributes radius and rmass (atom_style sphere)"));
}

// Largest radius of each atom type over all ranks (index 1..ntypes; 0 where a type has no atoms).
template <class LMP> std::vector<double> max_radius_per_type(LMP *lmp)
{
  auto *atom = lmp->atom;
  std::vector<double> local(atom->ntypes + 1, 0.0), global(atom->ntypes + 1, 0.0);
  for (int i = 0; i < atom->nlocal; i++)
    local[atom->type[i]] = std::max(local[atom->type[i]], atom->radius[i]);
  MPI_Allreduce(local.data(), global.data(), atom->ntypes + 1, MPI_DOUBLE, MPI_MAX, lmp->world);
  return global;
}

// Largest radius and per-atom mass over the local atoms with select(i), on all ranks.
template <class LMP>
void max_radius_and_mass(LMP *lmp, const std::function<bool(int)> &select, double &rmax,
                         double &mmax)
{
  auto *atom = lmp->atom;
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

// The message naming an atom that the model cannot take (see epd::particle_defect).
inline std::string particle_error(const std::string &style, long long tag, double radius,
                                  double mass, epd::ParticleDefect defect)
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

// Collective (every rank calls it, every step it checks): if any rank found a problem (mine:
// the ID of its atom, 0 if none), all stop with the message of the atom of lowest ID. A
// per-step error on one rank only can lose its message under mpirun.
template <class Host, class LMP>
void stop_at_lowest(LMP *lmp, long long mine, const std::string &message)
{
  double local = mine > 0 ? (double) mine : HUGE_VAL, first = HUGE_VAL;
  MPI_Allreduce(&local, &first, 1, MPI_DOUBLE, MPI_MIN, lmp->world);
  if (first == HUGE_VAL) return;
  int owner = (local == first) ? lmp->comm->me : lmp->comm->nprocs, root = 0;
  MPI_Allreduce(&owner, &root, 1, MPI_INT, MPI_MIN, lmp->world);
  int length = (lmp->comm->me == root) ? (int) message.size() : 0;
  MPI_Bcast(&length, 1, MPI_INT, root, lmp->world);
  std::string all(length, ' ');
  if (lmp->comm->me == root) all = message;
  MPI_Bcast(&all[0], length, MPI_CHAR, root, lmp->world);
  Host::fail(lmp, __FILE__, __LINE__, all);
}

// Errors on all ranks, naming the atom of lowest ID, unless every local atom i with select(i)
// has a radius and mass the model can take.
template <class Host, class LMP>
void require_extended_particles(LMP *lmp, const std::string &style,
                                const std::function<bool(int)> &select)
{
  auto *atom = lmp->atom;
  long long mine = 0;
  std::string message;
  for (int i = 0; i < atom->nlocal; i++) {
    const epd::ParticleDefect defect = epd::particle_defect(atom->radius[i], atom->rmass[i]);
    if (!select(i) || defect == epd::ParticleDefect::None) continue;
    if (mine == 0 || atom->tag[i] < mine) {
      mine = atom->tag[i];
      message = particle_error(style, mine, atom->radius[i], atom->rmass[i], defect);
    }
  }
  stop_at_lowest<Host>(lmp, mine, message);
}

// Errors unless |bound| <= limit (NaN included), stating the limit: "{style}: {what} reaches
// {bound} {unit} ({cause}), above the limit {limit} {unit}".
template <class Host, class LMP>
void require_within_limit(LMP *lmp, const std::string &style, const std::string &what, double bound,
                          double limit, const std::string &unit, const std::string &cause)
{
  if (epd::within_limit(bound, limit)) return;
  Host::fail(lmp, __FILE__, __LINE__,
             text(style, ": ", what, " reaches ", bound, " ", unit, " (", cause,
                  "), above the limit ", limit, " ", unit));
}

// fix epd/field: refuses atoms of the group the model cannot take, and parameters whose forces or
// resistances overflow for the largest particle of the group (see epd_checks.h).
template <class Host, class LMP>
void check_field_particles_and_bounds(LMP *lmp, const std::string &style,
                                      const epd::FieldParameters &params,
                                      const epd::WallLubrication &wall_lub, bool wall_lubricated,
                                      const std::function<bool(int)> &in_group)
{
  require_extended_particles<Host>(lmp, style, in_group);
  double rmax, mmax;
  max_radius_and_mass(lmp, in_group, rmax, mmax);
  const std::string largest = text("largest radius ", rmax, " m");
  require_within_limit<Host>(lmp, style, "the field force q_eff E",
                             epd::field_force_bound(params, rmax), epd::kForceLimit, "N",
                             text("zeta = ", params.zeta, " V, |E| = ",
                                  std::hypot(params.efield[0], params.efield[1], params.efield[2]),
                                  " V/m, permittivity ", params.rel_permittivity, ", ", largest));
  require_within_limit<Host>(lmp, style, "gravity + buoyancy",
                             epd::gravity_force_bound(params, rmax, mmax), epd::kForceLimit, "N",
                             text("largest mass ", mmax, " kg, fluid_density ",
                                  params.fluid_density, " kg/m^3, ", largest));
  require_within_limit<Host>(lmp, style, "the Stokes drag resistance",
                             epd::stokes_resistance(params.viscosity, rmax), epd::kResistanceLimit,
                             "kg/s", text("viscosity ", params.viscosity, " Pa s, ", largest));
  if (wall_lubricated)
    require_within_limit<Host>(lmp, style, "the wall lubrication resistance at wall_hmin",
                               epd::wall_resistance_bound(wall_lub, rmax), epd::kResistanceLimit,
                               "kg/s",
                               text("viscosity ", params.viscosity, " Pa s, wall_hmin ",
                                    wall_lub.gap_floor, " m, ", largest));
}

// fix epd/field: the error message of one atom after epd::apply_field_terms, "" if none.
inline std::string field_atom_error(const std::string &style, long long tag, long long step,
                                    const epd::FieldAtomResult &result, double radius, double mass,
                                    const double *v, const double *f)
{
  if (result.defect != epd::ParticleDefect::None)
    return particle_error(style, tag, radius, mass, result.defect) + text(" at step ", step);
  if (!result.non_finite) return "";
  const double *bad = result.bad_velocity() ? v : f;
  return text(style, ": atom ", tag, " has a non-finite ", result.non_finite, " at step ", step,
              " (", bad[0], " ", bad[1], " ", bad[2], ")");
}

// fix epd/field, every step: the per-atom terms (epd::apply_field_terms) on the local atoms of the
// group, summed into sums (zeroed first); all ranks stop together at the first problem (lowest
// atom ID) with its message.
template <class Host, class LMP>
void apply_field_to_group(LMP *lmp, const epd::FieldTerms &terms, int groupbit,
                          const std::string &style, double sums[epd::kFieldSums])
{
  auto *atom = lmp->atom;
  for (int k = 0; k < epd::kFieldSums; k++) sums[k] = 0.0;
  long long bad_tag = 0;
  std::string bad_message;
  for (int i = 0; i < atom->nlocal; i++) {
    if (!(atom->mask[i] & groupbit)) continue;
    double *v = atom->v[i], *f = atom->f[i];
    const double radius = atom->radius[i], mass = atom->rmass[i];
    const epd::FieldAtomResult result =
        epd::apply_field_terms(terms, atom->x[i], v, f, radius, mass, sums);
    if (result.defect == epd::ParticleDefect::None && !result.non_finite) continue;
    if (bad_tag != 0 && atom->tag[i] >= bad_tag) continue;
    const std::string message =
        field_atom_error(style, atom->tag[i], lmp->update->ntimestep, result, radius, mass, v, f);
    if (message.empty()) continue;
    bad_tag = atom->tag[i];
    bad_message = message;
  }
  stop_at_lowest<Host>(lmp, bad_tag, bad_message);
}

}    // namespace epd_host

#endif
