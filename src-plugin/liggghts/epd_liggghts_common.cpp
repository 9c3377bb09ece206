#include "epd_liggghts_common.h"

#include "epd_host_checks.h"

#include "comm.h"
#include "error.h"
#include "fix.h"
#include "force.h"
#include "modify.h"
#include "neighbor.h"

#include <algorithm>
#include <cstdlib>
#include <cstring>

using namespace LAMMPS_NS;
using LigEPD::LiggghtsHost;

const char *const LiggghtsHost::comm_velocity_command = "communicate single vel yes";

void LiggghtsHost::fail(LAMMPS *lmp, const char *file, int line, const std::string &message)
{
  lmp->error->all(file, line, message.c_str());
  std::abort();    // not reached: Error::all ends the run
}

bool LiggghtsHost::is_number(const char *word)
{
  char *end = nullptr;
  std::strtod(word, &end);
  return end != word && *end == '\0';
}

double LiggghtsHost::numeric(LAMMPS *lmp, const char *word)
{
  return lmp->force->numeric(FLERR, word);
}

void LiggghtsHost::bounds(LAMMPS *lmp, const char *word, int ntypes, int &lo, int &hi)
{
  lmp->force->bounds(const_cast<char *>(word), ntypes, lo, hi);
}

void LiggghtsHost::request_half_list(LAMMPS *lmp, Pair *pair)
{
  lmp->neighbor->request(pair);
}

void LiggghtsHost::cover_ghosts(LAMMPS *lmp, double neighbour_cut)
{
  const double needed = 2.0 * (neighbour_cut + lmp->neighbor->skin);
  lmp->comm->cutghostuser = std::max(lmp->comm->cutghostuser, needed);
}

std::vector<Fix *> LiggghtsHost::fixes_of_style(LAMMPS *lmp, const char *style)
{
  // styles starting with `style`, as LAMMPS's get_fix_by_style("^style")
  std::vector<Fix *> found;
  for (int k = 0; k < lmp->modify->nfix; k++)
    if (strncmp(lmp->modify->fix[k]->style, style, strlen(style)) == 0)
      found.push_back(lmp->modify->fix[k]);
  return found;
}

bool LiggghtsHost::logical(LAMMPS *lmp, const std::string &command, const std::string &keyword,
                           int narg, char **arg, int index)
{
  static const char *const yes[] = {"yes", "on", "true", "1"};
  static const char *const no[] = {"no", "off", "false", "0"};
  for (int k = 0; k < 4 && index < narg; k++) {
    if (strcmp(arg[index], yes[k]) == 0) return true;
    if (strcmp(arg[index], no[k]) == 0) return false;
  }
  fail(lmp, FLERR,
       epd_host::text("Illegal ", command, " command: ", keyword, " expects yes or no"));
}
