/* LIGGGHTS 3.8 adapter of fix epd/field: field force with the effective charge (Eq 6/7), Stokes
   drag (Eq 5), gravity + buoyancy (Eq 13), added mass and electrode-wall lubrication (Eq 19,
   21). The keywords are those of the LAMMPS fix; the per-atom terms are the core's
   (epd::apply_field_terms). */

#ifndef LIG_FIX_EPD_FIELD_LIGGGHTS_H
#define LIG_FIX_EPD_FIELD_LIGGGHTS_H

#include "epd_host_loops.h"
#include "epd_physics.h"

#include "fix.h"

#include <vector>

namespace LAMMPS_NS {
namespace LigEPD {

  class FixField : public Fix {
   public:
    FixField(class LAMMPS *, int, char **);

    int setmask() override;
    void init() override;
    void setup(int) override;
    void post_force(int) override;
    double compute_vector(int) override;

    // For pair epd/yukawa (and fix epd/integrate, once it has a LIGGGHTS adapter).
    const epd::FieldParameters &field_parameters() const { return params; }
    const epd::WallLubrication &wall_lubrication() const { return wall_lub; }
    const std::vector<epd::Electrode> &wall_list() const { return walls; }
    bool wall_lubrication_enabled() const { return wall_lubrication_on; }

   protected:
    epd::FieldParameters params;
    epd::WallLubrication wall_lub;
    std::vector<epd::Electrode> walls;
    bool wall_lubrication_on;
    bool resistances_elsewhere;    // fix epd/integrate integrates drag, wall lubrication, inertia

    double sums_local[epd::kFieldSums], sums[epd::kFieldSums];
    bool sums_current;
    void check_particles_and_bounds();
  };

}    // namespace LigEPD
}    // namespace LAMMPS_NS

#endif
