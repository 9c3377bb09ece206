/* Helpers shared by the LIGGGHTS 3.8 adapters of the EPD styles: argument parsing with
   style-named errors (LIGGGHTS has no fmt: messages are built with text()), the host checks
   every style needs, and per-type maximum radii for cut-offs. The physics and the loops are the
   core's (src-plugin/core/); only LIGGGHTS API calls are here. */

#ifndef LIG_EPD_LIGGGHTS_COMMON_H
#define LIG_EPD_LIGGGHTS_COMMON_H

#include "epd_checks.h"
#include "pointers.h"

#include <functional>
#include <sstream>
#include <string>
#include <vector>

namespace LAMMPS_NS {
namespace LigEPD {

  // The words of a message joined (numbers as %g would print them).
  template <class... Parts> std::string text(const Parts &...parts)
  {
    std::ostringstream out;
    (out << ... << parts);
    return out.str();
  }

  // error->all on every rank with a message built by text().
  [[noreturn]] void fail(LAMMPS *lmp, const char *file, int line, const std::string &message);

  // A number given after `keyword` in `command`; missing or non-numeric: an error naming both.
  double number(LAMMPS *lmp, const std::string &command, const std::string &keyword, int narg,
                char **arg, int index);

  // A number after `keyword` that must be > 0 (>= 0 with allow_zero); errors name `style`.
  double positive(LAMMPS *lmp, const std::string &command, const std::string &style,
                  const std::string &keyword, int narg, char **arg, int index,
                  bool allow_zero = false);

  // yes/no after `keyword`.
  bool yes_no(LAMMPS *lmp, const std::string &command, const std::string &keyword, int narg,
              char **arg, int index);

  // Errors unless the run uses units si and atoms carry radius and per-atom mass.
  void require_si_and_spheres(LAMMPS *lmp, const std::string &style);

  // Largest radius of each atom type over all ranks (index 1..ntypes; 0 where a type has no atoms).
  std::vector<double> max_radius_per_type(LAMMPS *lmp);

  // Largest radius and per-atom mass over the local atoms with select(i), on all ranks.
  void max_radius_and_mass(LAMMPS *lmp, const std::function<bool(int)> &select, double &rmax,
                           double &mmax);

  // The message naming an atom that the model cannot take (see epd::particle_defect).
  std::string particle_error(const std::string &style, int tag, double radius, double mass,
                             epd::ParticleDefect defect);

  // Errors on all ranks, naming the atom of lowest ID, unless every local atom i with select(i)
  // has a radius and mass the model can take.
  void require_extended_particles(LAMMPS *lmp, const std::string &style,
                                  const std::function<bool(int)> &select);

  // Collective: if any rank found a problem (mine: its atom ID, 0 if none), all stop with the
  // message of the atom of lowest ID.
  void stop_at_lowest(LAMMPS *lmp, int mine, const std::string &message);

  // Errors unless |bound| <= limit (NaN included), stating the limit.
  void require_within_limit(LAMMPS *lmp, const std::string &style, const std::string &what,
                            double bound, double limit, const std::string &unit,
                            const std::string &cause);

  // LIGGGHTS sends ghost atoms only half the ghost cut-off (plus their radius) beyond a
  // sub-domain when atoms have radii (Comm::use_gran_opt, made for contacts): forces beyond
  // contact would miss partners across ranks. Raises comm's user ghost cut-off so that the half
  // covers neighbour_cut + skin.
  void cover_ghosts_for(LAMMPS *lmp, double neighbour_cut);

}    // namespace LigEPD
}    // namespace LAMMPS_NS

#endif
