/* fix epd/integrate: stiff-stable integrator of the EPD model. Stokes drag, electrode-wall and
   pair lubrication are integrated exactly/implicitly, all other forces explicitly; optional
   adaptive step, deposition (freeze or contact) and Brownian motion. The algorithm is the
   host-independent epd::Integrator (src-plugin/core/epd_integrate.h); the adapter is the
   template shared with the LIGGGHTS host (src-plugin/shared/epd_integrate_fix.h). This file adds
   the LAMMPS signatures of the ghost communication. */

#ifdef FIX_CLASS
// clang-format off
FixStyle(epd/integrate,FixEPDIntegrate);
// clang-format on
#else

#ifndef LMP_FIX_EPD_INTEGRATE_H
#define LMP_FIX_EPD_INTEGRATE_H

#include "epd_lammps_common.h"
#include "fix_epd_field.h"
#include "pair_epd_lubricate.h"
#include "pair_epd_vdw.h"
#include "pair_epd_yukawa.h"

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

using EPDLammpsStyles =
    epd_host::IntegrateStyles<FixEPDField, PairEPDLubricate, PairEPDVdW, PairEPDYukawa>;

class FixEPDIntegrate : public epd_host::IntegrateFix<Fix, EPD::LammpsHost, EPDLammpsStyles> {
 public:
  FixEPDIntegrate(class LAMMPS *lmp, int narg, char **arg) : IntegrateFix(lmp, narg, arg) {}

  int pack_forward_comm(int n, int *list, double *buf, int, int *) override
  {
    return pack_ghost_rows(n, list, buf);
  }
  void unpack_forward_comm(int n, int first, double *buf) override
  {
    unpack_ghost_rows(n, first, buf);
  }
};

}    // namespace LAMMPS_NS

#endif
#endif
