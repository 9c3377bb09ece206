/* LIGGGHTS 3.8 adapter base of the EPD pair styles: the shared gap-pair template
   (src-plugin/shared/epd_gap_pair.h, the same code as on LAMMPS) on LIGGGHTS's Pair, plus what
   differs in signature: the restart overrides (LIGGGHTS passes the file's version). */

#ifndef LIG_PAIR_EPD_GAP_LIGGGHTS_H
#define LIG_PAIR_EPD_GAP_LIGGGHTS_H

#include "epd_gap_pair.h"
#include "epd_liggghts_common.h"

#include "atom.h"
#include "comm.h"
#include "fix.h"
#include "force.h"
#include "memory.h"
#include "neigh_list.h"
#include "pair.h"
#include "update.h"

namespace LAMMPS_NS {
namespace LigEPD {

  class PairGapBase : public epd_host::GapPair<Pair, LiggghtsHost> {
   public:
    PairGapBase(class LAMMPS *lmp, const char *style_name) : GapPair(lmp, style_name) {}

    void write_restart(FILE *fp) override { write_restart_all(fp); }
    void read_restart(FILE *fp, const int, const int) override { read_restart_all(fp); }
    void write_restart_settings(FILE *fp) override { write_restart_settings_all(fp); }
    void read_restart_settings(FILE *fp, const int, const int) override
    {
      read_restart_settings_all(fp);
    }
  };

}    // namespace LigEPD
}    // namespace LAMMPS_NS

#endif
