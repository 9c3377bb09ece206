/* pair_style epd/lubricate: normal squeeze-film lubrication between spheres (Eq 17, 18, 20).
   The style is src-plugin/shared/epd_pair_styles.h (LubricatePair), shared with LIGGGHTS. */

#ifdef PAIR_CLASS
// clang-format off
PairStyle(epd/lubricate,PairEPDLubricate);
// clang-format on
#else

#ifndef LMP_PAIR_EPD_LUBRICATE_H
#define LMP_PAIR_EPD_LUBRICATE_H

#include "epd_pair_styles.h"
#include "pair_epd_gap_base.h"

namespace LAMMPS_NS {

class PairEPDLubricate : public epd_host::LubricatePair<PairEPDGapBase> {
 public:
  explicit PairEPDLubricate(class LAMMPS *lmp) : LubricatePair(lmp) {}
};

}    // namespace LAMMPS_NS

#endif
#endif
