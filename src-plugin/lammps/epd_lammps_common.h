/* Helpers shared by the LAMMPS adapters of the EPD styles: argument parsing with style-named
   errors, the host checks every style needs, and per-type maximum radii for cut-offs. */

#ifndef LMP_EPD_LAMMPS_COMMON_H
#define LMP_EPD_LAMMPS_COMMON_H

#include "epd_checks.h"
#include "epd_host_api.h"
#include "epd_resistance.h"
#include "pointers.h"

#include <functional>
#include <string>
#include <vector>

namespace LAMMPS_NS {
namespace EPD {

  // The LAMMPS definition of the host API of the adapter templates shared with the LIGGGHTS
  // host (src-plugin/shared/).
  using LammpsHost = epd_host::Api;

  // A number given after `keyword`; a missing or non-numeric value is a LAMMPS error naming both.
  double parse_number(LAMMPS *lmp, const std::string &style, const std::string &keyword, int narg,
                      char **arg, int index);

  // A number after `keyword` that must be > 0 (or >= 0 with allow_zero); errors name `style`
  // ("Fix epd/field", "Pair style epd/vdw") and the keyword.
  double parse_positive(LAMMPS *lmp, const std::string &command, const std::string &style,
                        const std::string &keyword, int narg, char **arg, int index,
                        bool allow_zero = false);

  // The law after `keyword`: paper or accurate (epd_resistance.h); anything else is an error
  // naming `style` and the keyword.
  epd::ResistanceModel parse_resistance_model(LAMMPS *lmp, const std::string &command,
                                              const std::string &style, const std::string &keyword,
                                              int narg, char **arg, int index);

  // Errors unless the run uses units si and atoms carry radius and per-atom mass.
  void require_si_and_spheres(LAMMPS *lmp, const std::string &style);

  // Largest radius of each atom type over all ranks (index 1..ntypes; 0 where a type has no atoms).
  std::vector<double> max_radius_per_type(LAMMPS *lmp);

  // The message naming an atom that the model cannot take (see epd::particle_defect).
  std::string particle_error(const std::string &style, tagint tag, double radius, double mass,
                             epd::ParticleDefect defect);

  // Collective (every rank calls it, every step it checks): if any rank found a problem (mine:
  // the ID of its atom, 0 if none), all stop with the message of the atom of lowest ID. A
  // per-step error->one on a rank other than 0 can lose its message under mpiexec.
  void stop_at_lowest(LAMMPS *lmp, tagint mine, const std::string &message);

  // Errors on all ranks, naming the atom of lowest ID, unless every local atom i with select(i)
  // has a radius and mass the model can take.
  void require_extended_particles(LAMMPS *lmp, const std::string &style,
                                  const std::function<bool(int)> &select);

  // Largest radius and per-atom mass over the local atoms with select(i), on all ranks.
  void max_radius_and_mass(LAMMPS *lmp, const std::function<bool(int)> &select, double &rmax,
                           double &mmax);

  // Errors unless |bound| <= limit (NaN included), stating the limit: "{style}: {what} reaches
  // {bound} {unit} ({cause}), above the limit {limit} {unit}".
  void require_within_limit(LAMMPS *lmp, const std::string &style, const std::string &what,
                            double bound, double limit, const std::string &unit,
                            const std::string &cause);

}    // namespace EPD
}    // namespace LAMMPS_NS

#endif
