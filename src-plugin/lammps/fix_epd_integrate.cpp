/* fix epd/integrate on LAMMPS: the shared adapter (src-plugin/shared/epd_integrate_fix.h) is
   header-only; this file checks that the core's atom IDs are LAMMPS' tagint. */

#include "fix_epd_integrate.h"

#include <type_traits>

static_assert(std::is_same<LAMMPS_NS::tagint, epd::tag_t>::value,
              "epd::tag_t must be LAMMPS' tagint: build the core with EPD_TAG_INT64 for BIGBIG");
