// Sleeping deposits of epd::Integrator (deposit contact with sleep N): a deposited atom that has
// rested N steps in a row, touching the deposit or an electrode and with no moving atom within
// reach, is fixed (frozen, its velocity zero) and leaves the solve and the step control; an awake
// atom that holds a contact with it holds a contact with a fixed partner. It wakes, and rests
// again before it sleeps, as soon as an awake atom faster than the rest speed comes within reach
// of an interaction or a contact with it: a landing or sliding particle wakes the deposit where it
// acts, which then moves with it in the same solve. What a sleeping atom neglects is the creep of
// a deposit below the rest speed (1e-3 of the field-driven speed) under loads it already carries.
// Without it, the solve of a restructuring deposit covers every deposited atom and its contacts
// and the step follows the gaps inside it.

#include "epd_integrate.h"

#include <algorithm>
#include <cmath>

namespace epd {

void Integrator::update_sleep()
{
  if (!settings.sleeping() || !scene.neighbors.ilist) return;
  set_states();    // who sleeps now, on the ghosts too
  double **x = scene.x, **v = scene.v;
  const double *radius = scene.radius;
  const double touch = 1.5 * settings.deposit_gap;    // the touching range of a held contact
  const double sleep_steps = settings.sleep_steps;
  // An awake atom (free, or prescribed: outside the group) faster than its rest speed.
  auto moving = [&](int j) {
    if (is_frozen(status[j])) return false;
    const double rest = rest_speed(radius[j], field->params);
    return v[j][0] * v[j][0] + v[j][1] * v[j][1] + v[j][2] * v[j][2] > rest * rest;
  };
  const NeighborView &list = scene.neighbors;
  for (int ii = 0; ii < list.inum; ii++) {
    const int i = list.ilist[ii];
    if (i >= scene.nlocal || is_prescribed(status[i])) continue;
    double &count = rec.rest_steps[i];
    if (rec.deposit_time[i] < 0.0) {
      count = 0.0;
      continue;
    }
    bool touching = false, disturbed = moving(i);
    for (const Electrode &w : field->walls)
      touching = touching || electrode_gap(w, x[i], radius[i]) <= touch;
    const int *jlist = list.firstneigh[i];
    for (int jj = 0; jj < list.numneigh[i] && !disturbed; jj++) {
      const int j = jlist[jj] & list.mask;
      const PairGeometry g = pair_geometry(x[i], x[j], radius[i], radius[j]);
      if (g.r == 0.0) continue;
      touching = touching || g.gap <= touch;
      disturbed = moving(j) && within_reach(i, j, g.gap);
    }
    count = (touching && !disturbed) ? std::min(count + 1.0, sleep_steps) : 0.0;
    if (count < sleep_steps) continue;
    for (int d = 0; d < 3; d++) v[i][d] = 0.0;    // asleep: fixed from now on
    if (scene.omega)
      for (int d = 0; d < 3; d++) scene.omega[i][d] = 0.0;
  }
}

}    // namespace epd
