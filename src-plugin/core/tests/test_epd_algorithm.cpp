// Unit tests of the host-independent integrator algorithm (epd_step_solver.h,
// epd_lone_approach.h) on a one-rank serial host, against closed forms: the counterpart of
// OpenMM's reference platform, checked without LAMMPS.
// Prints one line per check and a closing "N passed, N failed" line; exit code 1 on failure.

#include "epd_lone_approach.h"
#include "epd_physics.h"
#include "epd_brownian.h"
#include "epd_step_solver.h"
#include "checks.h"
#include "serial_host.h"

#include <cmath>
#include <cstdio>
#include <string>
#include <vector>

namespace {

using epd_test::check_close;
using epd_test::check_true;

using epd_test::SerialHost;

constexpr double mu = 1e-3, hmin = 4e-10;

// A small scene of free atoms for the solver: overdamped (mass 0), Stokes resistance only.
struct Scene {
  int n;
  std::vector<double> radius;
  std::vector<std::vector<double>> v0, f, vout, dx;
  std::vector<double *> pv0, pf, pvout, pdx;
  std::vector<epd::ExponentialStep> steps;
  std::vector<unsigned char> free_flag, constrained;
  std::vector<epd::Coupling> couplings;
  std::vector<epd::Contact> contacts;
  std::vector<epd::tag_t> tags;

  explicit Scene(std::vector<double> r) : n((int) r.size()), radius(r)
  {
    v0.assign(n, std::vector<double>(3, 0.0));
    f = vout = dx = v0;
    for (int i = 0; i < n; i++) {
      const double g = epd::stokes_resistance(mu, radius[i]);
      const double a[3][3] = {{g, 0, 0}, {0, g, 0}, {0, 0, g}};
      steps.emplace_back(a, 0.0);
    }
    free_flag.assign(n, 1);
  }

