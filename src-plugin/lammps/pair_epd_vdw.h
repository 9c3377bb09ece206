/* pair_style epd/vdw: sphere-sphere van der Waals attraction (Hamaker; Eq 16, 20). */

#ifdef PAIR_CLASS
// clang-format off
PairStyle(epd/vdw,PairEPDVdW);
// clang-format on
#else

#ifndef LMP_PAIR_EPD_VDW_H
#define LMP_PAIR_EPD_VDW_H

#include "epd_physics.h"
#include "pair_epd_gap_base.h"

namespace LAMMPS_NS {

class PairEPDVdW : public PairEPDGapBase {
 public:
  PairEPDVdW(class LAMMPS *);
  ~PairEPDVdW() override;

  void compute(int, int) override;
  void settings(int, char **) override;
  void coeff(int, char **) override;
  double init_one(int, int) override;
  double single(int, int, int, int, double, double, double, double &) override;
  void *extract(const char *, int &) override;

  // For fix epd/integrate, which re-evaluates the attraction at the midpoint of its steps.
  epd::PairVanDerWaals evaluator(int itype, int jtype) const
  {
    return {hamaker[itype][jtype], cutoff_factor, gap_floor};
  }

 protected:
  double **hamaker;
  void allocate() override;
  void write_pair_restart(FILE *, int, int) override;
  void read_pair_restart(FILE *, int, int) override;
};

}    // namespace LAMMPS_NS

#endif
#endif
