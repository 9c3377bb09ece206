#include "epd_liggghts_common.h"

#include "epd_host_checks.h"

#include "comm.h"
#include "error.h"
#include "fix.h"
#include "force.h"
#include "modify.h"
#include "neigh_request.h"
#include "neighbor.h"
#include "pair.h"
#include "update.h"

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

// Force::pair_match compares the start of the name with strstr; a hybrid's sub-styles too.
Pair *LiggghtsHost::pair_of_style(LAMMPS *lmp, const char *style)
{
  return lmp->force->pair_match(style, 0);
}

void LiggghtsHost::request_full_list(LAMMPS *lmp, Fix *fix)
{
  const int irequest = lmp->neighbor->request(fix);
  NeighRequest *request = lmp->neighbor->requests[irequest];
  request->pair = 0;
  request->fix = 1;
  request->half = 0;
  request->full = 1;
}

// LIGGGHTS's forward_comm_fix takes the width from what the fix's pack returns per atom
// (Fix::comm_forward sizes the buffers).
void LiggghtsHost::forward_comm(LAMMPS *lmp, Fix *fix, int)
{
  lmp->comm->forward_comm_fix(fix);
}

// As LIGGGHTS's fix dt/reset (3.8 has no Update::dt_default nor Output::reset_dt).
void LiggghtsHost::change_dt(LAMMPS *lmp, double dt)
{
  lmp->update->update_time();    // the clock up to now with the old step
  retake_dt(lmp, lmp->update->atime, dt);
}

void LiggghtsHost::retake_dt(LAMMPS *lmp, double t_end, double dt)
{
  lmp->update->atime = t_end;
  lmp->update->atimestep = lmp->update->ntimestep;
  lmp->update->dt = dt;
  if (lmp->force->pair) lmp->force->pair->reset_dt();
  for (int i = 0; i < lmp->modify->nfix; i++) lmp->modify->fix[i]->reset_dt();
}