  void solve(double dt, epd::LinearSolver method = epd::LinearSolver::Minres)
  {
    pv0.clear(), pf.clear(), pvout.clear(), pdx.clear();
    for (int i = 0; i < n; i++) {
      pv0.push_back(v0[i].data());
      pf.push_back(f[i].data());
      pvout.push_back(vout[i].data());
      pdx.push_back(dx[i].data());
      steps[i].set_step(dt);
    }
    SerialHost host;
    epd::StepSolver solver;
    solver.method = method;
    tags.resize(n);
    for (int i = 0; i < n; i++) tags[i] = i + 1;
    solver.tag = tags.data();
    solver.advance(host, n, n, dt, steps, free_flag.data(), pv0.data(), pf.data(), couplings,
                   contacts, pvout.data(), pdx.data(), constrained);
    iterations = solver.iterations;
    residual = solver.residual;
  }
  int iterations = 0;
  double residual = 0.0;
};

epd::Contact pair_contact(int i, int j, double adhesion)
{
  epd::Contact c;
  c.i = i;
  c.j = j;
  c.kind = epd::ContactKind::Pair;
  c.n[1] = c.na[1] = 1.0;    // j below i along y
  c.adhesion = adhesion;
  c.touching = true;
  return c;
}

// A pair contact as the integrator holds it: on both atoms, the copy on j mirrored.
void add_pair_contact(std::vector<epd::Contact> &contacts, const epd::Contact &c)
{
  contacts.push_back(c);
  epd::Contact m = c;
  m.i = c.j;
  m.j = c.i;
  for (int d = 0; d < 3; d++) m.n[d] = -c.n[d], m.na[d] = -c.na[d];
  m.mirror = true;
  contacts.push_back(m);
}

void test_held_doublet()
{
  const double r1 = 2e-6, r2 = 7e-6, vinf = 6.9e-8, F = 3e-7;
  // Field forces giving each the same terminal velocity (Eq 7) plus their mutual attraction
  // along -n on 1 and +n on 2, held by the contact that cancels it.
  Scene s({r1, r2});
  const double g1 = epd::stokes_resistance(mu, r1), g2 = epd::stokes_resistance(mu, r2);
  s.f[0] = {-g1 * vinf, -F, 0.0};
  s.f[1] = {-g2 * vinf, +F, 0.0};
  add_pair_contact(s.contacts, pair_contact(0, 1, F));
  s.solve(1.0);
  check_close("held doublet: v1 = v_inf", s.vout[0][0], -vinf, 1e-12, false);
  check_close("held doublet: v2 = v_inf", s.vout[1][0], -vinf, 1e-12, false);
  check_close("held doublet: no normal motion 1", s.vout[0][1], 0.0, 1e-20, true);
  check_close("held doublet: no normal motion 2", s.vout[1][1], 0.0, 1e-20, true);
  check_true("held doublet: both constrained", s.constrained[0] && s.constrained[1]);
  check_close("held doublet: dx = dt v", s.dx[0][0], -vinf * 1.0, 1e-12, false);
  check_close("held doublet: net contact force 0 (attraction cancelled)", s.contacts[0].lambda, 0.0,
              1e-20, true);

  // No field: at rest exactly.
  Scene r({r1, r2});
  r.f[0] = {0.0, -F, 0.0};
  r.f[1] = {0.0, +F, 0.0};
  add_pair_contact(r.contacts, pair_contact(0, 1, F));
  r.solve(10.0);
  const double vmax = std::max({std::fabs(r.vout[0][0]), std::fabs(r.vout[0][1]),
                                std::fabs(r.vout[1][0]), std::fabs(r.vout[1][1])});
  check_close("held doublet, no field: at rest", vmax, 0.0, 1e-22, true);

  // A push along the normal is taken by the contact: equal velocities, the Stokes-weighted
  // mean of the free velocities F_i / gamma_i.
  Scene p({r1, r2});
  p.f[0] = {0.0, -1e-14, 0.0};    // pushed into its partner
  add_pair_contact(p.contacts, pair_contact(0, 1, 0.0));
  p.solve(1.0);
  check_close("pushed doublet: common velocity", p.vout[0][1], -1e-14 / (g1 + g2), 1e-12, false);
  check_close("pushed doublet: partner follows", p.vout[1][1], -1e-14 / (g1 + g2), 1e-12, false);
  check_close("pushed doublet: contact force", p.contacts[0].lambda, 1e-14 * g2 / (g1 + g2), 1e-12,
              false);
}

void test_release_and_capture()
{
  const double r1 = 3e-6, r2 = 5e-6;
  const double g1 = epd::stokes_resistance(mu, r1), g2 = epd::stokes_resistance(mu, r2);
  // Pulled apart harder than the adhesion: the contact releases, both move freely.
  Scene s({r1, r2});
  s.f[0] = {0.0, +2e-12, 0.0};
  add_pair_contact(s.contacts, pair_contact(0, 1, 1e-12));
  s.solve(1.0);
  check_true("released contact", !s.contacts[0].active);
  check_close("released: v1 = F/gamma1", s.vout[0][1], 2e-12 / g1, 1e-12, false);
  check_close("released: v2 = 0", s.vout[1][1], 0.0, 1e-30, true);

  // A candidate closing faster than its gap allows becomes active and ends the step at hmin.
  Scene c({r1, r2});
  c.f[0] = {0.0, -1e-12, 0.0};
  epd::Contact cand = pair_contact(0, 1, 0.0);
  cand.touching = false;
  cand.closing = -5e-9;    // gap 5 nm + hmin: may close by 5 nm this step
  add_pair_contact(c.contacts, cand);
  c.solve(1.0);
  check_true("capture: contact activated", c.contacts[0].active);
  check_close("capture: closes exactly to hmin", c.dx[0][1] - c.dx[1][1], -5e-9, 1e-10, false);
  check_close("capture: momentum-like sum kept (Stokes)", g1 * c.vout[0][1] + g2 * c.vout[1][1],
              -1e-12, 1e-12, false);
}

void test_wall_contact_and_coupling()
{
  const double r = 4e-6, F = 2e-14;
  const double g = epd::stokes_resistance(mu, r);
  // Pressed onto the electrode (lo face, normal +x) and pushed sideways: slides, no normal
  // motion, the wall takes the normal force.
  Scene s({r});
  s.f[0] = {-F, 0.5 * F, 0.0};
  epd::Contact w;
  w.i = 0;
  w.kind = epd::ContactKind::Wall;
  w.n[0] = w.na[0] = 1.0;
  w.touching = true;
  s.contacts.push_back(w);
  s.solve(1.0);
  check_close("wall contact: no normal motion (1e-14 of F/gamma)", s.vout[0][0], 0.0, 1e-14 * F / g,
              true);
  check_close("wall contact: slides freely", s.vout[0][1], 0.5 * F / g, 1e-12, false);
  check_close("wall contact: normal force", s.contacts[0].lambda, F, 1e-12, false);

  // Lubrication coupling of two spheres along x (no contacts): the 2x2 closed form.
  const double r1 = 2e-6, r2 = 6e-6, beta = 5e-6;
  Scene c({r1, r2});
  const double g1 = epd::stokes_resistance(mu, r1), g2 = epd::stokes_resistance(mu, r2);
  for (int i = 0; i < 2; i++) {
    const double a[3][3] = {{(i ? g2 : g1) + beta, 0, 0}, {0, i ? g2 : g1, 0}, {0, 0, i ? g2 : g1}};
    c.steps[i] = epd::ExponentialStep(a, 0.0);
  }
  c.couplings.push_back({0, 1, beta, {1.0, 0.0, 0.0}});
  c.couplings.push_back({1, 0, beta, {-1.0, 0.0, 0.0}});
  c.f[0] = {1e-13, 0, 0};
  c.f[1] = {-3e-13, 0, 0};
  c.solve(1.0);
  // (g1 + b) v1 - b v2 = F1, -b v1 + (g2 + b) v2 = F2
  const double det = (g1 + beta) * (g2 + beta) - beta * beta;
  const double v1 = ((g2 + beta) * 1e-13 + beta * -3e-13) / det;
  const double v2 = (beta * 1e-13 + (g1 + beta) * -3e-13) / det;
  check_close("lubrication coupling: v1", c.vout[0][0], v1, 1e-11, false);
  check_close("lubrication coupling: v2", c.vout[1][0], v2, 1e-11, false);
}

// One rank whose ghosts are periodic images of its local atoms (ghost nlocal + k is a copy of
// local atom owner[k]), counting its exchanges.
class ImageHost : public epd::SolverHost {
 public:
  int nlocal = 0;
  std::vector<int> owner;
  int forwards = 0;
  void forward(double *values, int width) override
  {
    forwards++;
    for (size_t k = 0; k < owner.size(); k++)
      for (int d = 0; d < width; d++)
        values[width * (nlocal + k) + d] = values[width * owner[k] + d];
  }
  void sum(double *, int) override {}
  void sum_integers(std::int64_t *, int) override {}
};

// Two lubricated spheres pressed into contact across a periodic boundary see each other as
// ghost images. With the atom IDs the solve reads the owners' entries and exchanges nothing;
// without them it exchanges; both give the bits of the same pair seen directly.
void test_periodic_images()
{
  const double radius[2] = {2e-6, 6e-6}, beta = 5e-6;
  auto solve = [&](bool across, const epd::tag_t *tag, std::vector<double> &out) {
    const int nlocal = 2;
    ImageHost host;
    host.nlocal = nlocal;
    if (across) host.owner = {1, 0};    // ghost 2 is atom 1, ghost 3 atom 0
    std::vector<epd::ExponentialStep> steps;
    for (int i = 0; i < nlocal; i++) {
      const double g = epd::stokes_resistance(mu, radius[i]);
      const double a[3][3] = {{g + beta, 0, 0}, {0, g, 0}, {0, 0, g}};
      steps.emplace_back(a, 0.0);
      steps.back().set_step(1.0);
    }
    double v0[2][3] = {}, f[2][3] = {{1e-13, -1e-14, 0.0}, {-3e-13, 0.0, 0.0}}, v[2][3], dx[2][3];
    double *pv0[2] = {v0[0], v0[1]}, *pf[2] = {f[0], f[1]}, *pv[2] = {v[0], v[1]};
    double *pdx[2] = {dx[0], dx[1]};
    const int partner[2] = {across ? 2 : 1, across ? 3 : 0};
    std::vector<epd::Coupling> couplings = {{0, partner[0], beta, {1.0, 0.0, 0.0}},
                                            {1, partner[1], beta, {-1.0, 0.0, 0.0}}};
    std::vector<epd::Contact> contacts;
    add_pair_contact(contacts, pair_contact(0, partner[0], 0.0));
    contacts[1].i = 1;
    contacts[1].j = partner[1];
    const unsigned char is_free[2] = {1, 1};
    std::vector<unsigned char> constrained;
    epd::StepSolver solver;
    solver.tag = tag;
    solver.advance(host, nlocal, across ? 4 : 2, 1.0, steps, is_free, pv0, pf, couplings, contacts,
                   pv, pdx, constrained);
    out.assign(&v[0][0], &v[0][0] + 6);
    out.insert(out.end(), &dx[0][0], &dx[0][0] + 6);
    return host.forwards;
  };
  const epd::tag_t tags[4] = {1, 2, 2, 1};
  std::vector<double> direct, local, exchanged;
  solve(false, tags, direct);
  check_true("periodic images: pushed along -y", direct[1] < 0.0);
  check_close("periodic images: the pair is held", direct[4], direct[1], 1e-10, false);
  check_true("periodic images: no exchange with the IDs", solve(true, tags, local) == 0);
  check_true("periodic images: exchanged without the IDs", solve(true, nullptr, exchanged) > 0);
  check_true("periodic images: owners' entries give the same bits", local == direct);
  check_true("periodic images: the exchange gives the same bits", exchanged == direct);
}

// The direct solve (gathered, sparse LU) against MINRES on a random deposit: 60 spheres of radii
// 1-6 um on the electrode and on each other (a connected network of held pair and wall contacts,
// with lubricated pairs between the others), pushed by random forces: the same velocities and
// contact forces to 1e-9 of their scale. Then a redundant pair of rows (an electrode contact and a
// fixed partner along the same normal): the normal velocity is held, the two forces share the load.
void test_direct_solver()
{
  const int n = 60;
  std::vector<double> radius(n);
  std::uint64_t state = 12345;
  auto uniform = [&]() {
    state = state * 6364136223846793005ull + 1442695040888963407ull;
    return (double) (state >> 11) * (1.0 / 9007199254740992.0);
  };
  for (double &r : radius) r = 1e-6 + 5e-6 * uniform();
  auto build = [&](Scene &s) {
    state = 999;
    for (int i = 0; i < n; i++) {
      const double g = epd::stokes_resistance(mu, radius[i]);
      for (int d = 0; d < 3; d++) s.f[i][d] = g * 7e-8 * (2.0 * uniform() - 1.0);
      if (i % 3 == 0) {    // on the electrode, pressed on
        epd::Contact w;
        w.i = i;
        w.kind = epd::ContactKind::Wall;
        w.n[0] = w.na[0] = 1.0;
        w.touching = true;
        w.adhesion = 1e3 * g * 7e-8;
        s.contacts.push_back(w);
      }
      for (int j : {i - 1, i - 7}) {    // a chain and cross links: loops of contacts
        if (j < 0) continue;
        double nrm[3] = {2.0 * uniform() - 1.0, 2.0 * uniform() - 1.0, 2.0 * uniform() - 1.0};
        const double len = std::sqrt(nrm[0] * nrm[0] + nrm[1] * nrm[1] + nrm[2] * nrm[2]);
        epd::Contact c = pair_contact(i, j, 1e3 * g * 7e-8);
        for (int d = 0; d < 3; d++) c.n[d] = c.na[d] = nrm[d] / len;
        add_pair_contact(s.contacts, c);
      }
      if (i >= 3) {    // a lubricated neighbour that is not touching
        const int j = i - 3;
        const double beta = 50.0 * g * uniform();
        const double nrm[3] = {0.6, 0.0, 0.8};
        s.couplings.push_back({i, j, beta, {nrm[0], nrm[1], nrm[2]}});
        s.couplings.push_back({j, i, beta, {-nrm[0], -nrm[1], -nrm[2]}});
      }
    }
    // the self-resistance: Stokes plus the couplings' self parts
    s.steps.clear();
    for (int i = 0; i < n; i++) {
      const double g = epd::stokes_resistance(mu, radius[i]);
      double a[3][3] = {{g, 0, 0}, {0, g, 0}, {0, 0, g}};
      for (const epd::Coupling &c : s.couplings)
        if (c.i == i)
          for (int d = 0; d < 3; d++)
            for (int e = 0; e < 3; e++) a[d][e] += c.beta * c.n[d] * c.n[e];
      s.steps.emplace_back(a, 0.0);
    }
  };
  Scene iterative(radius), direct(radius);
  build(iterative);
  build(direct);
  iterative.solve(0.1, epd::LinearSolver::Minres);
  direct.solve(0.1, epd::LinearSolver::Direct);
  double dv = 0.0, dl = 0.0, lscale = 0.0;
  for (int i = 0; i < n; i++)
    for (int d = 0; d < 3; d++)
      dv = std::max(dv, std::fabs(direct.vout[i][d] - iterative.vout[i][d]));
  for (size_t k = 0; k < direct.contacts.size(); k++) {
    dl = std::max(dl, std::fabs(direct.contacts[k].lambda - iterative.contacts[k].lambda));
    lscale = std::max(lscale, std::fabs(iterative.contacts[k].lambda));
  }
  check_true("direct solve: MINRES converged (residual <= 1e-12)", iterative.residual <= 1e-12);
  check_true("direct solve: residual <= 1e-12", direct.residual <= 1e-12);
  check_close("direct solve: velocities as MINRES (1e-9 v_inf)", dv, 0.0, 1e-9 * 7e-8, true);
  check_close("direct solve: contact forces as MINRES (1e-9)", dl / lscale, 0.0, 1e-9, true);
  bool mirrors = true;
  for (size_t k = 0; k + 1 < direct.contacts.size(); k++)
    if (direct.contacts[k + 1].mirror)
      mirrors = mirrors && direct.contacts[k + 1].lambda == direct.contacts[k].lambda;
  check_true("direct solve: a pair's two copies carry the same force", mirrors);

  // Redundant rows: pressed onto the electrode and onto a fixed partner below it.
  const double r = 3e-6, F = 2e-13;
  Scene red({r, r});
  red.free_flag[1] = 0;    // the fixed partner
  red.f[0] = {-F, 1e-14, 0.0};
  epd::Contact w;
  w.i = 0;
  w.kind = epd::ContactKind::Wall;
  w.n[0] = w.na[0] = 1.0;
  w.touching = true;
  epd::Contact fixed = w;
  fixed.kind = epd::ContactKind::Fixed;
  fixed.j = 1;
  red.contacts = {w, fixed};
  red.solve(1.0, epd::LinearSolver::Direct);
  const double g = epd::stokes_resistance(mu, r);
  check_close("direct, redundant rows: normal velocity held", red.vout[0][0], 0.0, 1e-6 * F / g,
              true);
  check_close("direct, redundant rows: tangential velocity free", red.vout[0][1], 1e-14 / g, 1e-9,
              false);
  check_close("direct, redundant rows: the load shared",
              red.contacts[0].lambda + red.contacts[1].lambda, F, 1e-12, false);
}

void test_lone_approach()
{
  // Overdamped approach of R = 50 um from h0 = R to hmin = 1e-3 R under the field force
  // (drag + Eq 19): t = [(h0 - h) + R ln(h0/h)] / v_inf.
  const double R = 50e-6, vinf = 6.9e-8, h0 = R, hm = 1e-3 * R;
  const double gamma = epd::stokes_resistance(mu, R);
  epd::LoneSettings s;
  s.viscosity = mu;
  s.wall.viscosity = mu;
  s.wall.gap_floor = hm;
  s.lubrication.viscosity = mu;
  s.hmin = hm;
  const std::vector<epd::Electrode> walls = {{0, 1, 0.0, 0}};
  const double t_ref = ((h0 - hm) + R * std::log(h0 / hm)) / vinf;
  double prev_err = 0.0;
  for (double xfrac : {0.02, 0.01}) {
    s.xfrac = xfrac;
    const double x0[3] = {R + h0, 0, 0}, v0[3] = {-vinf / 2, 0, 0};
    const double f[3] = {-gamma * vinf, 0, 0};
    const epd::LoneResult res =
        epd::LoneApproach().integrate(x0, v0, R, 0.0, f, {}, walls, s, 2.0 * t_ref);
    check_true("lone approach deposits (xfrac " + std::to_string(xfrac) + ")", res.deposited);
    check_true("lone approach touched the electrode xlo", res.touched == -1);
    check_close("lone approach: gap hmin at the event", R + h0 + res.dx[0] - R, hm, 1e-9, false);
    const double err = std::fabs(res.event_time / t_ref - 1.0);
    check_close("lone approach time vs closed form (xfrac " + std::to_string(xfrac) + ")",
                res.event_time, t_ref, 2e-4, false);
    if (prev_err > 0.0) check_true("lone approach: second order", prev_err / err > 3.0);
    prev_err = err;
  }
}

}    // namespace

