/* LIGGGHTS 3.8 adapter of fix epd/integrate: the shared template
   (src-plugin/shared/epd_integrate_fix.h, the same code as on LAMMPS) on LIGGGHTS's Fix, plus
   what differs in signature: the ghost communication (pack_comm / unpack_comm; LIGGGHTS's
   Comm::forward_comm_fix expects the doubles per atom as the return value). */

#ifndef LIG_FIX_EPD_INTEGRATE_LIGGGHTS_H
#define LIG_FIX_EPD_INTEGRATE_LIGGGHTS_H

#include "epd_liggghts_common.h"
#include "fix_epd_field_liggghts.h"
#include "pair_epd_styles_liggghts.h"

#include "atom.h"
#include "comm.h"
#include "domain.h"
#include "error.h"
#include "fix.h"
#include "force.h"
#include "group.h"
#include "memory.h"
#include "neigh_list.h"
#include "neighbor.h"
#include "update.h"

#include "epd_integrate_fix.h"

namespace LAMMPS_NS {
namespace LigEPD {

  using Styles = epd_host::IntegrateStyles<FixField, PairLubricate, PairVdW, PairYukawa>;

  class FixIntegrate : public epd_host::IntegrateFix<Fix, LiggghtsHost, Styles> {
   public:
    FixIntegrate(class LAMMPS *lmp, int narg, char **arg);

    int pack_comm(int n, int *list, double *buf, int, int *) override
    {
      pack_ghost_rows(n, list, buf);
      return ghost_width();
    }
    void unpack_comm(int n, int first, double *buf) override { unpack_ghost_rows(n, first, buf); }
  };

}    // namespace LigEPD
}    // namespace LAMMPS_NS

#endif
