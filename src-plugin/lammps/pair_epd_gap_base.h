/* Common LAMMPS adapter of the EPD pair styles: the shared gap-pair template
   (src-plugin/shared/epd_gap_pair.h: forces across the surface gap h = r - Ri - Rj, acting for
   h <= cutoff * max(Ri, Rj), Eq 20, with a gap floor hmin; the core's pair loop) on LAMMPS's
   Pair, plus what differs in signature from LIGGGHTS: the restart overrides. */

#ifndef LMP_PAIR_EPD_GAP_BASE_H
#define LMP_PAIR_EPD_GAP_BASE_H

#include "epd_gap_pair.h"
#include "epd_lammps_common.h"

#include "atom.h"
#include "comm.h"
#include "fix.h"
#include "force.h"
#include "memory.h"
#include "neigh_list.h"
#include "pair.h"
#include "update.h"

namespace LAMMPS_NS {

class PairEPDGapBase : public epd_host::GapPair<Pair, EPD::LammpsHost> {
 public:
  PairEPDGapBase(class LAMMPS *lmp, const char *style_name) : GapPair(lmp, style_name)
  {
    writedata = 0;
    finitecutflag = 1;
  }

  void write_restart(FILE *fp) override { write_restart_all(fp); }
  void read_restart(FILE *fp) override { read_restart_all(fp); }
  void write_restart_settings(FILE *fp) override { write_restart_settings_all(fp); }
  void read_restart_settings(FILE *fp) override { read_restart_settings_all(fp); }
};

}    // namespace LAMMPS_NS

#endif