// Elastic contacts (restitution 1, Brownian particles without adhesion): the overshoot is
// reflected. A sphere at gap h0 driven into the electrode by F over dt would end at
// h0 - F dt / g; it ends at 2 hmin - (h0 - F dt / g), with the wall force 2 (F - g (h0-hmin)/dt).
// A pair of unequal spheres driven together: the same along the line of centres, and the
// Stokes-weighted centre moves as without the contact (internal impulse).
void test_elastic_rebound()
{
  const double r = 1e-6, F = 1e-12, dt = 1e-3, h0 = 2e-9;
  const double g = epd::stokes_resistance(mu, r);
  Scene s({r});
  s.f[0] = {-F, 0.0, 0.0};
  epd::Contact w;
  w.i = 0;
  w.kind = epd::ContactKind::Wall;
  w.n[0] = w.na[0] = 1.0;
  w.closing = hmin - h0;
  w.restitution = 1.0;
  s.contacts.push_back(w);
  s.solve(dt);
  const double free_end = h0 - F * dt / g;
  check_close("elastic wall: reflected gap", h0 + s.dx[0][0], 2.0 * hmin - free_end, 1e-9, false);
  check_true("elastic wall: not left active", !s.contacts[0].active);
  check_close("elastic wall: rebound force", s.contacts[0].rebound,
              2.0 * (F - g * (h0 - hmin) / dt), 1e-9, false);

  const double r1 = 1e-6, r2 = 3e-6;
  Scene p({r1, r2});
  const double g1 = epd::stokes_resistance(mu, r1), g2 = epd::stokes_resistance(mu, r2);
  p.f[0] = {0.0, -F, 0.0};    // 0 above 1 along y, pushed together
  p.f[1] = {0.0, 0.5 * F, 0.0};
  epd::Contact c = pair_contact(0, 1, 0.0);
  c.touching = false;
  c.closing = hmin - h0;
  c.restitution = 1.0;
  add_pair_contact(p.contacts, c);
  p.solve(dt);
  const double rel_free = (-F / g1 - 0.5 * F / g2) * dt;    // change of the gap, unconstrained
  check_close("elastic pair: reflected gap", h0 + p.dx[0][1] - p.dx[1][1],
              2.0 * hmin - (h0 + rel_free), 1e-9, false);
  check_close("elastic pair: Stokes-weighted centre as if free",
              (g1 * p.dx[0][1] + g2 * p.dx[1][1]) / (g1 + g2), (-F + 0.5 * F) * dt / (g1 + g2),
              1e-9, false);
}

