// The adaptive step of epd::Integrator: the limits of each atom and pair and their reduction.

#include "epd_brownian.h"
#include "epd_integrate.h"

#include <algorithm>
#include <cmath>

namespace epd {

double Integrator::choose_step(bool at_run_start)
{
  double local = step_limit(at_run_start);
  // A capture that its attraction completes within a hundredth of the step the other bounds
  // allow (on every rank) starts held (Contact::closing_time); the others bound the step.
  double others = local;
  host->min(&others, 1);
  const double step_others = std::min(settings.dtmax, std::max(settings.dtmin, others));
  for (const PendingCapture &c : fast_captures)
    if (!(100.0 * c.capture_time <= step_others) && c.bound < local) {
      local = c.bound;
      limit_tag = c.who;
      limit_kind = LIMIT_PAIR;
    }
  fast_captures.clear();
  double global = local;
  host->min(&global, 1);
  // Which atom and which constraint set the step (lowest id among ties), for the output.
  double who[2] = {HUGE_VAL, 0.0}, whoall[2];
  if (local == global && limit_tag > 0) who[0] = (double) limit_tag;
  whoall[0] = who[0];
  host->min(&whoall[0], 1);
  who[1] = (who[0] == whoall[0]) ? limit_kind : 0.0;
  whoall[1] = who[1];
  host->max(&whoall[1], 1);
  limit_tag = (whoall[0] < HUGE_VAL) ? (tag_t) whoall[0] : 0;
  limit_kind = (int) whoall[1];
  if (global >= settings.dtmax) limit_tag = 0, limit_kind = LIMIT_NONE;    // dtmax set it
  return std::min(settings.dtmax, std::max(settings.dtmin, global));
}

// Terminal velocities (of the forces with held adhesion cancelled) anticipate a change of
// speed. A capture under way ends within the step (the contact catches it): what follows is the
// motion of the captured pair, so the capturing attraction is left out of them too. Sets
// vterm, vbound (the velocities the bounds follow) and capture_rates.
void Integrator::follow_captures()
{
  const int nlocal = scene.nlocal;
  double **x = scene.x;
  const double *radius = scene.radius;
  // With Brownian motion the velocities are mostly noise: the bounds follow the deterministic
  // (terminal) ones.
  double **v = settings.temperature > 0.0 ? vterm.rows() : scene.v;
  // An atom resting on the deposit or the electrode (deposit contact) moves as its contacts let
  // it: the terminal velocity of its own forces (the field pressing it on) says nothing, neither
  // for its own bounds nor for the closing speed of a capture it takes part in.
  for (int i = 0; i < nlocal; i++)
    if (on_deposit[i])
      for (int d = 0; d < 3; d++) vterm[i][d] = v[i][d];
  host->forward(vterm.flat(), 3);
  capture_rates.assign(near.size(), CaptureRates());
  for (int i = 0; i < nlocal; i++) fcapture[i][0] = fcapture[i][1] = fcapture[i][2] = 0.0;
  bool any_capture = false;
  const bool captures = settings.catch_captures && laws->vdw_on;    // else no capture_speed()
  for (size_t k = 0; k < (captures ? near.size() : 0); k++) {
    const NearPair &p = near[k];
    if (p.touching || lone[p.i]) continue;
    const PairGeometry g = pair_geometry(x[p.i], x[p.j], radius[p.i], radius[p.j]);
    if (g.r == 0.0) continue;
    double now = 0.0, terminal = 0.0;
    for (int d = 0; d < 3; d++) {
      now += (v[p.i][d] - v[p.j][d]) * g.n[d];
      terminal += (vterm[p.i][d] - vterm[p.j][d]) * g.n[d];
    }
    const double closing = std::max({0.0, -now, -terminal});
    const double attraction = capture_speed(p.i, p.j, g.gap, closing);
    if (!(attraction > 0.0)) continue;
    capture_rates[k] = {closing, attraction};
    const double pull = -surface_fpair(p.i, p.j, g.gap, g.r, true, true) * g.r;    // net
    for (int d = 0; d < 3; d++) fcapture[p.i][d] -= pull * g.n[d];
    any_capture = true;
  }
  // The velocities the bounds follow: the present ones, but for an atom in a capture the
  // terminal velocity it will have once caught.
  for (int i = 0; i < nlocal; i++)
    for (int d = 0; d < 3; d++) vbound[i][d] = v[i][d];
  double any = any_capture ? 1.0 : 0.0;
  host->max(&any, 1);
  auto pulled = [&](int i) {
    return fcapture[i][0] != 0.0 || fcapture[i][1] != 0.0 || fcapture[i][2] != 0.0;
  };
  if (any > 0.0) {
    for (int i = 0; i < nlocal; i++) {
      // An atom resting on the deposit is not carried off freely by a capture's pull either:
      // its contacts hold it (the pull through its own drag alone, some v_inf, would hold the
      // step of a settled deposit at xfrac R / v_inf).
      if (!is_free(status[i]) || !pulled(i) || on_deposit[i]) continue;
      double dv[3];
      steps[i].terminal(fcapture[i], dv);
      for (int d = 0; d < 3; d++) {
        vterm[i][d] -= dv[d];
        vbound[i][d] = vterm[i][d];
      }
    }
  }
  host->forward(vterm.flat(), 3);
  host->forward(vbound.flat(), 3);
}

/* ----------------------------------------------------------------------------------------------
   Largest step allowed on this rank. Free flight under constant forces is exact, so the step
   follows only what changes the forces and resistances: no free atom closes more than xfrac
   of its gap to an electrode or an interacting neighbour, no held pair turns by more than
   xfrac of a radius, no atom outruns the stiffness of its explicit forces (secant estimate
   from the last step), and no atom moves more than half the neighbour skin (so no pair is
   met that the neighbour lists do not hold).
------------------------------------------------------------------------------------------------- */

double Integrator::step_limit(bool at_run_start)
{
  double **x = scene.x;
  const double *radius = scene.radius;
  const tag_t *tag = scene.tag;
  const double xfrac = settings.xfrac, hmin = settings.deposit_gap;
  const bool brownian = settings.temperature > 0.0;
  double limit = HUGE_VAL;
  limit_tag = 0;
  limit_kind = 0;
  auto consider = [&](double bound, tag_t who, int kind) {
    if (bound < limit) {
      limit = bound;
      limit_tag = who;
      limit_kind = kind;
    }
  };

  follow_captures();
  if (retake_cap < HUGE_VAL)
    consider(2.0 * retake_cap, 0, cap_from_drift ? LIMIT_DRIFT : LIMIT_RETAKE);
  double **v = vbound.rows();    // from here on the bounds follow vbound
  const double skin = scene.skin;
  for (int i = 0; i < scene.nlocal; i++) {
    if (!is_free(status[i])) continue;
    const double speed = std::max(
        sqrt(v[i][0] * v[i][0] + v[i][1] * v[i][1] + v[i][2] * v[i][2]),
        sqrt(vterm[i][0] * vterm[i][0] + vterm[i][1] * vterm[i][1] + vterm[i][2] * vterm[i][2]));
    if (skin > 0.0) consider(step_bound(0.5, skin, speed), tag[i], LIMIT_SKIN);
    if (brownian) {
      // Accuracy (sqrt(2 D dt) = sqrt(xfrac) R) and five standard deviations of the diffusion
      // within half the skin, with the free diffusivity D (the largest, far from surfaces).
      const double diff = settings.kT / stokes_resistance(field->params.viscosity, radius[i]);
      consider(brownian_step_bound(xfrac, radius[i], diff), tag[i], LIMIT_BROWNIAN);
      if (skin > 0.0) consider(brownian_step_bound(1.0, 0.1 * skin, diff), tag[i], LIMIT_BROWNIAN);
    }
    if (lone[i]) continue;    // its approach takes sub-steps of its own
    for (const Electrode &w : field->walls) {
      // Closing allowed per step: xfrac of the gap, but never less than xfrac*hmin, so that a
      // gap collapsing under attraction is crossed in a few steps instead of ever more.
      const double gap = electrode_gap(w, x[i], radius[i]);
      if (!settings.freeze && gap <= 1.5 * hmin) continue;    // held
      const double closing = std::max({0.0, -w.side * v[i][w.dim], -w.side * vterm[i][w.dim]});
      const double cutoff = field->wall.cutoff_factor * radius[i];
      consider(gap_step_bound(xfrac, gap, cutoff, hmin, closing), tag[i], LIMIT_WALL);
    }
    // Secant stiffness of the explicit forces (but van der Waals, see assemble()) and the
    // resistance along the direction in which they changed (a stiff contact along a
    // lubricated normal relaxes slowly). What a step used is kept, so that the first step of a
    // restarted or continued run is the same.
    StepHistory prev = StepHistory::unpack(rec.history[i]);
    if (prev.set && !at_run_start) {
      double dx2 = 0.0, df2 = 0.0, df[3];
      for (int d = 0; d < 3; d++) {
        df[d] = fstiff[i][d] - prev.f[d];
        dx2 += (x[i][d] - prev.x[d]) * (x[i][d] - prev.x[d]);
        df2 += df[d] * df[d];
      }
      prev.stiffness = prev.resistance = 0.0;
      if (dx2 > 0.0 && df2 > 0.0) {
        const double *a = &resistance[6 * (size_t) i];
        const double adf[3] = {a[0] * df[0] + a[3] * df[1] + a[4] * df[2],
                               a[3] * df[0] + a[1] * df[1] + a[5] * df[2],
                               a[4] * df[0] + a[5] * df[1] + a[2] * df[2]};
        prev.stiffness = sqrt(df2 / dx2);
        prev.resistance = (df[0] * adf[0] + df[1] * adf[1] + df[2] * adf[2]) / df2;
      }
      prev.pack(rec.history[i]);
    }
    if (prev.stiffness > 0.0 && !held[i]) {    // a held atom's stiff forces are balanced
      const double relax =
          std::max(prev.resistance / prev.stiffness, sqrt(steps[i].mass / prev.stiffness));
      consider(xfrac * relax, tag[i], LIMIT_STIFFNESS);
    }
  }

  for (size_t k = 0; k < near.size(); k++) {
    const NearPair &p = near[k];
    const int i = p.i, j = p.j;
    if (lone[i]) continue;
    const PairGeometry g = pair_geometry(x[i], x[j], radius[i], radius[j]);
    const CaptureRates &capture = capture_rates[k];
    if (capture.closing > 0.0) {
      // A capture accelerates to contact: the step need only not outrun its present closing
      // rate; the contact constraint catches the pair at hmin within the step. One that ends
      // within a hundredth of the step the rest allows starts held instead (choose_step).
      fast_captures.push_back(
          {(g.gap - hmin) / capture.closing, (g.gap - hmin) / capture.attraction, tag[i]});
      continue;
    }
    if (g.r == 0.0) continue;
    const double *del = g.del, r = g.r;
    double now = 0.0, terminal = 0.0, rel[3];
    for (int d = 0; d < 3; d++) {
      rel[d] = v[i][d] - v[j][d];
      now += rel[d] * del[d] / r;
      terminal += (vterm[i][d] - vterm[j][d]) * del[d] / r;
    }
    if (p.touching) {
      // A held pair keeps its gap; its line of centres turns by at most xfrac of a radius.
      double slide2 = 0.0;
      for (int d = 0; d < 3; d++)
        slide2 += (rel[d] - now * del[d] / r) * (rel[d] - now * del[d] / r);
      consider(step_bound(xfrac, std::min(radius[i], radius[j]), sqrt(slide2)), tag[i],
               LIMIT_SLIDE);
      continue;
    }
    const double closing = std::max({0.0, -now, -terminal});
    consider(gap_step_bound(xfrac, g.gap, settings.range_factor * std::max(radius[i], radius[j]),
                            hmin, closing),
             tag[i], LIMIT_PAIR);
  }
  return limit;    // (the captures of fast_captures are weighed in choose_step)
}

}    // namespace epd
