/* Local sub-steps of a lone approach, host-independent (fix epd/integrate, deposit freeze).

   A free particle whose only neighbours within reach of any interaction are fixed (deposited)
   particles moves independently of every other free particle over a global step: nothing it
   does changes their motion, and nothing they do reaches it (the global step keeps each
   particle's move within half the neighbour skin). Its final approach to the electrode or to
   the deposit, where the gap shrinks geometrically and the resistance grows like 1/h, is then
   integrated here with sub-steps of its own, with its forces re-evaluated at each one, instead
   of holding the step of the whole system (the cost of a deposition event is then that of one
   particle, not of all: individual time steps as in N-body codes).

   Each sub-step is the scheme of the global step: the exponential step under the resistance and
   the forces at the start, then again at the midpoint (second order); it moves at most xfrac of
   each gap (never less than xfrac hmin). The deposition event is located linearly within the
   sub-step where a gap reaches hmin.

   With Brownian motion (kT > 0) each sub-step carries the random force of epd_brownian.h
   (Stokes + electrode part per axis, one deviate per lubricated partner along the line of
   centres), the same in both passes (Fixman's midpoint), keyed by the sub-step. Next to a surface,
   where the normal diffusivity vanishes like the gap, the sub-step keeps the diffusion within a
   fraction sqrt(xfrac) of the distance to hmin in the gap's Lamperti coordinate (never below that
   of hmin itself), and a sub-step whose ends miss hmin deposits with the Brownian-bridge
   probability of an excursion to it. */

#ifndef EPD_LONE_APPROACH_H
#define EPD_LONE_APPROACH_H

#include "epd_brownian.h"
#include "epd_integrator.h"
#include "epd_physics.h"

#include <algorithm>
#include <cmath>
#include <vector>

namespace epd {

struct FixedPartner {
  double x[3];
  double radius;
  long long tag;
  bool lubricated;    // pair lubrication acts between the two types
  bool attracts;      // van der Waals acts between the two types
  PairVanDerWaals vdw;
  bool repels = false;    // the double layer acts between the two types
  PairDoubleLayer dlayer;
};

struct LoneSettings {
  double viscosity = 0.0;
  bool wall_lubrication = true;
  WallLubrication wall;
  PairLubrication lubrication;
  double hmin = kDefaultGapFloor;    // deposition gap
  double xfrac = 0.1;
  double min_substep = 0.0;    // floor of a sub-step (s), dtmin of the fix
  long max_substeps = 10000000;
  // Brownian motion: kT > 0, and the keys of the particle's random numbers
  double kT = 0.0;
  std::uint64_t seed = 0, tag = 0, step = 0;
};

struct LoneResult {
  double dx[3] = {0.0, 0.0, 0.0};
  double v[3] = {0.0, 0.0, 0.0};
  bool deposited = false;
  double event_time = 0.0;    // from the start of the step (s)
  long long touched = 0;      // partner tag, or -1 - face for an electrode
  long substeps = 0;
};

// Step bound of one gap: up to the interaction cut-off in one go (the forces do not change
// before it, and the resistance jumps there: the step ends just inside it), then xfrac of the
// gap per step, never less than xfrac hmin.
inline double gap_step_bound(double xfrac, double gap, double cutoff, double hmin, double closing)
{
  if (!(closing > 0.0)) return HUGE_VAL;
  if (gap > (1.0 + xfrac) * cutoff) return (gap - cutoff) * (1.0 + 1e-9) / closing;
  return xfrac * std::max(gap, hmin) / closing;
}

class LoneApproach {
 public:
  // Integrates a particle (position x0, velocity v0, radius, inertia mass; mass 0: overdamped)
  // over dt under the constant force f_const (everything but the van der Waals attraction and
  // the double layer of the partners, which are re-evaluated) among fixed partners and electrodes.
  LoneResult integrate(const double x0[3], const double v0[3], double radius, double mass,
                       const double f_const[3], const std::vector<FixedPartner> &partners,
                       const std::vector<Electrode> &walls, const LoneSettings &s, double dt) const
  {
    LoneResult out;
    double x[3] = {x0[0], x0[1], x0[2]}, v[3] = {v0[0], v0[1], v0[2]};
    double t = 0.0;
    while (t < dt && out.substeps < s.max_substeps) {
      double a[3][3], g[3], vterm[3];
      system_at(x, radius, f_const, partners, walls, s, a, g);
      ExponentialStep step(a, mass);
      step.terminal(g, vterm);
      const bool brownian = s.kT > 0.0;
      double h =
          std::min(dt - t, bound(x, brownian ? vterm : v, vterm, radius, partners, walls, s));
      if (brownian) h = std::min(h, brownian_bound(x, radius, partners, walls, s));
      if (h < s.min_substep) h = std::min(dt - t, s.min_substep);
      if (t + h > dt || dt - (t + h) < 1e-12 * dt) h = dt - t;
      const std::uint64_t key = substep_key(s.step, out.substeps);
      double fb[3] = {0.0, 0.0, 0.0};
      if (brownian) {
        random_force(x, radius, partners, walls, s, key, h, fb);
        for (int k = 0; k < 3; k++) g[k] += fb[k];
      }

      // pass 1 at the start, pass 2 at the midpoint
      double v1[3] = {v[0], v[1], v[2]}, d1[3];
      step.set_step(h);
      step.advance(g, v1, d1);
      const double xm[3] = {x[0] + 0.5 * d1[0], x[1] + 0.5 * d1[1], x[2] + 0.5 * d1[2]};
      system_at(xm, radius, f_const, partners, walls, s, a, g);
      for (int k = 0; k < 3; k++) g[k] += fb[k];
      ExponentialStep mid(a, mass);
      mid.set_step(h);
      double v2[3] = {v[0], v[1], v[2]}, d2[3];
      mid.advance(g, v2, d2);
      out.substeps++;

      double first = 2.0;
      long long what = 0;
      locate_event(x, d2, radius, partners, walls, s.hmin, first, what);
      if (first > 1.0 && brownian && bridged(x, d2, radius, partners, walls, s, key, h, what)) {
        // the excursion's time is not known better than within the sub-step: its middle
        for (int k = 0; k < 3; k++) d2[k] *= 0.5;
        onto_surface(x, d2, radius, partners, walls, s.hmin, what);
        out.deposited = true;
        out.event_time = t + 0.5 * h;
        out.touched = what;
        for (int k = 0; k < 3; k++) x[k] += d2[k];
        for (double &c : v) c = 0.0;
        break;
      }
      if (first <= 1.0) {
        for (int k = 0; k < 3; k++) x[k] += first * d2[k];
        out.deposited = true;
        out.event_time = t + first * h;
        out.touched = what;
        for (double &c : v) c = 0.0;
        break;
      }
      for (int k = 0; k < 3; k++) {
        x[k] += d2[k];
        v[k] = v2[k];
      }
      t += h;
    }
    for (int k = 0; k < 3; k++) {
      out.dx[k] = x[k] - x0[k];
      out.v[k] = v[k];
    }
    return out;
  }

