/* Atom IDs as the host stores them (LAMMPS tagint: 64 bits with -DLAMMPS_BIGBIG). */

#ifndef EPD_TAG_H
#define EPD_TAG_H

#include <cstdint>

namespace epd {

#ifdef EPD_TAG_INT64
using tag_t = std::int64_t;
#else
using tag_t = int;
#endif

}    // namespace epd

#endif
