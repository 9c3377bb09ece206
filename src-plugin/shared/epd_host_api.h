/* The host API that the shared adapter templates (epd_host_checks.h, epd_gap_pair.h,
   epd_pair_styles.h, epd_integrate_fix.h) call: declared once here, defined by each host in its
   own program (src-plugin/lammps/epd_lammps_common.cpp for the LAMMPS plugin, src-plugin/liggghts/
   epd_liggghts_common.cpp for build/liggghts-epd). Both hosts name their classes
   LAMMPS_NS::LAMMPS, Pair and Fix. */

#ifndef EPD_HOST_API_H
#define EPD_HOST_API_H

#include <string>
#include <vector>

namespace LAMMPS_NS {
class LAMMPS;
class Fix;
class Pair;
}    // namespace LAMMPS_NS

namespace epd_host {

struct Api {
  using LMP = LAMMPS_NS::LAMMPS;
  // The command that makes ghost atoms carry velocities (for the error of epd/lubricate).
  static const char *const comm_velocity_command;
  // error->all on every rank.
  [[noreturn]] static void fail(LMP *lmp, const char *file, int line, const std::string &message);
  // Whether the whole word is a number, and its value.
  static bool is_number(const char *word);
  static double numeric(LMP *lmp, const char *word);
  // A type range I, I*J, * ... within 1..ntypes.
  static void bounds(LMP *lmp, const char *word, int ntypes, int &lo, int &hi);
  // An ordinary half neighbour list for the pair style.
  static void request_half_list(LMP *lmp, LAMMPS_NS::Pair *pair);
  // Makes ghost atoms reach neighbour_cut + skin beyond each sub-domain.
  static void cover_ghosts(LMP *lmp, double neighbour_cut);
  // The fixes whose style starts with `style`.
  static std::vector<LAMMPS_NS::Fix *> fixes_of_style(LMP *lmp, const char *style);
  static int count_fixes(LMP *lmp, const char *style)
  {
    return (int) fixes_of_style(lmp, style).size();
  }
  // The pair style (or hybrid sub-style) whose name starts with `style`, or null.
  static LAMMPS_NS::Pair *pair_of_style(LMP *lmp, const char *style);
  // A full neighbour list of pairs within the pair cut-offs plus skin for the fix.
  static void request_full_list(LMP *lmp, LAMMPS_NS::Fix *fix);
  // The fix's ghost communication of `width` doubles per atom, owners to ghosts.
  static void forward_comm(LMP *lmp, LAMMPS_NS::Fix *fix, int width);
  // A new time step for the rest of the run, as fix dt/reset changes it.
  static void change_dt(LMP *lmp, double dt);
  // The current step, already begun, is dt long and ends at time t_end (a step retaken shorter).
  static void retake_dt(LMP *lmp, double t_end, double dt);
};

}    // namespace epd_host

#endif