  // Sum of the partners' van der Waals and double-layer forces at x (to split a host's force
  // array).
  static void attraction(const double x[3], double radius,
                         const std::vector<FixedPartner> &partners, double f[3])
  {
    f[0] = f[1] = f[2] = 0.0;
    for (const FixedPartner &p : partners) {
      if (!p.attracts && !p.repels) continue;
      const PairGeometry g = pair_geometry(x, p.x, radius, p.radius);
      if (g.r == 0.0) continue;
      if (p.attracts && p.vdw.acts(radius, p.radius, g.gap)) {
        const double fr = p.vdw.force_over_r(radius, p.radius, g.gap, g.r);
        for (int k = 0; k < 3; k++) f[k] += fr * g.del[k];
      }
      if (p.repels && p.dlayer.acts(radius, p.radius, g.gap)) {
        const double fr = p.dlayer.force_over_r(radius, p.radius, g.gap, g.r);
        for (int k = 0; k < 3; k++) f[k] += fr * g.del[k];
      }
    }
  }

 private:
  // Normal resistance of a surface as gamma + c / h (epd::gap_lamperti): an electrode, or a
  // fixed partner with pair lubrication; reach: where the lubrication ends.
  static void normal_resistance(double radius, const Electrode *w, const FixedPartner *p,
                                const LoneSettings &s, double &gamma, double &c, double &reach)
  {
    gamma = stokes_resistance(s.viscosity, radius);
    c = 0.0;
    reach = 0.0;
    if (w) {
      reach = s.wall.cutoff_factor * radius;
      if (s.wall_lubrication) c = s.wall.resistance(radius, reach) * reach;
    } else if (p) {
      reach = s.lubrication.cutoff_factor * std::max(radius, p->radius);
      if (p->lubricated && reach > 0.0)
        c = s.lubrication.resistance(radius, p->radius, reach) * reach;
    }
  }

  // The Lamperti coordinate of a gap to an electrode (partner null) or a fixed partner under the
  // law of the settings (gamma + c/h for the paper's).
  static double lamperti(double radius, const FixedPartner *p, const LoneSettings &s, double h,
                         double gamma, double c, double reach)
  {
    return p ? pair_lamperti(s.lubrication, radius, p->radius, h, gamma, c, reach, s.kT)
             : wall_lamperti(s.wall, radius, h, gamma, c, reach, s.kT);
  }

