/* pair_style epd/yukawa: screened double-layer repulsion between spheres (Eqs 11-12, Yukawa),
   with the effective charges of fix epd/field (Eq 6/7) and the cut-off of Eq 20.
   The style is src-plugin/shared/epd_pair_styles.h (YukawaPair), shared with LIGGGHTS. */

#ifdef PAIR_CLASS
// clang-format off
PairStyle(epd/yukawa,PairEPDYukawa);
// clang-format on
#else

#ifndef LMP_PAIR_EPD_YUKAWA_H
#define LMP_PAIR_EPD_YUKAWA_H

#include "epd_pair_styles.h"
#include "fix_epd_field.h"
#include "pair_epd_gap_base.h"

namespace LAMMPS_NS {

class PairEPDYukawa : public epd_host::YukawaPair<PairEPDGapBase, FixEPDField> {
 public:
  explicit PairEPDYukawa(class LAMMPS *lmp) : YukawaPair(lmp) {}
};

}    // namespace LAMMPS_NS

#endif
#endif
