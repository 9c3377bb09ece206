/* build/liggghts-epd: LIGGGHTS 3.8 with the EPD styles, run like `liggghts -in deck`.

   LIGGGHTS 3.8 has no `plugin` command. This launcher does what its main() does (MPI_Init, a
   LAMMPS_NS::LAMMPS instance that parses -in, -var, -log, -echo, -screen, ... itself, then
   input->file()), after adding the EPD creators to the style tables of that instance:
   force->pair_map is public; modify->fix_map is private in 3.8 and is reached through a pointer
   to member named in an explicit template instantiation, where C++ does not check access
   ([temp.spec] p6 in C++17): no copy of LIGGGHTS headers, no assumption about the class layout.
   The tables belong to one Force and one Modify: the `clear` command makes new ones without the
   EPD styles (see README). */

#include "fix_epd_field_liggghts.h"
#include "fix_epd_integrate_liggghts.h"
#include "pair_epd_styles_liggghts.h"

#include "force.h"
#include "input.h"
#include "lammps.h"
#include "modify.h"

#include <cstdio>
#include <map>
#include <mpi.h>
#include <string>

using namespace LAMMPS_NS;

namespace {

using FixCreator = Fix *(*)(LAMMPS *, int, char **);
using FixMap = std::map<std::string, FixCreator>;
using FixMapMember = FixMap *Modify::*;

// The explicit instantiation below names the private member; the friend hands it out.
FixMapMember fix_map_member();
template <FixMapMember member> struct FixMapAccess {
  friend FixMapMember fix_map_member() { return member; }
};
template struct FixMapAccess<&Modify::fix_map>;

template <class T> Pair *create_pair(LAMMPS *lmp)
{
  return new T(lmp);
}

template <class T> Fix *create_fix(LAMMPS *lmp, int narg, char **arg)
{
  return new T(lmp, narg, arg);
}

// The EPD styles.
void register_epd_styles(LAMMPS *lmp)
{
  std::map<std::string, Force::PairCreator> &pairs = *lmp->force->pair_map;
  pairs["epd/lubricate"] = &create_pair<LigEPD::PairLubricate>;
  pairs["epd/vdw"] = &create_pair<LigEPD::PairVdW>;
  pairs["epd/yukawa"] = &create_pair<LigEPD::PairYukawa>;
  FixMap &fixes = *(lmp->modify->*fix_map_member());
  fixes["epd/field"] = &create_fix<LigEPD::FixField>;
  fixes["epd/integrate"] = &create_fix<LigEPD::FixIntegrate>;
}

}    // namespace

int main(int argc, char **argv)
{
  MPI_Init(&argc, &argv);
  // Error::one aborts without flushing the screen: line buffering keeps its message in a pipe.
  setvbuf(stdout, nullptr, _IOLBF, 0);
  auto *lmp = new LAMMPS(argc, argv, MPI_COMM_WORLD);
  register_epd_styles(lmp);
  lmp->input->file();
  delete lmp;
  MPI_Finalize();
  return 0;
}
