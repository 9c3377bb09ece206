/* The argument parser of fix epd/field, shared by the LAMMPS and LIGGGHTS hosts: keywords,
   ranges, required keywords and error texts. A template over the host API of epd_host_api.h; no
   host header. */

#ifndef EPD_FIELD_ARGS_H
#define EPD_FIELD_ARGS_H

#include "epd_host_checks.h"
#include "epd_scene.h"

#include <cstring>
#include <string>

namespace epd_host {

inline const char *const kFieldStyle = "Fix epd/field";
inline const char *const kFieldCommand = "fix epd/field";

// fix ID group epd/field keyword value ... (arg[3] on) into `out` (the field's parameters, the
// electrode lubrication and the electrodes); periodic[d]: whether dimension d is periodic (an
// electrode needs a non-periodic one). Errors name the style and the keyword.
template <class Host, class LMP>
void parse_field_args(LMP *lmp, int narg, char **arg, const int *periodic, epd::ElectrodeField &out)
{
  const char *const style = kFieldStyle;
  const std::string cmd = kFieldCommand;
  auto fail = [&](const std::string &message) { Host::fail(lmp, __FILE__, __LINE__, message); };
  epd::FieldParameters &params = out.params;
  epd::WallLubrication &wall_lub = out.wall;
  // Keyword -> (count of numbers, where they go, whether they must be > 0 / >= 0).
  enum Sign { ANY, POSITIVE, NONNEGATIVE };
  struct NumberKey {
    const char *key;
    int count;
    double *target;
    Sign sign;
    bool required, seen;
  };
  NumberKey keys[] = {
      {"efield", 3, params.efield, ANY, true, false},
      {"zeta", 1, &params.zeta, ANY, true, false},
      {"viscosity", 1, &params.viscosity, POSITIVE, true, false},
      {"permittivity", 1, &params.rel_permittivity, POSITIVE, true, false},
      {"kappa", 1, &params.kappa, POSITIVE, false, false},
      {"gravity", 3, params.gravity, ANY, false, false},
      {"fluid_density", 1, &params.fluid_density, NONNEGATIVE, false, false},
      {"wall_cutoff", 1, &wall_lub.cutoff_factor, POSITIVE, false, false},
      {"wall_hmin", 1, &wall_lub.gap_floor, POSITIVE, false, false},
  };
  int iarg = 3;
  while (iarg < narg) {
    const char *key = arg[iarg];
    NumberKey *found = nullptr;
    for (NumberKey &k : keys)
      if (strcmp(key, k.key) == 0) found = &k;
    if (found) {
      for (int d = 0; d < found->count; d++)
        found->target[d] = found->sign == ANY
                               ? parse_number<Host>(lmp, cmd, key, narg, arg, iarg + 1 + d)
                               : parse_positive<Host>(lmp, cmd, style, key, narg, arg, iarg + 1 + d,
                                                      found->sign == NONNEGATIVE);
      found->seen = true;
      iarg += 1 + found->count;
    } else if (strcmp(key, "wall") == 0) {
      if (iarg + 2 >= narg) fail(text("Illegal ", cmd, " command: wall expects FACE COORD"));
      const char *face = arg[iarg + 1];
      const int which = epd::wall_face_index(face);
      if (which < 0)
        fail(text(style, " wall face must be one of xlo xhi ylo yhi zlo zhi, got ", face));
      const epd::Electrode w = epd::electrode_from_face(
          which, parse_number<Host>(lmp, cmd, "wall", narg, arg, iarg + 2));
      for (const epd::Electrode &other : out.walls)
        if (other.dim == w.dim && other.side == w.side)
          fail(text(style, " wall ", face, " is given twice"));
      if (periodic[w.dim])
        fail(text(style, " wall ", face, " requires a non-periodic ", "xyz"[w.dim], " dimension"));
      out.walls.push_back(w);
      iarg += 3;
    } else if (strcmp(key, "wall_lubrication") == 0) {
      out.wall_lubrication_on = parse_logical<Host>(lmp, cmd, style, key, narg, arg, iarg + 1);
      iarg += 2;
    } else if (strcmp(key, "wall_resistance") == 0) {
      wall_lub.model = parse_resistance_model<Host>(lmp, cmd, style, key, narg, arg, iarg + 1);
      iarg += 2;
    } else {
      fail(text("Unknown ", cmd, " keyword: ", key));
    }
  }
  for (const NumberKey &k : keys)
    if (k.required && !k.seen)
      fail(text("Illegal ", cmd, " command: missing required keyword ", k.key));
  wall_lub.viscosity = params.viscosity;
}

}    // namespace epd_host

#endif
