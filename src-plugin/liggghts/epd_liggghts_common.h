/* The LIGGGHTS 3.8 definition of the host API (src-plugin/shared/epd_host_api.h) of the adapter
   templates shared with the LAMMPS host. The physics and the loops are the core's
   (src-plugin/core/), the parsing and checks the shared templates'; only LIGGGHTS calls are in
   epd_liggghts_common.cpp. LIGGGHTS specifics: messages are plain strings (no fmt), numbers go
   through Force::numeric, and LIGGGHTS sends ghost atoms only half the ghost cut-off (plus their
   radius) beyond a sub-domain when atoms have radii (Comm::use_gran_opt, made for contacts), so
   Api::cover_ghosts raises comm's user ghost cut-off to twice neighbour_cut + skin. */

#ifndef LIG_EPD_LIGGGHTS_COMMON_H
#define LIG_EPD_LIGGGHTS_COMMON_H

#include "epd_host_api.h"

namespace LAMMPS_NS {
namespace LigEPD {

  using LiggghtsHost = epd_host::Api;

}    // namespace LigEPD
}    // namespace LAMMPS_NS

#endif
