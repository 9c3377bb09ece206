// Sleeping deposits of epd::Integrator (deposit contact with sleep N): a deposited atom that has
// rested N steps in a row, touching the deposit (gap <= 1.5 hmin) or held on an electrode (gap
// hmin), undisturbed, is fixed (frozen, its velocity zero) and leaves the solve and the step
// control; an awake atom that meets it holds a contact with a fixed partner. A sleeping atom
// wakes, and rests again before it sleeps, as soon as an awake atom faster than the rest speed
// disturbs it: one within reach of an interaction (a deposited atom slides under the lubrication
// of an approaching one), or with friction, for an atom that touches another particle, only one
// that touches it (its sticking pair contacts, loaded with the adhesion, hold it against the
// lubrication). It then moves with the atom that woke it in the same solve. What a sleeping atom
// neglects is the creep of a deposit below the rest speed (1e-3 of the field-driven speed) under
// loads it already carries. Without it, the solve of a restructuring deposit covers every
// deposited atom and its contacts and the step follows the gaps inside it. (An approach to a
// sleeping deposit takes the global step: see find_lone().)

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
  // A deposited atom slides under the lubrication of an approaching one, on the deposit without
  // friction and on the electrode (whose contact has no adhesion: its friction holds at most
  // mu times the field force): a moving atom within reach wakes it. With friction, one that
  // touches another particle sticks (the load of a pair contact includes the adhesion, some 1e7
  // field forces): only a moving atom that touches it wakes it.
  const bool friction = settings.friction > 0.0;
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
    if (rec.deposit_time[i] < 0.0 || moving(i)) {
      count = 0.0;
      continue;
    }
    // (an electrode gap within touching but above hmin is still closing, and its contact starts
    // a step as a candidate, without friction: the atom does not rest on it yet)
    bool on_wall = false, closing_on_wall = false, on_atom = false, moving_near = false,
         moving_touching = false;
    for (const Electrode &w : field->walls) {
      const double gap = electrode_gap(w, x[i], radius[i]);
      if (gap > touch) continue;
      on_wall = true;
      closing_on_wall = closing_on_wall || !gap_held(gap, settings.deposit_gap);
    }
    const int *jlist = list.firstneigh[i];
    for (int jj = 0; jj < list.numneigh[i]; jj++) {
      const int j = jlist[jj] & list.mask;
      const PairGeometry g = pair_geometry(x[i], x[j], radius[i], radius[j]);
      if (g.r == 0.0) continue;
      const bool touches = g.gap <= touch;
      on_atom = on_atom || touches;
      if (!moving(j)) continue;
      moving_touching = moving_touching || touches;
      moving_near = moving_near || within_reach(i, j, g.gap);
    }
    const bool touching = (on_wall || on_atom) && !closing_on_wall;
    const bool disturbed = (friction && on_atom) ? moving_touching : moving_near;
    count = (touching && !disturbed) ? std::min(count + 1.0, sleep_steps) : 0.0;
    if (count < sleep_steps) continue;
    for (int d = 0; d < 3; d++) v[i][d] = 0.0;    // asleep: fixed from now on
    if (scene.omega)
      for (int d = 0; d < 3; d++) scene.omega[i][d] = 0.0;
  }
}

}    // namespace epd
