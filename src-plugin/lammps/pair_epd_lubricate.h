/* pair_style epd/lubricate: normal squeeze-film lubrication between spheres (Eq 17, 18, 20). */

#ifdef PAIR_CLASS
// clang-format off
PairStyle(epd/lubricate,PairEPDLubricate);
// clang-format on
#else

#ifndef LMP_PAIR_EPD_LUBRICATE_H
#define LMP_PAIR_EPD_LUBRICATE_H

#include "pair_epd_gap_base.h"

namespace LAMMPS_NS {

class PairEPDLubricate : public PairEPDGapBase {
 public:
  PairEPDLubricate(class LAMMPS *);

  void compute(int, int) override;
  void settings(int, char **) override;
  void coeff(int, char **) override;
  void init_style() override;
  double single(int, int, int, int, double, double, double, double &) override;

 protected:
  double viscosity;
  void write_style_settings(FILE *) override;
  void read_style_settings(FILE *) override;
};

}    // namespace LAMMPS_NS

#endif
#endif