  // Largest sub-step of the diffusion next to each surface: sqrt(2 dt) in the Lamperti coordinate
  // at most sqrt(xfrac) of the distance to hmin, or of y(hmin) itself.
  static double brownian_bound(const double x[3], double radius,
                               const std::vector<FixedPartner> &partners,
                               const std::vector<Electrode> &walls, const LoneSettings &s)
  {
    double limit = HUGE_VAL;
    auto consider = [&](double gap, double gamma, double c, double reach, const FixedPartner *p) {
      if (!(c > 0.0) || gap > reach) return;
      const double y = lamperti(radius, p, s, gap, gamma, c, reach);
      const double ymin = lamperti(radius, p, s, s.hmin, gamma, c, reach);
      const double span = std::max(y - ymin, ymin);
      limit = std::min(limit, 0.5 * s.xfrac * span * span);
    };
    double gamma, c, reach;
    for (const Electrode &w : walls) {
      normal_resistance(radius, &w, nullptr, s, gamma, c, reach);
      consider(wall_gap(x[w.dim], w.coord, w.side, radius), gamma, c, reach, nullptr);
    }
    for (const FixedPartner &p : partners) {
      normal_resistance(radius, nullptr, &p, s, gamma, c, reach);
      consider(pair_geometry(x, p.x, radius, p.radius).gap, gamma, c, reach, &p);
    }
    return limit;
  }

  // The sub-step's random force (epd_brownian.h) at x.
  static void random_force(const double x[3], double radius,
                           const std::vector<FixedPartner> &partners,
                           const std::vector<Electrode> &walls, const LoneSettings &s,
                           std::uint64_t key, double h, double f[3])
  {
    double self[3], normals[6];
    for (int k = 0; k < 3; k++) self[k] = stokes_resistance(s.viscosity, radius);
    for (const Electrode &w : walls) {
      const double gap = wall_gap(x[w.dim], w.coord, w.side, radius);
      if (s.wall_lubrication && s.wall.acts(radius, gap))
        self[w.dim] += s.wall.resistance(radius, gap);
    }
    counter_normals6(s.seed, s.tag, key, normals);
    for (int k = 0; k < 3; k++) f[k] = brownian_force_scale(s.kT, self[k], h) * normals[k];
    for (const FixedPartner &p : partners) {
      if (!p.lubricated) continue;
      const PairGeometry g = pair_geometry(x, p.x, radius, p.radius);
      if (g.r == 0.0 || !s.lubrication.acts(radius, p.radius, g.gap)) continue;
      const double w =
          brownian_force_scale(s.kT, s.lubrication.resistance(radius, p.radius, g.gap), h) *
          pair_normal(s.seed, s.tag, (std::uint64_t) p.tag, key, 0);
      for (int k = 0; k < 3; k++) f[k] += w * g.n[k];
    }
  }

  // Whether the sub-step from x by d made a Brownian excursion to hmin of a surface (the first
  // drawn), and which (what: partner tag, or -1 - face).
  static bool bridged(const double x[3], const double d[3], double radius,
                      const std::vector<FixedPartner> &partners,
                      const std::vector<Electrode> &walls, const LoneSettings &s, std::uint64_t key,
                      double h, long long &what)
  {
    double gamma, c, reach;
    int slot = 0;
    auto crossed = [&](double g0, double g1, const FixedPartner *partner) {
      const double y0 = lamperti(radius, partner, s, g0, gamma, c, reach);
      const double y1 = lamperti(radius, partner, s, g1, gamma, c, reach);
      const double ymin = lamperti(radius, partner, s, s.hmin, gamma, c, reach);
      const double p = bridge_crossing(y0, y1, ymin, h);
      return p > 1e-300 && counter_uniform(s.seed, s.tag, key, 16 + slot++) < p;
    };
    const double x1[3] = {x[0] + d[0], x[1] + d[1], x[2] + d[2]};
    for (const Electrode &w : walls) {
      normal_resistance(radius, &w, nullptr, s, gamma, c, reach);
      if (crossed(wall_gap(x[w.dim], w.coord, w.side, radius),
                  wall_gap(x1[w.dim], w.coord, w.side, radius), nullptr)) {
        what = -1 - w.face;
        return true;
      }
    }
    for (const FixedPartner &p : partners) {
      normal_resistance(radius, nullptr, &p, s, gamma, c, reach);
      if (crossed(pair_geometry(x, p.x, radius, p.radius).gap,
                  pair_geometry(x1, p.x, radius, p.radius).gap, &p)) {
        what = p.tag;
        return true;
      }
    }
    return false;
  }

