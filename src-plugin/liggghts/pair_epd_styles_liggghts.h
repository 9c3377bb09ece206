/* LIGGGHTS 3.8 pair styles epd/lubricate, epd/vdw and epd/yukawa: the shared style templates
   (src-plugin/shared/epd_pair_styles.h, the same code as on LAMMPS) on the LIGGGHTS base. */

#ifndef LIG_PAIR_EPD_STYLES_LIGGGHTS_H
#define LIG_PAIR_EPD_STYLES_LIGGGHTS_H

#include "epd_pair_styles.h"
#include "fix_epd_field_liggghts.h"
#include "pair_epd_gap_liggghts.h"

namespace LAMMPS_NS {
namespace LigEPD {

  class PairLubricate : public epd_host::LubricatePair<PairGapBase> {
   public:
    explicit PairLubricate(class LAMMPS *lmp) : LubricatePair(lmp) {}
  };

  class PairVdW : public epd_host::VdWPair<PairGapBase> {
   public:
    explicit PairVdW(class LAMMPS *lmp) : VdWPair(lmp) {}
  };

  class PairYukawa : public epd_host::YukawaPair<PairGapBase, FixField> {
   public:
    explicit PairYukawa(class LAMMPS *lmp) : YukawaPair(lmp) {}
  };

}    // namespace LigEPD
}    // namespace LAMMPS_NS

#endif
