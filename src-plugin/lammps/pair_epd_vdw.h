/* pair_style epd/vdw: sphere-sphere van der Waals attraction (Hamaker; Eq 16, 20).
   The style is src-plugin/shared/epd_pair_styles.h (VdWPair), shared with LIGGGHTS. */

#ifdef PAIR_CLASS
// clang-format off
PairStyle(epd/vdw,PairEPDVdW);
// clang-format on
#else

#ifndef LMP_PAIR_EPD_VDW_H
#define LMP_PAIR_EPD_VDW_H

#include "epd_pair_styles.h"
#include "pair_epd_gap_base.h"

namespace LAMMPS_NS {

class PairEPDVdW : public epd_host::VdWPair<PairEPDGapBase> {
 public:
  explicit PairEPDVdW(class LAMMPS *lmp) : VdWPair(lmp) {}
};

}    // namespace LAMMPS_NS

#endif
#endif
