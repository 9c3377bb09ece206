/* fix epd/integrate on LIGGGHTS 3.8 (see fix_epd_integrate_liggghts.h). */

#include "fix_epd_integrate_liggghts.h"

#include <type_traits>

using namespace LAMMPS_NS;

static_assert(std::is_same<tagint, epd::tag_t>::value,
              "epd::tag_t must be LIGGGHTS's tagint (int: LIGGGHTS 3.8 is built LAMMPS_SMALLBIG)");

LigEPD::FixIntegrate::FixIntegrate(LAMMPS *lmp, int narg, char **arg) : IntegrateFix(lmp, narg, arg)
{
}