  // Moves the end x + d of a deposition onto the surface `what` (its gap then hmin).
  static void onto_surface(const double x[3], double d[3], double radius,
                           const std::vector<FixedPartner> &partners,
                           const std::vector<Electrode> &walls, double hmin, long long what)
  {
    const double x1[3] = {x[0] + d[0], x[1] + d[1], x[2] + d[2]};
    for (const Electrode &w : walls)
      if (what == -1 - w.face)
        d[w.dim] += w.side * (hmin - wall_gap(x1[w.dim], w.coord, w.side, radius));
    for (const FixedPartner &p : partners) {
      if (what != p.tag) continue;
      const PairGeometry g = pair_geometry(x1, p.x, radius, p.radius);
      for (int k = 0; k < 3; k++) d[k] += (hmin - g.gap) * g.n[k];
    }
  }

  static void system_at(const double x[3], double radius, const double f_const[3],
                        const std::vector<FixedPartner> &partners,
                        const std::vector<Electrode> &walls, const LoneSettings &s, double a[3][3],
                        double g[3])
  {
    const double gamma = stokes_resistance(s.viscosity, radius);
    for (int i = 0; i < 3; i++)
      for (int j = 0; j < 3; j++) a[i][j] = (i == j) ? gamma : 0.0;
    attraction(x, radius, partners, g);
    for (int k = 0; k < 3; k++) g[k] += f_const[k];
    for (const Electrode &w : walls) {
      const double gap = wall_gap(x[w.dim], w.coord, w.side, radius);
      if (s.wall_lubrication && s.wall.acts(radius, gap))
        a[w.dim][w.dim] += s.wall.resistance(radius, gap);
    }
    for (const FixedPartner &p : partners) {
      if (!p.lubricated) continue;
      const PairGeometry g = pair_geometry(x, p.x, radius, p.radius);
      if (g.r == 0.0 || !s.lubrication.acts(radius, p.radius, g.gap)) continue;
      const double beta = s.lubrication.resistance(radius, p.radius, g.gap);
      for (int i = 0; i < 3; i++)
        for (int j = 0; j < 3; j++) a[i][j] += beta * g.n[i] * g.n[j];
    }
  }

  static double bound(const double x[3], const double v[3], const double vterm[3], double radius,
                      const std::vector<FixedPartner> &partners,
                      const std::vector<Electrode> &walls, const LoneSettings &s)
  {
    double limit = HUGE_VAL;
    for (const Electrode &w : walls) {
      const double gap = wall_gap(x[w.dim], w.coord, w.side, radius);
      const double closing = std::max({0.0, -w.side * v[w.dim], -w.side * vterm[w.dim]});
      limit = std::min(
          limit, gap_step_bound(s.xfrac, gap, s.wall.cutoff_factor * radius, s.hmin, closing));
    }
    for (const FixedPartner &p : partners) {
      const double del[3] = {x[0] - p.x[0], x[1] - p.x[1], x[2] - p.x[2]};
      const double r = std::sqrt(del[0] * del[0] + del[1] * del[1] + del[2] * del[2]);
      if (r == 0.0) continue;
      const double gap = surface_gap(r, radius, p.radius);
      double now = 0.0, term = 0.0;
      for (int k = 0; k < 3; k++) {
        now += v[k] * del[k] / r;
        term += vterm[k] * del[k] / r;
      }
      const double cutoff = s.lubrication.cutoff_factor * std::max(radius, p.radius);
      limit = std::min(limit,
                       gap_step_bound(s.xfrac, gap, cutoff, s.hmin, std::max({0.0, -now, -term})));
    }
    return limit;
  }

  static void locate_event(const double x[3], const double d[3], double radius,
                           const std::vector<FixedPartner> &partners,
                           const std::vector<Electrode> &walls, double hmin, double &first,
                           long long &what)
  {
    auto consider = [&](double g0, double g1, long long who) {
      if (g1 > hmin) return;
      const double frac = (g0 > hmin && g0 > g1) ? (g0 - hmin) / (g0 - g1) : 0.0;
      if (frac < first) {
        first = frac;
        what = who;
      }
    };
    for (const Electrode &w : walls) {
      const double g0 = wall_gap(x[w.dim], w.coord, w.side, radius);
      consider(g0, g0 + w.side * d[w.dim], -1 - w.face);
    }
    for (const FixedPartner &p : partners) {
      double r0 = 0.0, r1 = 0.0;
      for (int k = 0; k < 3; k++) {
        const double del = x[k] - p.x[k];
        r0 += del * del;
        r1 += (del + d[k]) * (del + d[k]);
      }
      consider(surface_gap(std::sqrt(r0), radius, p.radius),
               surface_gap(std::sqrt(r1), radius, p.radius), p.tag);
    }
  }
};

}    // namespace epd

#endif
