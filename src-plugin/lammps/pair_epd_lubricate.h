/* pair_style epd/lubricate: normal squeeze-film lubrication between spheres (Eq 17, 18, 20). */

#ifdef PAIR_CLASS
// clang-format off
PairStyle(epd/lubricate,PairEPDLubricate);
// clang-format on
#else

#ifndef LMP_PAIR_EPD_LUBRICATE_H
#define LMP_PAIR_EPD_LUBRICATE_H

#include "epd_physics.h"
#include "pair_epd_gap_base.h"

#include <vector>

namespace LAMMPS_NS {

class PairEPDLubricate : public PairEPDGapBase {
 public:
  PairEPDLubricate(class LAMMPS *);

  void compute(int, int) override;
  void settings(int, char **) override;
  void coeff(int, char **) override;
  void init_style() override;
  double init_one(int, int) override;
  double single(int, int, int, int, double, double, double, double &) override;

  // For fix epd/integrate, which integrates the lubrication resistance implicitly.
  epd::PairLubrication lubrication() const { return {viscosity, cutoff_factor, gap_floor, model}; }

 protected:
  double viscosity;
  epd::ResistanceModel model;    // keyword resistance: paper (Eq 17) or accurate
  bool resistance_elsewhere;     // fix epd/integrate applies the force instead
  void write_style_settings(FILE *) override;
  void read_style_settings(FILE *) override;
};

}    // namespace LAMMPS_NS

#endif
#endif
