// Unit tests of the integrator's algorithm as a whole (epd::Integrator, epd_integrate.h) on the
// one-rank serial host of serial_host.h, without LAMMPS, against closed forms: a lone particle's
// approach to the electrode, held doublets at rest and in a field, deposition events located at
// their closed-form times; an isolated group on sub-steps of its own against global steps.
// Prints one line per check and a closing "N passed, N failed" line; exit code 1 on failure.

#include "checks.h"
#include "serial_host.h"

#include <cmath>
#include <cstdio>
#include <stdexcept>
#include <string>

namespace {

using epd_test::check_close;
using epd_test::check_true;

constexpr double mu = 1e-3, hmin = 4e-10, vinf = 6.9e-8;
constexpr double density = 2500.0;

double sphere_mass(double r)
{
  return density * epd::sphere_volume(r);
}

// A scene with the paper's fluid, an electrode at x = 0 (lo face) or none.
void prepare(epd_test::SerialScene &s, bool electrode, bool wall_lubrication)
{
  s.field.params.viscosity = mu;
  s.field.params.fluid_density = 1000.0;
  s.field.wall.viscosity = mu;
  s.field.wall.gap_floor = hmin;
  s.field.wall_lubrication_on = wall_lubrication;
  if (electrode) s.field.walls.push_back(epd::make_electrode(0, 1, 0.0));
  s.core.settings.deposit_gap = hmin;
}

void adaptive(epd_test::SerialScene &s, double xfrac)
{
  s.core.settings.adapt = true;
  s.core.settings.xfrac = xfrac;
  s.core.settings.dtmin = 1e-12;
  s.core.settings.dtmax = 1e3;
}

// Paper lubrication (Eq 17) and van der Waals (A_H 5e-20 J) between every pair, gap floor hmin.
void lubricated_and_attracting(epd_test::SerialScene &s)
{
  s.laws.vdw_on = s.laws.lubrication_on = true;
  s.laws.lubrication.viscosity = mu;
  s.laws.lubrication.gap_floor = hmin;
  epd::TypePairLaws &law = s.laws.at(1, 1);
  law.lubricated = law.attracts = true;
  law.vdw.hamaker = 5e-20;
  law.vdw.gap_floor = hmin;
}

// Runs until atom 0 deposits (or max_steps).
void run_to_deposit(epd_test::SerialScene &s, int max_steps)
{
  for (int k = 0; k < max_steps && s.deposit_time(0) < 0.0; k++) s.run_step();
}

// Overdamped approach of one sphere under the field force against Stokes drag and the electrode
// lubrication 6 pi mu R^2 / h (Eq 19, within h <= R): t = [(h0 - h) + R ln(h0/h)] / v_inf, with
// sub-steps (lone approach) or with the global steps of the two-pass step and event location.
void test_lone_to_electrode()
{
  const double R = 10e-6, h0 = R;
  const double t_ref = ((h0 - hmin) + R * std::log(h0 / hmin)) / vinf;
  for (bool substep : {true, false}) {
    const std::string how = substep ? " (sub-steps)" : " (global steps)";
    epd_test::SerialScene s;
    prepare(s, true, true);
    adaptive(s, 0.01);
    s.core.settings.freeze = true;
    s.core.settings.inertia = false;
    s.core.settings.substep = substep;
    const double gamma = epd::stokes_resistance(mu, R);
    s.add_atom({R + h0, 0, 0}, {0, 0, 0}, R, sphere_mass(R), {-gamma * vinf, 0, 0});
    s.setup(0.0);
    run_to_deposit(s, 200000);
    check_true("lone approach deposits" + how, s.deposit_time(0) >= 0.0);
    check_close("lone approach: time vs closed form" + how, s.deposit_time(0), t_ref, 1e-4, false);
    check_true("lone approach: touched the electrode xlo" + how, s.touched(0) == -1.0);
    check_close("lone approach: frozen at gap hmin" + how, s.x(0)[0] - R, hmin, 1e-3, false);
    const double x_at_deposit = s.x(0)[0];
    for (int k = 0; k < 5; k++) s.run_step();
    check_close("lone approach: stays frozen" + how, s.x(0)[0], x_at_deposit, 0.0, true);
    check_close("lone approach: at rest" + how, s.v(0)[0], 0.0, 0.0, true);
    check_true("one event logged" + how, s.events.size() == 1 && s.events[0].id == 1);
  }
}

// Two touching spheres of unequal radii (gap hmin along y) held by their van der Waals
// adhesion, with pair lubrication, deposit contact: with no field they stay at rest; in a
// uniform field giving each the velocity v_inf alone (Eq 7) the doublet moves at v_inf.
// With friction (mu 0.5) the same: the doublet's internal forces cancel in the tangential rows too.
void test_held_doublet()
{
  const double r1 = 2e-6, r2 = 7e-6;
  for (int run = 0; run < 4; run++) {
    const bool with_field = run % 2 == 1;
    const double coefficient = run < 2 ? 0.0 : 0.5;
    const std::string how = std::string(with_field ? " (field" : " (no field") +
                            (coefficient > 0.0 ? ", friction)" : ")");
    epd_test::SerialScene s;
    prepare(s, false, true);
    adaptive(s, 0.01);
    lubricated_and_attracting(s);
    s.core.settings.friction = coefficient;
    const double g1 = epd::stokes_resistance(mu, r1), g2 = epd::stokes_resistance(mu, r2);
    const double e = with_field ? 1.0 : 0.0;
    s.add_atom({0, r1 + r2 + hmin, 0}, {0, 0, 0}, r1, sphere_mass(r1), {-e * g1 * vinf, 0, 0});
    s.add_atom({0, 0, 0}, {0, 0, 0}, r2, sphere_mass(r2), {-e * g2 * vinf, 0, 0});
    s.setup(0.0);
    for (int k = 0; k < 50; k++) s.run_step();
    const epd::PairGeometry g = epd::pair_geometry(s.x(0), s.x(1), r1, r2);
    check_close("held doublet: gap stays hmin" + how, g.gap, hmin, 1e-6, false);
    check_close("held doublet: no normal motion" + how, s.x(0)[1] - s.x(1)[1], r1 + r2 + hmin,
                1e-9 * hmin, true);
    for (int i = 0; i < 2; i++) {
      const std::string who = " atom " + std::to_string(i + 1) + how;
      check_close("held doublet: v_x" + who, s.v(i)[0], -e * vinf, 1e-9 * vinf, true);
      check_close("held doublet: v_y" + who, s.v(i)[1], 0.0, 1e-12 * vinf, true);
    }
    check_close("held doublet: x moved v_inf t" + how, s.x(1)[0], -e * vinf * s.time,
                1e-9 * vinf * s.time, true);
    check_true("held doublet: steps grow to dtmax" + how,
               with_field || s.dt == s.core.settings.dtmax);
  }
}

// Deposit freeze at constant velocity (overdamped, no lubrication), fixed steps that do not
// land on the event: the event is located within its step at the closed-form time, on the
// electrode and on a deposited sphere.
void test_freeze_event_times()
{
  const double R = 3e-6, v = 1e-6, h0 = 2e-6;
  for (bool on_sphere : {false, true}) {
    const std::string how = on_sphere ? " (on a deposited sphere)" : " (on the electrode)";
    epd_test::SerialScene s;
    prepare(s, !on_sphere, false);
    s.core.settings.freeze = true;
    s.core.settings.inertia = false;
    const double gamma = epd::stokes_resistance(mu, R);
    const double R2 = 5e-6;
    const double x0 = on_sphere ? R + R2 + h0 : R + h0;
    s.add_atom({x0, 0, 0}, {0, 0, 0}, R, sphere_mass(R), {-gamma * v, 0, 0});
    if (on_sphere) {
      s.add_atom({0, 0, 0}, {0, 0, 0}, R2, sphere_mass(R2), {0, 0, 0});
      s.set_deposited(1, 0.0, -1.0);
    }
    const double t_ref = (h0 - hmin) / v;
    s.setup(t_ref / 7.3);    // the event falls within the 8th step
    run_to_deposit(s, 100);
    check_close("freeze event time" + how, s.deposit_time(0), t_ref, 1e-9, false);
    check_true("freeze event: touched" + how, s.touched(0) == (on_sphere ? 2.0 : -1.0));
    const double gap = on_sphere ? epd::pair_geometry(s.x(0), s.x(1), R, R2).gap : s.x(0)[0] - R;
    check_close("freeze event: frozen at gap hmin" + how, gap, hmin, 1e-6, false);
    check_true("freeze event: logged with its position" + how,
               s.events.size() == 1 && s.events[0].x[0] == s.x(0)[0]);
    check_true("freeze event: deposited in step 8" + how, s.step == 8);
  }
}

// Deposit contact: a sphere driven onto the electrode at constant velocity (no lubrication)
// deposits when it reaches hmin, at the closed-form time to within the last step, and is then
// held there by its contact, the field pressing it on.
void test_contact_deposit_on_electrode()
{
  const double R = 3e-6, v = 1e-6, h0 = 2e-6;
  epd_test::SerialScene s;
  prepare(s, true, false);
  adaptive(s, 0.01);
  s.core.settings.inertia = false;
  const double gamma = epd::stokes_resistance(mu, R);
  s.add_atom({R + h0, 0, 0}, {0, 0, 0}, R, sphere_mass(R), {-gamma * v, 0, 0});
  s.setup(0.0);
  run_to_deposit(s, 100000);
  const double t_ref = (h0 - hmin) / v;
  check_close("contact deposit: time vs closed form", s.deposit_time(0), t_ref, 1e-3, false);
  check_true("contact deposit: touched the electrode xlo", s.touched(0) == -1.0);
  for (int k = 0; k < 20; k++) s.run_step();
  check_close("contact deposit: held at gap hmin", s.x(0)[0] - R, hmin, 1e-6, false);
  check_close("contact deposit: at rest", s.v(0)[0], 0.0, 1e-12 * v, true);
}

// Coulomb friction (deposit contact, friction mu): a sphere held on the electrode at the gap hmin
// (no electrode lubrication, overdamped) pressed on with F_n and pushed along the plane with F_t
// (two components). With mu above F_t / F_n it sticks (tangential velocity 0 to round-off); below,
// it slides along F_t at (|F_t| - mu F_n) / (6 pi mu_f R), the Stokes resistance of the plane.
void test_friction_on_electrode()
{
  const double R = 3e-6, gamma = epd::stokes_resistance(mu, R);
  const double fn = gamma * vinf, ft[2] = {0.3 * fn, 0.4 * fn};    // |F_t| / F_n = 0.5
  for (double coefficient : {0.0, 0.2, 0.45, 0.55, 2.0}) {
    const std::string how = " (mu " + std::to_string(coefficient).substr(0, 4) + ")";
    epd_test::SerialScene s;
    prepare(s, true, false);
    adaptive(s, 0.01);
    s.core.settings.inertia = false;
    s.core.settings.friction = coefficient;
    s.add_atom({R + hmin, 0, 0}, {0, 0, 0}, R, sphere_mass(R), {-fn, ft[0], ft[1]});
    s.setup(0.0);
    for (int k = 0; k < 20; k++) s.run_step();
    const double slide = std::max(0.5 * fn - coefficient * fn, 0.0) / gamma;    // speed
    for (int a = 0; a < 2; a++) {
      const double want = slide * ft[a] / (0.5 * fn);
      check_close("friction on the electrode: v_" + std::string(a ? "z" : "y") + how, s.v(0)[1 + a],
                  want, 1e-12 * vinf, true);
      check_close("friction on the electrode: moved" + std::string(a ? " z" : " y") + how,
                  s.x(0)[1 + a], want * s.time, 1e-12 * vinf * s.time, true);
    }
    check_close("friction on the electrode: held at hmin" + how, s.x(0)[0] - R, hmin, 1e-9, false);
    check_close("friction on the electrode: v_x" + how, s.v(0)[0], 0.0, 1e-12 * vinf, true);
  }
}

// A non-finite explicit force stops the run at once, naming the atom, the term and the step.
void test_non_finite_force()
{
  epd_test::SerialScene s;
  prepare(s, true, true);
  const double R = 1e-6;
  s.add_atom({5 * R, 0, 0}, {0, 0, 0}, R, sphere_mass(R), {0, 0, 0});
  s.add_atom({5 * R, 9 * R, 0}, {0, 0, 0}, R, sphere_mass(R), {std::nan(""), 0, 0});
  s.setup(1e-3);
  std::string message;
  try {
    s.run_step();
  } catch (const std::runtime_error &e) {
    message = e.what();
  }
  check_true("non-finite force: stops naming atom 2, the term and the step (" + message + ")",
             message.find("atom 2 has a non-finite force (pair styles and fixes) at step 1") !=
                 std::string::npos);
}

// The step history round-trips through its row, and so does a deposition event.
void test_pack_unpack()
{
  epd::StepHistory h;
  h.x[1] = 1.5;
  h.f[2] = -2.5e-12;
  h.set = true;
  h.stiffness = 3.0;
  h.resistance = 4.0;
  double row[epd::StepHistory::size];
  h.pack(row);
  const epd::StepHistory back = epd::StepHistory::unpack(row);
  check_true("step history round trip", back.x[1] == 1.5 && back.f[2] == -2.5e-12 && back.set &&
                                            back.stiffness == 3.0 && back.resistance == 4.0);
  epd::DepositionEvent e;
  e.time = 12.25;
  e.id = 77;
  e.radius = 1e-6;
  e.x[0] = 4e-10;
  e.touched = -1;
  double buf[epd::DepositionEvent::size];
  e.pack(buf);
  const epd::DepositionEvent f = epd::DepositionEvent::unpack(buf);
  check_true("deposition event round trip", f.time == 12.25 && f.id == 77 && f.radius == 1e-6 &&
                                                f.x[0] == 4e-10 && f.touched == -1);
}

}    // namespace