// The Brownian helpers: the Lamperti coordinate of the electrode gap has dy/dh = 1/sqrt(D_n)
// (finite differences), and the pair deviate is the same from both sides and per image.
void test_brownian_helpers()
{
  const double r = 1e-6, kT = 4.1e-21;
  const double g = epd::stokes_resistance(mu, r), c = g * r;
  for (double h : {1e-9, 1e-7, 5e-7}) {
    const double dh = 1e-6 * h;
    const double dydh =
        (epd::gap_lamperti(h + dh, g, c, r, kT) - epd::gap_lamperti(h - dh, g, c, r, kT)) /
        (2.0 * dh);
    check_close("Lamperti slope at h = " + std::to_string(h), dydh, std::sqrt((g + c / h) / kT),
                1e-6, false);
  }
  check_close("Lamperti beyond the reach",
              epd::gap_lamperti(2 * r, g, c, r, kT) - epd::gap_lamperti(r, g, c, r, kT),
              std::sqrt(g / kT) * r, 1e-12, false);
  const double del[3] = {-3e-6, 1e-6, 0.0}, minus[3] = {3e-6, -1e-6, 0.0};
  const double period[3] = {5e-6, 0.0, 0.0};
  const std::uint64_t ka = epd::pair_image_key(del, period, true);
  const std::uint64_t kb = epd::pair_image_key(minus, period, false);
  check_true("pair image key: the same from both sides", ka == kb);
  const double other[3] = {2e-6, 1e-6, 0.0};
  check_true("pair image key: another image differs",
             ka != epd::pair_image_key(other, period, true));
  check_true("pair deviate: symmetric",
             epd::pair_normal(7, 3, 9, 11, ka) == epd::pair_normal(7, 9, 3, 11, kb));
}

int main()
{
  test_elastic_rebound();
  test_brownian_helpers();
  test_held_doublet();
  test_release_and_capture();
  test_wall_contact_and_coupling();
  test_lone_approach();
  test_periodic_images();
  test_direct_solver();
  return epd_test::summary();
}
