// Deposition events of epd::Integrator: where within a step an atom reaches hmin of an
// electrode or of a deposited atom, the deposits of held atoms, and the lone atoms' sub-steps.

#include "epd_brownian.h"
#include "epd_integrate.h"

#include <algorithm>
#include <cmath>

namespace epd {

// Atom i deposits at `time` on `what` (atom ID, or -1 - face), its centre then at x + dx.
void Integrator::deposit(int i, double time, double what, const double *dx,
                         std::vector<DepositionEvent> &events)
{
  rec.deposit_time[i] = time;
  rec.touched[i] = what;
  DepositionEvent e;
  e.time = time;
  e.id = scene.tag[i];
  e.radius = scene.radius[i];
  for (int d = 0; d < 3; d++) e.x[d] = scene.x[i][d] + (dx ? dx[d] : 0.0);
  e.touched = (tag_t) what;
  events.push_back(e);
}

tag_t Integrator::behind_electrode(Electrode &which) const
{
  tag_t behind = 0;
  for (int i = 0; i < scene.nlocal; i++) {
    if (!(scene.mask[i] & scene.groupbit)) continue;
    for (const Electrode &w : field->walls)
      if (electrode_gap(w, scene.x[i], 0.0) < 0.0 && (behind == 0 || scene.tag[i] < behind)) {
        behind = scene.tag[i];
        which = w;
      }
  }
  return behind;
}

void Integrator::deposit_touching(double now, std::vector<DepositionEvent> &events)
{
  for (int i = 0; i < scene.nlocal; i++) {
    if (!is_free(status[i]) || rec.deposit_time[i] >= 0.0) continue;
    for (const Electrode &w : field->walls) {
      const double gap = electrode_gap(w, scene.x[i], scene.radius[i]);
      if (gap > settings.deposit_gap || rec.deposit_time[i] >= 0.0) continue;
      if (settings.freeze)
        for (int d = 0; d < 3; d++) scene.v[i][d] = 0.0;
      deposit(i, now, electrode_touched(w), nullptr, events);
    }
  }
}

// The first time within the step at which the gap to an electrode or to a deposited atom
// reaches hmin (linear in the step's displacement). With deposit contact the gap is held at
// hmin from above, so touching (gap <= 1.5 hmin) counts.
void Integrator::locate_events(double dt, double t_start, std::vector<DepositionEvent> &events)
{
  double **x = scene.x;
  const double *radius = scene.radius;
  const double hmin = settings.deposit_gap;
  const bool brownian = settings.temperature > 0.0, freeze = settings.freeze;
  const double reach = freeze ? hmin : 1.5 * hmin;
  const double mu = field->params.viscosity;
  for (int i = 0; i < scene.nlocal; i++) {
    if (!is_free(status[i]) || lone[i]) continue;    // lone atoms: events found in sub-steps
    double *dxi = disp[i];
    double first = 2.0, what = 0.0;
    // With deposit freeze a held atom deposits where its contact with the electrode or the
    // deposit holds it (at hmin): those contacts are checked by held_deposits().
    if (freeze && constrained[i]) continue;
    auto locate = [&](double g0, double g1, double partner) {
      if (g1 > reach) return;
      const double frac = (g0 > reach && g0 > g1) ? std::min(1.0, (g0 - hmin) / (g0 - g1)) : 0.0;
      if (frac < first) {
        first = frac;
        what = partner;
      }
    };
    if (rec.deposit_time[i] < 0.0) {
      for (const Electrode &w : field->walls) {
        const double g0 = electrode_gap(w, x[i], radius[i]);
        const double g1 = g0 + w.side * dxi[w.dim];
        const double face = electrode_touched(w);
        locate(g0, g1, face);
        if (!brownian || !freeze || first <= 1.0 || g1 <= reach) continue;
        // A Brownian excursion to hmin within the step (epd::bridge_crossing).
        const double gamma = stokes_resistance(mu, radius[i]);
        const double c = field->wall_lubrication_on ? gamma * radius[i] : 0.0;
        const double reach_lub = field->wall.cutoff_factor * radius[i];
        auto y = [&](double h) {
          return wall_lamperti(field->wall, radius[i], h, gamma, c, reach_lub, settings.kT);
        };
        const double p = bridge_crossing(y(g0), y(g1), y(hmin), dt);
        if (p > 1e-300 && counter_uniform(settings.seed, (std::uint64_t) scene.tag[i], step_number,
                                          16 + w.face) < p) {
          first = 0.5;    // the excursion's time is not known better than within the step
          what = face;
          dxi[w.dim] = 2.0 * w.side * (hmin - g0);    // halved below: the gap is hmin
        }
      }
      for (int k = near_first[i]; k < near_first[i] + near_count[i]; k++) {
        const NearPair &p = near[k];    // the run of atom i's pairs
        if (!is_deposited(status[p.j])) continue;
        const int j = p.j;
        double r0 = 0.0, r1 = 0.0;
        for (int d = 0; d < 3; d++) {
          const double del = x[i][d] - x[j][d];
          const double del1 = del + dxi[d] - disp[j][d];
          r0 += del * del;
          r1 += del1 * del1;
        }
        locate(surface_gap(sqrt(r0), radius[i], radius[j]),
               surface_gap(sqrt(r1), radius[i], radius[j]), (double) scene.tag[j]);
      }
    }
    if (first <= 1.0) {
      if (freeze) {
        for (int d = 0; d < 3; d++) {    // frozen at the located position
          dxi[d] *= first;
          scene.v[i][d] = 0.0;
        }
      }
      deposit(i, t_start + first * dt, what, dxi, events);
    }
  }
}

// With deposit freeze, held atoms that the step's contacts stopped at the electrode or at a
// deposited atom (active if_held contacts) deposit there, at the end of the step (or at its
// start if they touched already); the first such contact of an atom names what it touched.
void Integrator::held_deposits(double dt, double t_start, std::vector<DepositionEvent> &events)
{
  double **x = scene.x;
  for (const Contact &c : contacts) {
    const int i = c.i;
    if (!c.if_held || !c.active || rec.deposit_time[i] >= 0.0) continue;
    double gap0 = 0.0, what = 0.0;
    if (c.kind == ContactKind::Wall) {
      const int dim = c.n[0] != 0.0 ? 0 : (c.n[1] != 0.0 ? 1 : 2);
      const int side = c.n[dim] > 0.0 ? 1 : -1;
      Electrode wall = make_electrode(dim, side, 0.0);
      for (const Electrode &w : field->walls)
        if (w.dim == dim && w.side == side) {
          wall = w;
          break;
        }
      gap0 = electrode_gap(wall, x[i], scene.radius[i]);
      what = electrode_touched(wall);
    } else {
      gap0 = pair_geometry(x[i], x[c.j], scene.radius[i], scene.radius[c.j]).gap;
      what = (double) scene.tag[c.j];
    }
    for (int d = 0; d < 3; d++) scene.v[i][d] = 0.0;
    deposit(i, t_start + (gap0 > 1.5 * settings.deposit_gap ? dt : 0.0), what, disp[i], events);
  }
}

// Lone atoms over the step, each with sub-steps of its own: new velocity, displacement and,
// where it reaches the electrode or the deposit, its deposition event.
void Integrator::advance_lone(double dt, double t_start, std::vector<DepositionEvent> &events)
{
  double **x = scene.x;
  const double *radius = scene.radius;
  LoneSettings lone_settings;
  lone_settings.viscosity = field->params.viscosity;
  lone_settings.wall_lubrication = field->wall_lubrication_on;
  lone_settings.wall = field->wall;
  if (laws->lubrication_on) lone_settings.lubrication = laws->lubrication;
  lone_settings.hmin = settings.deposit_gap;
  lone_settings.xfrac = settings.xfrac;
  lone_settings.min_substep = settings.dtmin;
  lone_settings.kT = settings.kT;
  lone_settings.seed = settings.seed;
  lone_settings.step = step_number;
  const LoneApproach approach;
  double count = 0.0;
  for (int i = 0; i < scene.nlocal; i++) {
    if (lone[i] != 1) continue;
    partners.clear();
    for (int k = near_first[i]; k < near_first[i] + near_count[i]; k++) {
      const int j = near[k].j;
      const TypePairLaws &law = laws->at(scene.type[i], scene.type[j]);
      FixedPartner p;
      for (int d = 0; d < 3; d++) p.x[d] = x[j][d];
      p.radius = radius[j];
      p.tag = scene.tag[j];
      p.lubricated = laws->lubrication_on && law.lubricated;
      p.attracts = laws->vdw_on && law.attracts;
      if (p.attracts) p.vdw = law.vdw;
      p.repels = laws->dlayer_on && law.repels;
      if (p.repels) p.dlayer = law.dlayer;
      partners.push_back(p);
    }
    // The force array holds the attraction at the start of the step, re-evaluated here.
    double fvdw[3], fconst[3];
    LoneApproach::attraction(x[i], radius[i], partners, fvdw);
    for (int d = 0; d < 3; d++) fconst[d] = scene.f[i][d] - fvdw[d];
    lone_settings.tag = (std::uint64_t) scene.tag[i];
    const LoneResult res = approach.integrate(x[i], scene.v[i], radius[i], steps[i].mass, fconst,
                                              partners, field->walls, lone_settings, dt);
    count += (double) res.substeps;
    for (int d = 0; d < 3; d++) {
      vnew[i][d] = res.v[d];
      disp[i][d] = res.dx[d];
    }
    if (res.deposited && rec.deposit_time[i] < 0.0)
      deposit(i, t_start + res.event_time, (double) res.touched, disp[i], events);
  }
  host->sum(&count, 1);
  substeps_last = count;
}

}    // namespace epd
