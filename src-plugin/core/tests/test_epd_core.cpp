// Unit tests of the host-independent EPD physics core against closed forms of the paper.
// Prints one line per check and a closing "N passed, N failed" line; exit code 1 on failure.

#include "epd_physics.h"
#include "epd_brownian.h"
#include "epd_integrator.h"
#include "epd_scales.h"

#include <cmath>
#include <cstdio>
#include <functional>
#include <string>
#include <vector>

namespace {

int passed = 0, failed = 0;

void check_close(const std::string &name, double got, double want, double rel_tol)
{
  const double err = std::fabs(got - want) / std::max(std::fabs(want), 1e-300);
  const bool ok = std::isfinite(got) && err <= rel_tol;
  (ok ? passed : failed)++;
  std::printf("%s %s: got %.17g want %.17g rel err %.3g (tol %.1g)\n", ok ? "PASS" : "FAIL",
              name.c_str(), got, want, err, rel_tol);
}

void check_true(const std::string &name, bool cond)
{
  (cond ? passed : failed)++;
  std::printf("%s %s\n", cond ? "PASS" : "FAIL", name.c_str());
}

constexpr double pi = 3.14159265358979323846;
constexpr double eps0 = 8.8541878128e-12;

// Paper's example settings (section 2.3).
constexpr double mu = 1e-3, eps_r = 78.0, zeta = 1e-3, efield = 100.0;
constexpr double rho_p = 2500.0, rho_f = 1000.0, hamaker = 5e-20;

double homogeneous_mass(double r)
{
  return rho_p * 4.0 / 3.0 * pi * r * r * r;
}

void test_single_particle()
{
  // Eq 7 and the Smoluchowski velocity (Eq 3): q E = 6 pi mu R v_inf.
  for (double r : {1e-6, 5e-6, 50e-6}) {
    const double q = epd::effective_charge(r, eps_r, zeta, 0.0);
    check_close("Eq 7 q_eff R=" + std::to_string(r), q, 6 * pi * r * eps0 * eps_r * zeta, 1e-15);
    const double vinf = epd::mobility(r, eps_r, zeta, mu, 0.0) * efield;
    check_close("Eq 3 force balance R=" + std::to_string(r), q * efield,
                epd::stokes_resistance(mu, r) * vinf, 1e-14);
  }
  check_close("Eq 3 v_inf at paper settings", epd::mobility(1e-6, eps_r, zeta, mu, 0.0) * efield,
              eps0 * eps_r * zeta * efield / mu, 1e-15);
  check_close("Eq 3 v_inf ~ 6.9e-8 m/s", epd::mobility(1e-6, eps_r, zeta, mu, 0.0) * efield, 6.9e-8,
              1e-2);

  // Eq 6 / Eq 4: Henry factor (6 + kR)/(9 + kR); tends to Eq 7 for kR >> 1, to 2/3 for kR -> 0.
  const double r = 2e-6;
  for (double kr : {1e-3, 1.0, 10.0, 1e3, 1e5}) {
    const double kappa = kr / r;
    check_close("Eq 6 factor kR=" + std::to_string(kr),
                epd::effective_charge(r, eps_r, zeta, kappa) /
                    epd::effective_charge(r, eps_r, zeta, 0.0),
                (6 + kr) / (9 + kr), 1e-14);
    check_close("Eq 4 force balance kR=" + std::to_string(kr),
                epd::effective_charge(r, eps_r, zeta, kappa) * efield,
                epd::stokes_resistance(mu, r) * epd::mobility(r, eps_r, zeta, mu, kappa) * efield,
                1e-14);
  }
  check_close("Eq 6 -> Eq 7 at kR = 1e12", epd::effective_charge(r, eps_r, zeta, 1e12 / r),
              epd::effective_charge(r, eps_r, zeta, 0.0), 1e-11);

  // Eq 25 / Table 2: tau0 = 2 (rho_p + rho_f/2) R^2 / (9 mu).
  const double table2[3][2] = {{1e-6, 0.67e-6}, {5e-6, 16.7e-6}, {50e-6, 1.67e-3}};
  for (const auto &row : table2) {
    const double tau = epd::speed_up_time(homogeneous_mass(row[0]), row[0], rho_f, mu);
    check_close("Eq 25 closed form R=" + std::to_string(row[0]), tau,
                2 * (rho_p + rho_f / 2) * row[0] * row[0] / (9 * mu), 1e-14);
    check_close("Table 2 (3 digits) R=" + std::to_string(row[0]), tau, row[1], 5e-3);
  }

  // Eq 13 and the added mass.
  const double rg = 10e-6, m = homogeneous_mass(rg);
  check_close("Eq 13 buoyant mass", epd::buoyant_mass(m, rg, rho_f),
              4.0 / 3.0 * pi * rg * rg * rg * (rho_p - rho_f), 1e-14);
  epd::FieldParameters p;
  p.efield[0] = efield;
  p.zeta = zeta;
  p.viscosity = mu;
  p.rel_permittivity = eps_r;
  p.gravity[2] = -9.81;
  p.fluid_density = rho_f;
  const double v[3] = {1e-7, -2e-7, 3e-7};
  const epd::FieldForces ff = epd::field_forces(p, rg, m, v);
  check_close("field force x", ff.field[0], 6 * pi * rg * eps0 * eps_r * zeta * efield, 1e-14);
  check_close("drag y", ff.drag[1], -6 * pi * mu * rg * v[1], 1e-14);
  check_close("gravity+buoyancy z", ff.gravity[2],
              -9.81 * 4.0 / 3.0 * pi * rg * rg * rg * (rho_p - rho_f), 1e-14);
  check_close("inertia ratio rho_p/(rho_p + rho_f/2)", ff.inertia_ratio,
              rho_p / (rho_p + rho_f / 2), 1e-14);
}

void test_pair_lubrication()
{
  const epd::PairLubrication lub{mu, 1.0, 4e-10};
  // Eq 18 and Eq 8: equal radii give 3 pi mu R^2/(2h), i.e. R/(4h) times the Stokes drag.
  const double r = 20e-6;
  for (double h : {1e-9, 1e-7, 1e-6, 5e-6}) {
    check_close("Eq 8 resistance h=" + std::to_string(h), lub.resistance(r, r, h),
                3 * pi * mu * r * r / (2 * h), 1e-14);
    check_close("Eq 8 ratio R/4h h=" + std::to_string(h),
                lub.resistance(r, r, h) / epd::stokes_resistance(mu, r), r / (4 * h), 1e-14);
  }
  check_close("Eq 18 reduced radius", epd::reduced_radius(1e-6, 3e-6), 1.5e-6, 1e-15);
  check_close("Eq 18 unequal: 6 pi mu (RiRj/(Ri+Rj))^2/h", lub.resistance(1e-6, 3e-6, 1e-8),
              6 * pi * mu * std::pow(3e-12 / 4e-6, 2) / 1e-8, 1e-14);
  // Gap floor: contact and overlap give the resistance at hmin.
  check_close("floor at overlap", lub.resistance(r, r, -3e-6), lub.resistance(r, r, 4e-10), 0.0);
  check_true("finite at h = 0", std::isfinite(lub.resistance(r, r, 0.0)));
  // Eq 20: acts for h <= max(Ri, Rj).
  check_true("acts at the cut-off", lub.acts(1e-6, 3e-6, 3e-6));
  check_true("not beyond the cut-off", !lub.acts(1e-6, 3e-6, 3e-6 * (1 + 1e-12)));
  // Eq 17: F_i = (del/r^2) beta (u_j - u_i).del; a head-on approach is resisted.
  const double del[3] = {3e-6, 4e-6, 0.0}, dv[3] = {-1e-6, 0.0, 2e-6};
  const double rsq = 25e-12;
  const double fpair = lub.force_over_r_vector(1e-6, 3e-6, 1e-6, del, dv, rsq);
  const double beta = lub.resistance(1e-6, 3e-6, 1e-6);
  check_close("Eq 17 projection", fpair, beta * (3e-6 * 1e-6) / rsq, 1e-14);
}

void test_pair_vdw()
{
  const epd::PairVanDerWaals vdw{hamaker, 1.0, 4e-10};
  // Eq 10 for equal radii.
  const double r = 10e-6;
  for (double h : {1e-9, 1e-8, 1e-6, 9e-6}) {
    check_close("Eq 10 equal radii h=" + std::to_string(h), vdw.attraction(r, r, h),
                32 * hamaker * std::pow(r, 6) /
                    (3 * h * h * std::pow(h + 4 * r, 2) * std::pow(h + 2 * r, 3)),
                1e-13);
  }
  // Eq 16 is exactly dU/dh of the Hamaker energy: check by Richardson-extrapolated differences.
  const double radii[4][2] = {{1e-6, 1e-6}, {1e-6, 50e-6}, {30e-6, 7e-6}, {100e-6, 100e-6}};
  for (const auto &rr : radii) {
    for (double h : {1e-9, 3e-8, 1e-7, 1e-6, 2e-5}) {
      const double d = h * 1e-3;
      auto du = [&](double step) {
        return (vdw.energy(rr[0], rr[1], h + step) - vdw.energy(rr[0], rr[1], h - step)) /
               (2 * step);
      };
      const double deriv = (4 * du(d / 2) - du(d)) / 3;
      check_close("F = dU/dh Ri=" + std::to_string(rr[0]) + " Rj=" + std::to_string(rr[1]) +
                      " h=" + std::to_string(h),
                  vdw.attraction(rr[0], rr[1], h), deriv, 1e-6);
    }
  }
  // Near contact, the Derjaguin limit F = A Reff/(6 h^2), Reff = RiRj/(Ri+Rj).
  const double ri = 20e-6, rj = 5e-6, h = 1e-10 * 20;
  const double derjaguin = hamaker * ri * rj / ((ri + rj) * 6 * h * h);
  check_close("Derjaguin limit of Eq 16", vdw.attraction(ri, rj, h), derjaguin, 1e-3);
  // Below the floor: constant force, energy continued linearly (F = dU/dh still holds).
  check_close("force floor", vdw.attraction(ri, rj, -1e-6), vdw.attraction(ri, rj, 4e-10), 0.0);
  check_close("energy continuation", vdw.energy(ri, rj, -1e-9),
              vdw.energy(ri, rj, 4e-10) - vdw.attraction(ri, rj, 4e-10) * (4e-10 + 1e-9), 1e-14);
  check_true("energy is negative (attractive)", vdw.energy(ri, rj, 1e-8) < 0.0);
}

void test_pair_double_layer()
{
  // Equal radii, moderate kappa R: q times Eq 11, F = -dU/dh (central difference), Eq 12 limit.
  const double r = 1e-6, k = 1e8;
  const epd::PairDoubleLayer dl{zeta, eps_r, k, 1.0, 4e-10};
  const double q = epd::effective_charge(r, eps_r, zeta, k);
  for (double h : {1e-9, 1e-8, 5e-8}) {
    const double rr = 2 * r + h;
    const double screen = std::exp(k * r) / (1 + k * r);
    const double u11 = q * q / (4 * pi * eps0 * eps_r) * screen * screen * std::exp(-k * rr) / rr;
    check_close("Eq 11 energy kappa h=" + std::to_string(k * h), dl.energy(r, r, h), u11, 1e-12);
    const double d = 1e-4 / k;
    check_close("F = -dU/dh kappa h=" + std::to_string(k * h), dl.repulsion(r, r, h),
                -(dl.energy(r, r, h + d) - dl.energy(r, r, h - d)) / (2 * d), 1e-7);
    const double eq12 = q * q / (4 * pi * eps0 * eps_r) *
                        std::pow(screen * (1 + k * r) / (k * r), 2) * (1 + k * rr) *
                        std::exp(-k * rr) / (rr * rr);
    check_close("Eq 12 limit kappa h=" + std::to_string(k * h), dl.repulsion(r, r, h),
                eq12 * std::pow(k * r / (1 + k * r), 2), 1e-12);
  }
  // kappa R = 1e4 .. 1e5: finite, positive, Table 1's xi2 asymptotics, symmetric, floored.
  const epd::PairDoubleLayer thin{zeta, eps_r, 1e9, 1.0, 4e-10};
  for (double rad : {1e-5, 1e-4}) {
    const double h = 1e-9;
    const double f = thin.repulsion(rad, rad, h);
    const double drag = epd::stokes_resistance(mu, rad) * eps0 * eps_r * zeta * efield / mu;
    const double xi2 = 3 * zeta * std::exp(-1e9 * h) / (2 * efield * 1e9 * rad * (h + 2 * rad));
    check_close("xi2 asymptotics kappa R=" + std::to_string(1e9 * rad), f / drag, xi2,
                10 / (1e9 * rad));
    check_true("finite energy kappa R=" + std::to_string(1e9 * rad),
               std::isfinite(thin.energy(rad, rad, -1e-6)) && thin.energy(rad, rad, -1e-6) > 0);
  }
  check_close("symmetric in Ri, Rj", thin.repulsion(1e-6, 3e-5, 2e-9),
              thin.repulsion(3e-5, 1e-6, 2e-9), 1e-15);
  check_true("held below hmin",
             thin.repulsion(1e-5, 1e-5, -1e-7) == thin.repulsion(1e-5, 1e-5, 4e-10));
  check_true("attraction is minus the repulsion",
             thin.attraction(1e-5, 2e-5, 1e-9) == -thin.repulsion(1e-5, 2e-5, 1e-9));
  check_true("zero far beyond the Debye length", thin.repulsion(1e-5, 1e-5, 1e-5) == 0.0);
}

void test_wall_lubrication()
{
  const epd::WallLubrication wall{mu, 1.0, 4e-10};
  const double r = 5e-6;
  for (double h : {1e-9, 1e-7, 5e-6}) {
    check_close("Eq 19 resistance h=" + std::to_string(h), wall.resistance(r, h),
                6 * pi * mu * r * r / h, 1e-14);
    check_close("Eq 19 ratio to Stokes R/h", wall.resistance(r, h) / epd::stokes_resistance(mu, r),
                r / h, 1e-14);
  }
  check_true("Eq 21 acts at h = R", wall.acts(r, r));
  check_true("Eq 21 not beyond R", !wall.acts(r, r * (1 + 1e-12)));
  check_close("wall floor", wall.resistance(r, -r), wall.resistance(r, 4e-10), 0.0);
}

// The accurate laws (epd_resistance.h) against tabulated exact values.
void test_accurate_wall()
{
  // Brenner (1961), Table 1: lambda at a = acosh(d/R), d the centre-wall distance.
  const double table[][2] = {{0.5, 9.2518}, {1.0, 3.0361}, {1.5, 1.8375},
                             {2.0, 1.4129}, {2.5, 1.2220}, {3.0, 1.1252}};
  for (const auto &row : table)
    check_close("Brenner 1961 Table 1 a=" + std::to_string(row[0]),
                epd::wall_drag_factor(std::cosh(row[0]) - 1.0), row[1], 5e-5);
  // The issue's figures: 1 + R/h is 6.3 % low at h/R = 0.4 and 0.9 % at 0.01.
  check_close("1 + R/h low at h/R = 0.4", 1.0 - 3.5 / epd::wall_drag_factor(0.4), 0.063, 0.01);
  check_close("1 + R/h low at h/R = 0.01", 1.0 - 101.0 / epd::wall_drag_factor(0.01), 0.0088, 0.01);
  // Near contact: Cox & Brenner (1967); continuous where the series hands over.
  check_close("Cox-Brenner at h/R = 1e-4", epd::wall_drag_factor(1e-4),
              1e4 + 0.2 * std::log(1e4) + 0.971264, 1e-7);
  const double below = epd::wall_drag_factor(epd::kWallSeriesFrom * (1 - 1e-12));
  const double above = epd::wall_drag_factor(epd::kWallSeriesFrom);
  check_close("continuous at the series' start", below, above, 1e-10);
  const epd::WallLubrication paper{mu, 1.0, 4e-10};
  epd::WallLubrication exact = paper;
  exact.model = epd::ResistanceModel::accurate;
  const double r = 5e-6;
  for (double h : {1e-9, 1e-7, 2e-6})
    check_close("accurate wall = 6 pi mu R (lambda - 1) h=" + std::to_string(h),
                exact.resistance(r, h),
                epd::stokes_resistance(mu, r) * (epd::wall_drag_factor(h / r) - 1.0), 1e-14);
  check_close("accurate wall floor", exact.resistance(r, -r), exact.resistance(r, 4e-10), 0.0);
  check_close("accurate wall -> paper at contact", exact.resistance(r, 4e-10),
              paper.resistance(r, 4e-10), 2e-4);
  // Lamperti coordinate: the paper's law unchanged; the quadrature against Simpson's rule.
  const double gamma = epd::stokes_resistance(mu, r), kT = 4e-21;
  check_true("paper Lamperti unchanged",
             epd::wall_lamperti(paper, r, 1e-7, gamma, gamma * r, r, kT) ==
                 epd::gap_lamperti(1e-7, gamma, gamma * r, r, kT));
  for (double h : {1e-8, 1e-6, 8e-6}) {
    const double top = std::sqrt(std::min(h, r));
    const int n = 20000;
    double simpson = 0.0;
    for (int k = 0; k <= n; k++) {
      const double u = top * k / n, wk = (k == 0 || k == n) ? 1 : (k % 2 ? 4 : 2);
      simpson += wk * 2.0 * u * std::sqrt(gamma + exact.resistance(r, u * u));
    }
    simpson *= top / (3.0 * n);
    if (h > r) simpson += std::sqrt(gamma) * (h - r);
    check_close("accurate Lamperti h=" + std::to_string(h),
                epd::wall_lamperti(exact, r, h, gamma, gamma * r, r, kT), simpson / std::sqrt(kT),
                1e-6);
  }
}

void test_accurate_pair()
{
  // Jeffrey & Onishi (1984), equal spheres: A11X = 0.9954, A12X = -0.3502.
  const epd::JeffreyOnishiXA &xa = epd::JeffreyOnishiXA::instance();
  check_close("J&O A11X(1)", xa.a11(1.0, 1), 0.9954, 1e-4);
  check_close("J&O A12X(1)", xa.a12(1.0), -0.3502, 2e-4);
  check_close("A22X(1) = A11X(1)", xa.a11(1.0, 2), xa.a11(1.0, 1), 1e-14);
  check_close("constant table", epd::PairResistanceConstant::at(0.3),
              epd::PairResistanceConstant::exact(0.3), 1e-4);
  // Exact X11A, X12A (Lamb's method, Wilson 2013; tabulated by Townsend 2023 in
  // Pecnut/stokesian-dynamics, scalars_general_resistance_midfield.txt) at s' = 2 + xi, in the
  // relative resistance under equal and opposite forces less the Stokes drags in series, in units
  // of 6 pi mu a_large: det A/(A11 + A22 + 2 A12) - lam/(1+lam).
  struct Row {
    double lam, s, x11, x12, x22, tol;
  };
  const Row rows[] = {{1.0, 2.025, 11.8308730, -11.1842820, 11.8308730, 5e-4},
                      {1.0, 2.05, 6.67965088, -6.03161686, 6.67965088, 1.5e-3},
                      {1.0, 2.1, 4.03209762, -3.38119748, 4.03209762, 5e-3},
                      {0.1, 2.025, 1.73970049, -0.743612511, 7.47673098, 2e-3},
                      {0.1, 2.05, 1.42430903, -0.428621034, 4.33118215, 1e-2}};
  for (const Row &w : rows) {
    const double a11 = w.x11, a22 = w.lam * w.x22, a12 = w.x12;
    const double beta = (a11 * a22 - a12 * a12) / (a11 + a22 + 2 * a12) - w.lam / (1 + w.lam);
    const double big = 2e-6, small = w.lam * big, h = (w.s - 2.0) * 0.5 * (big + small);
    epd::PairLubrication lub{mu, 1.0, 4e-10};
    lub.model = epd::ResistanceModel::accurate;
    check_close("J&O pair vs exact lam=" + std::to_string(w.lam) + " s'=" + std::to_string(w.s),
                lub.resistance(big, small, h), epd::stokes_resistance(mu, big) * beta, w.tol);
  }
  epd::PairLubrication lub{mu, 1.0, 4e-10};
  const epd::PairLubrication paper = lub;
  lub.model = epd::ResistanceModel::accurate;
  const double ri = 1e-6, rj = 3e-6;
  for (double h : {1e-9, 1e-7, 1e-6, 2e-6})
    check_true("accurate pair symmetric bits h=" + std::to_string(h),
               lub.resistance(ri, rj, h) == lub.resistance(rj, ri, h));
  epd::PairLubrication no_floor = lub, paper_no_floor = paper;
  no_floor.gap_floor = paper_no_floor.gap_floor = 1e-20;
  check_close("accurate -> paper at contact", no_floor.resistance(ri, rj, 1e-12 * ri),
              paper_no_floor.resistance(ri, rj, 1e-12 * ri), 1e-4);
  const double cut = epd::pair_cutoff_gap(ri, rj, 1.0);
  check_true("accurate pair 0 at the cut-off", lub.resistance(ri, rj, cut) == 0.0);
  check_true("accurate pair small near the cut-off",
             lub.resistance(ri, rj, cut * (1 - 1e-6)) < 1e-9 * lub.resistance(ri, rj, 0.5 * cut));
  const double xi = 2.0 * 0.5 * cut / (ri + rj);
  check_close("untapered at half the cut-off", lub.resistance(ri, rj, 0.5 * cut),
              epd::stokes_resistance(mu, rj) * epd::pair_relative_factor(xi, ri / rj), 1e-14);
}

void test_scales()
{
  const epd::SceneParameters p;    // the paper's section 2.3 settings
  const double r = 1e-6, h = 1e-8, kappa = 1e9;
  const double e0 = eps0 * eps_r * zeta * efield;
  check_close("xi1 = 1", epd::xi1_field(p, r), 1.0, 1e-14);
  check_close("xi2 Table 1", epd::xi2_double_layer_yukawa(p, r, kappa, h),
              3 * zeta * std::exp(-kappa * h) / (2 * efield * kappa * r * (h + 2 * r)), 1e-14);
  check_close("xi3 = Eq 10 / drag = 16 A R^5/(9 pi ...)", epd::xi3_van_der_waals(p, r, h),
              16 * hamaker * std::pow(r, 5) /
                  (9 * pi * e0 * h * h * std::pow(h + 4 * r, 2) * std::pow(h + 2 * r, 3)),
              1e-13);
  check_close("xi4 = R/4h", epd::xi4_lubrication(r, h), r / (4 * h), 1e-14);
  check_close("xi5 Table 1", epd::xi5_gravity(p, r), 2 * r * r * 9.81 * (rho_p - rho_f) / (9 * e0),
              1e-14);
  check_close("xi5 = 47 at 1 um", epd::xi5_gravity(p, r), 47.3, 2e-3);
  check_close("xi6 Eq 14", epd::xi6_double_layer_coulomb(p, r, h),
              3 * r * zeta / (2 * efield * std::pow(h + 2 * r, 2)), 1e-14);
  check_close("Peclet ~ 0.32 at 1 um", epd::brownian_peclet(p, r),
              e0 / mu * r * 6 * pi * mu * r / (1.380649e-23 * 298.15), 1e-14);
}

void test_exponential_step()
{
  // Free particle (diagonal A), constant force: Eq 24 for any step.
  const double r = 1e-6, m = 4.0 / 3.0 * pi * r * r * r * (rho_p + rho_f / 2);
  const double gamma = 6 * pi * mu * r, tau = m / gamma, force = 1e-14;
  const double a[3][3] = {{gamma, 0, 0}, {0, gamma, 0}, {0, 0, gamma}};
  for (double step : {1e-2, 1.0, 1e2}) {
    epd::ExponentialStep es(a, m);
    es.set_step(step * tau);
    double v[3] = {0, 0, 0}, x = 0.0, dx[3];
    const double g[3] = {force, 0, 0};
    for (int n = 0; n < 50; n++) {
      es.advance(g, v, dx);
      x += dx[0];
    }
    const double t = 50 * step * tau, vinf = force / gamma;
    check_close("Eq 24 v, dt/tau0=" + std::to_string(step), v[0], vinf * (1 - std::exp(-t / tau)),
                1e-12);
    check_close("Eq 24 x, dt/tau0=" + std::to_string(step), x,
                vinf * (t - tau * (1 - std::exp(-t / tau))), 1e-12);
  }
  // A rotated (non-diagonal) resistance gives the same as the diagonal one in its eigenbasis.
  const double c = std::cos(0.3), s = std::sin(0.3);
  const double w0 = gamma, w1 = 50 * gamma;
  const double rot[3][3] = {{c * c * w0 + s * s * w1, c * s * (w0 - w1), 0},
                            {c * s * (w0 - w1), s * s * w0 + c * c * w1, 0},
                            {0, 0, gamma}};
  epd::ExponentialStep es(rot, m);
  es.set_step(3 * tau);
  const double g[3] = {force * c, force * s, 0};    // along the first eigenvector
  double v[3] = {0, 0, 0}, dx[3];
  es.advance(g, v, dx);
  check_close("rotated A: speed along eigenvector", std::hypot(v[0], v[1]),
              force / w0 * (1 - std::exp(-3.0)), 1e-12);
  check_close("rotated A: direction kept", v[1] / v[0], s / c, 1e-12);
  // Overdamped limit (zero mass): v = A^-1 g at once.
  epd::ExponentialStep od(a, 0.0);
  od.set_step(1e-9);
  double v2[3] = {1, 1, 1}, dx2[3];
  const double g2[3] = {force, 0, 0};
  od.advance(g2, v2, dx2);
  check_close("overdamped v = F/gamma", v2[0], force / gamma, 1e-15);
  check_close("overdamped dx = v dt", dx2[0], force / gamma * 1e-9, 1e-15);
  // Counter-based normals: reproducible, roughly standard.
  double sum = 0, sum2 = 0;
  const int n = 200000;
  for (int k = 0; k < n; k++) {
    double z[6];
    epd::counter_normals6(42, k, 7, z);
    for (double zz : z) {
      sum += zz;
      sum2 += zz * zz;
    }
  }
  check_true("normals mean ~ 0", std::fabs(sum / (6.0 * n)) < 5e-3);
  check_close("normals variance ~ 1", sum2 / (6.0 * n), 1.0, 5e-3);
  double z1[6], z2[6];
  epd::counter_normals6(42, 3, 9, z1);
  epd::counter_normals6(42, 3, 9, z2);
  check_true("normals reproducible", z1[0] == z2[0] && z1[5] == z2[5]);
}

}    // namespace

int main()
{
  test_single_particle();
  test_pair_lubrication();
  test_pair_vdw();
  test_pair_double_layer();
  test_wall_lubrication();
  test_accurate_wall();
  test_accurate_pair();
  test_scales();
  test_exponential_step();
  std::printf("%d passed, %d failed\n", passed, failed);
  return failed == 0 ? 0 : 1;
}
