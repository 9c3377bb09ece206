// Unit tests of the host-independent EPD physics core against closed forms of the paper.
// Prints one line per check and a closing "N passed, N failed" line; exit code 1 on failure.

#include "epd_physics.h"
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
  test_scales();
  test_exponential_step();
  std::printf("%d passed, %d failed\n", passed, failed);
  return failed == 0 ? 0 : 1;
}
