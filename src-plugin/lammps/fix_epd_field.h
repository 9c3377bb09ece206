/* fix epd/field: electrophoretic field force with the effective charge of Eq 6/7, Stokes drag
   (Eq 5), gravity + buoyancy (Eq 13), added mass, and electrode-wall lubrication (Eq 19, 21). */

#ifdef FIX_CLASS
// clang-format off
FixStyle(epd/field,FixEPDField);
// clang-format on
#else

#ifndef LMP_FIX_EPD_FIELD_H
#define LMP_FIX_EPD_FIELD_H

#include "epd_host_loops.h"
#include "epd_physics.h"
#include "fix.h"

#include <vector>

namespace LAMMPS_NS {

class FixEPDField : public Fix {
 public:
  FixEPDField(class LAMMPS *, int, char **);

  int setmask() override;
  void init() override;
  void setup(int) override;
  void post_force(int) override;
  double compute_vector(int) override;

  // One electrode plane: dimension, side (+1 for a lo face, -1 for hi) and coordinate.
  using Wall = epd::Electrode;

  // For fix epd/integrate, which treats drag, wall lubrication and added mass itself.
  const epd::FieldParameters &field_parameters() const { return params; }
  const epd::WallLubrication &wall_lubrication() const { return wall_lub; }
  const std::vector<Wall> &wall_list() const { return walls; }
  bool wall_lubrication_enabled() const { return wall_lubrication_on; }

 protected:
  epd::FieldParameters params;
  epd::WallLubrication wall_lub;
  std::vector<Wall> walls;

  enum { NSUM = epd::kFieldSums };
  double sums_local[NSUM], sums[NSUM];
  bool sums_current;
  // With fix epd/integrate the resistances and the inertia are integrated there: this fix then
  // adds only the field and gravity forces (and reports drag and wall forces of the current v).
  bool resistances_elsewhere;
  bool wall_lubrication_on;    // `wall_lubrication no` keeps the electrode, drops Eq 19

  void check_particles_and_bounds();
};

}    // namespace LAMMPS_NS

#endif
#endif
