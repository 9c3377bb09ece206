/* pair_style epd/yukawa: screened double-layer repulsion between spheres (Eqs 11-12, Yukawa),
   with the effective charges of fix epd/field (Eq 6/7) and the cut-off of Eq 20. */

#ifdef PAIR_CLASS
// clang-format off
PairStyle(epd/yukawa,PairEPDYukawa);
// clang-format on
#else

#ifndef LMP_PAIR_EPD_YUKAWA_H
#define LMP_PAIR_EPD_YUKAWA_H

#include "epd_physics.h"
#include "pair_epd_gap_base.h"

namespace LAMMPS_NS {

class PairEPDYukawa : public PairEPDGapBase {
 public:
  PairEPDYukawa(class LAMMPS *);

  void compute(int, int) override;
  void settings(int, char **) override;
  void coeff(int, char **) override;
  void init_style() override;
  double init_one(int, int) override;
  double single(int, int, int, int, double, double, double, double &) override;

  // zeta, permittivity and kappa of fix epd/field (read by init_style()), for fix epd/integrate.
  epd::PairDoubleLayer evaluator(int /*itype*/, int /*jtype*/) const { return law; }

 protected:
  epd::PairDoubleLayer law;
};

}    // namespace LAMMPS_NS

#endif
#endif