// Sub-steps of an isolated group (substep_group): two free spheres of unequal radii next to the
// electrode, within reach of each other (van der Waals, pair and electrode lubrication, inertia),
// driven onto the electrode; a third sphere far away takes the global steps. The group's
// deposition times against the same scene on global steps at a five times smaller xfrac.
void test_group_substeps()
{
  const double ra = 8e-6, rb = 3e-6, rc = 5e-6;
  double t_dep[2][2] = {{0, 0}, {0, 0}};
  std::uint64_t steps[2] = {0, 0};
  for (int grouped = 0; grouped < 2; grouped++) {
    epd_test::SerialScene s;
    prepare(s, true, true);
    adaptive(s, grouped ? 0.01 : 0.002);
    s.core.settings.freeze = true;
    s.core.settings.group_size = grouped ? 8 : 1;
    lubricated_and_attracting(s);
    auto field_force = [](double r) {
      return std::vector<double>{-epd::stokes_resistance(mu, r) * vinf, 0, 0};
    };
    s.add_atom({ra + 6e-6, 0, 0}, {0, 0, 0}, ra, sphere_mass(ra), field_force(ra));
    s.add_atom({rb + 9e-6, ra + rb + 1.5e-6, 0}, {0, 0, 0}, rb, sphere_mass(rb), field_force(rb));
    s.add_atom({rc + 400e-6, 300e-6, 0}, {0, 0, 0}, rc, sphere_mass(rc), field_force(rc));
    s.setup(0.0);
    for (int k = 0; k < 400000 && (s.deposit_time(0) < 0.0 || s.deposit_time(1) < 0.0); k++)
      s.run_step();
    for (int i = 0; i < 2; i++) t_dep[grouped][i] = s.deposit_time(i);
    steps[grouped] = s.step;
    bool logged = true;
    for (const epd::DepositionEvent &e : s.events)
      logged = logged && e.time == s.deposit_time((int) e.id - 1);
    check_true("group sub-steps: events logged at the atoms' deposition times" +
                   std::string(grouped ? " (grouped)" : " (global)"),
               logged && s.events.size() >= 2);
  }
  for (int i = 0; i < 2; i++) {
    const std::string who = " atom " + std::to_string(i + 1);
    check_true("group sub-steps: deposits" + who, t_dep[1][i] > 0.0 && t_dep[0][i] > 0.0);
    check_close("group sub-steps: deposition time vs global steps at xfrac/5" + who, t_dep[1][i],
                t_dep[0][i], 2e-3, false);
  }
  std::printf("group sub-steps: %llu global steps grouped, %llu not\n",
              (unsigned long long) steps[1], (unsigned long long) steps[0]);
  check_true("group sub-steps: far fewer global steps", 20 * steps[1] < steps[0]);
}

int main()
{
  test_group_substeps();
  test_pack_unpack();
  test_non_finite_force();
  test_contact_deposit_on_electrode();
  test_friction_on_electrode();
  test_freeze_event_times();
  test_held_doublet();
  test_lone_to_electrode();
  return epd_test::summary();
}
