// The two-pass step of epd::Integrator: predictor with the resistances at the step's start,
// corrector at its midpoint (Fixman's midpoint with Brownian forces), the coupled solve, and
// the safeguards of the step (finite numbers, largest move).

#include "epd_brownian.h"
#include "epd_checks.h"
#include "epd_integrate.h"

#include <algorithm>
#include <charconv>
#include <cmath>

namespace epd {

namespace {
  // A number as its shortest round-trip decimal text (as LAMMPS' fmt prints "{}").
  std::string text_of(double value)
  {
    char buf[64];
    const auto res = std::to_chars(buf, buf + sizeof(buf), value);
    return std::string(buf, res.ptr);
  }
}    // namespace

void Integrator::advance(double dt, double t_start, std::uint64_t step,
                         std::vector<DepositionEvent> &events)
{
  step_number = step;
  double **x = scene.x;
  double **v = scene.v;
  const int nlocal = scene.nlocal;
  const bool brownian = settings.temperature > 0.0;

  // A contact solve fails when the active set it ends with contradicts itself or cycles (a
  // cluster jammed by the step's large displacements), or MINRES stops at its cap on a deposit's
  // network. Its result is not a motion; the step is retaken 8 times shorter from the
  // start-of-step system, where the displacements, and the contacts that they open and close, are
  // smaller and the system better conditioned, up to
  // max_retakes times (a set that contradicts itself at any step, as redundant contacts with
  // unequal gaps, then takes the last step with the active set only growing: see StepSolver).
  // What the next steps may grow is capped (doubling per step), so that they do not fail too.
  constexpr int max_retakes = 3;
  retakes_last = 0;
  while (!solve_step(dt, retakes_last < max_retakes)) {
    dt = std::max(settings.dtmin, 0.125 * dt);
    retakes_last++;
    assemble(scene.x, false);
  }
  dt_taken = dt;
  retake_cap = retakes_last > 0 ? dt : 2.0 * retake_cap;
  cap_from_drift = cap_from_drift && retakes_last == 0;

  advance_lone(dt, t_start, events);
  advance_groups(dt, t_start, events);

  for (int i = 0; i < nlocal; i++) {
    if (!is_free(status[i])) {
      if (is_frozen(status[i]))
        for (int d = 0; d < 3; d++) v[i][d] = 0.0;
      continue;
    }
    for (int d = 0; d < 3; d++) v[i][d] = vnew[i][d];
  }
  if (brownian) project_held_gaps(dt);

  check_finite_step(dt);
  clamp_moves();
  host->forward(disp.flat(), 3);    // deposited partners move too with deposit contact
  if (settings.adapt && !brownian && solver.nactive > 0.0) follow_held_drift(dt);

  locate_events(dt, t_start, events);
  if (settings.freeze) held_deposits(dt, t_start, events);

  // Positions after every event is found (the partners' gaps are those of the step's start).
  for (int i = 0; i < nlocal; i++) {
    if (!is_free(status[i])) continue;
    for (int d = 0; d < 3; d++) x[i][d] += disp[i][d];

    if (scene.omega && scene.torque && !(settings.freeze && rec.deposit_time[i] >= 0.0)) {
      const double moment = 0.4 * scene.rmass[i] * scene.radius[i] * scene.radius[i];
      for (int d = 0; d < 3; d++) scene.omega[i][d] += dt * scene.torque[i][d] / moment;
    } else if (scene.omega) {
      for (int d = 0; d < 3; d++) scene.omega[i][d] = 0.0;
    }
  }
}

// Predictor and corrector passes of the coupled solve over dt: false if a solve failed and the
// step is to be retaken shorter (may_retake, with adapt, above dtmin).
bool Integrator::solve_step(double dt, bool may_retake)
{
  double **x = scene.x;
  double **v = scene.v;
  const int nlocal = scene.nlocal;
  solver.stop_on_failure = may_retake && settings.adapt && dt > settings.dtmin;
  // Pass 1 with the resistances at the start of the step; pass 2 with those at its midpoint,
  // which makes the position-dependent lubrication second order in the step.
  const bool brownian = settings.temperature > 0.0;
  if (brownian) brownian_forces(dt);
  advance_free(dt, false);
  if (solver.failed && solver.stop_on_failure) return false;
  if (resistance_varies()) {
    for (int i = 0; i < nlocal; i++) {
      const double scale = is_free(status[i]) ? 0.5 : (is_prescribed(status[i]) ? 0.5 * dt : 0.0);
      for (int d = 0; d < 3; d++) half[i][d] = scale * (is_free(status[i]) ? disp[i][d] : v[i][d]);
    }
    host->forward(half.flat(), 3);
    const int nall = nlocal + scene.nghost;
    for (int i = 0; i < nall; i++)
      for (int d = 0; d < 3; d++) xmid[i][d] = x[i][d] + half[i][d];
    remember_active_set();
    assemble(xmid.rows(), true);
    warm_start_active_set();
    if (brownian) add_brownian_forces();    // Fixman's midpoint: x_n's force, x*'s mobility
    advance_free(dt, true);
    if (solver.failed && solver.stop_on_failure) return false;
  }
  return true;
}

// The predictor's final active set, by contact (atom, partner, kind), for the corrector's warm
// start. (Not with Brownian motion: its elastic contacts end the sweeps released, rebounding.)
void Integrator::remember_active_set()
{
  predicted.clear();
  if (settings.temperature > 0.0) return;
  for (const Contact &c : contacts) predicted.push_back({c.i, c.j, c.kind, c.active});
}

// The corrector's contacts start from the predictor's active set if they are the same contacts
// on every rank (the two copies of a pair contact must start alike); else from the touching ones.
void Integrator::warm_start_active_set()
{
  double same = (settings.temperature > 0.0 || predicted.size() != contacts.size()) ? 0.0 : 1.0;
  for (size_t k = 0; k < contacts.size() && same > 0.0; k++) {
    const Contact &c = contacts[k];
    const PredictedContact &p = predicted[k];
    same = (p.i == c.i && p.j == c.j && p.kind == c.kind) ? 1.0 : 0.0;
  }
  host->min(&same, 1);
  if (same == 0.0) return;
  for (size_t k = 0; k < contacts.size(); k++) {
    contacts[k].warm_start = true;
    contacts[k].warm_active = predicted[k].active;
  }
}

// A held pair's gap is held along the line of centres predicted for the end of the step and errs
// by about |turn error|^2 / (2r): it opens. The next step is bounded so that the largest opening
// stays within a fifth of hmin (it grows like the step squared; at most tenfold per step), since a
// contact opened beyond touching (1.5 hmin) is a capture again: a long step of a settling deposit
// that opens some dozens of its contacts by a few nm is followed by steps of microseconds in
// which their attraction drags the network apart.
void Integrator::follow_held_drift(double dt)
{
  double **x = scene.x;
  const double hmin = settings.deposit_gap, tolerance = 0.2 * hmin;
  double drift = 0.0;
  for (const Contact &c : contacts) {
    if (!c.active || c.kind == ContactKind::Wall) continue;
    // the gap's excess over its constraint along n: |end| - n . end
    const int i = c.i, j = c.j;
    double r = 0.0, along = 0.0;
    for (int d = 0; d < 3; d++) {
      const double end = x[i][d] - x[j][d] + disp[i][d] - disp[j][d];
      r += end * end;
      along += c.n[d] * end;
    }
    drift = std::max(drift, std::sqrt(r) - along);
  }
  host->max(&drift, 1);
  if (!(drift > 0.01 * tolerance)) return;
  const double next = dt * std::min(10.0, 0.9 * std::sqrt(tolerance / drift));
  if (0.5 * next < retake_cap) {
    retake_cap = 0.5 * next;
    cap_from_drift = true;
  }
}

void Integrator::remember_step()
{
  for (int i = 0; i < scene.nlocal; i++) {
    StepHistory h = StepHistory::unpack(rec.history[i]);
    for (int d = 0; d < 3; d++) {
      h.x[d] = scene.x[i][d];
      h.f[d] = fstiff[i][d];
    }
    h.set = true;
    h.pack(rec.history[i]);
  }
}

// Safeguard of very large fixed steps (as fix nve/limit): no atom moves more than max_move in
// one step, so none jumps past the neighbour lists or out of a periodic box.
void Integrator::clamp_moves()
{
  double nclamped = 0.0;
  const double max_move = settings.max_move;
  for (int i = 0; i < scene.nlocal; i++) {
    if (!is_free(status[i])) continue;
    const double move =
        sqrt(disp[i][0] * disp[i][0] + disp[i][1] * disp[i][1] + disp[i][2] * disp[i][2]);
    if (move <= max_move) continue;
    for (int d = 0; d < 3; d++) disp[i][d] *= max_move / move;
    nclamped += 1.0;
  }
  host->sum(&nclamped, 1);
  last_clamped = nclamped;
}

// A number that is not finite in the step, or in the forces, resistances, new velocities and
// displacements of the integrated atoms, is an error at once, naming the atom and the term.
void Integrator::check_finite_step(double dt)
{
  const std::string style = "Fix epd/integrate: ";
  const std::string at_step = " at step " + std::to_string(step_number);
  if (!(dt > 0.0) || !std::isfinite(dt)) {
    // every rank has the same step: the first atom stands for all
    host->stop_at_lowest(1, style + "the time step " + text_of(dt) + at_step +
                                " is not a finite number > 0");
    return;
  }
  tag_t bad_tag = 0;    // the first atom (lowest ID) of this rank with a non-finite number
  std::string message;
  for (int i = 0; i < scene.nlocal; i++) {
    if (!is_free(status[i]) || (bad_tag != 0 && scene.tag[i] >= bad_tag)) continue;
    const double *a = &resistance[6 * (size_t) i];
    // 0 x a finite number is 0, 0 x inf or NaN is NaN: one test for the atom's 15 numbers
    double probe = 0.0;
    for (int d = 0; d < 3; d++)
      probe += 0.0 * scene.f[i][d] + 0.0 * scene.v[i][d] + 0.0 * disp[i][d] + 0.0 * a[d] +
               0.0 * a[3 + d];
    if (probe == 0.0) continue;
    const char *term = !all_finite(scene.f[i], 3)   ? "force (pair styles and fixes)"
                       : !all_finite(a, 6)          ? "resistance"
                       : !all_finite(scene.v[i], 3) ? "velocity"
                       : !all_finite(disp[i], 3)    ? "displacement"
                                                    : nullptr;
    if (!term) continue;
    const double *bad = term[0] == 'f'   ? scene.f[i]
                        : term[0] == 'r' ? a
                        : term[0] == 'v' ? scene.v[i]
                                         : disp[i];
    bad_tag = scene.tag[i];
    message = style + "atom " + std::to_string(scene.tag[i]) + " has a non-finite " + term +
              at_step + " (" + text_of(bad[0]) + " " + text_of(bad[1]) + " " + text_of(bad[2]) +
              "; time step " + text_of(dt) + " s)";
  }
  host->stop_at_lowest(bad_tag, message);
}

// New velocities (vnew) and displacements (disp) of the free atoms for the assembled system.
void Integrator::advance_free(double dt, bool corrector)
{
  const int nlocal = scene.nlocal;
  // The corrector pass starts its solve from the predictor's velocities, still in vnew (the
  // solver reads its guess before it writes the new velocities there).
  for (int i = 0; i < nlocal; i++) {
    for (int d = 0; d < 3; d++) disp[i][d] = 0.0;
    if (free_flag[i]) {
      steps[i].set_step(dt);
      continue;
    }
    for (int d = 0; d < 3; d++)
      vnew[i][d] = scene.v[i][d];    // atoms not integrated here keep theirs and do not move
  }
  solver.tol = settings.cg_tol;
  const bool direct = settings.solver == IntegrateSettings::Solver::Direct ||
                      (settings.solver == IntegrateSettings::Solver::Auto && !settings.freeze);
  solver.method = direct ? LinearSolver::Direct : LinearSolver::Minres;
  solver.reproducible = settings.reproducible;
  solver.friction = settings.friction;
  solver.tag = scene.tag;
  solver.advance(*host, nlocal, nlocal + scene.nghost, dt, steps, free_flag.data(), scene.v,
                 fext.rows(), couplings, contacts, vnew.rows(), disp.rows(), constrained,
                 corrector ? vnew.rows() : nullptr);
  last_cg_iterations = solver.iterations;
  last_cg_residual = solver.residual;
}

// The random force of the step (epd_brownian.h), drawn with the resistances at its start (the
// assembly at the end of the last step or at setup): per atom and axis the Stokes and electrode
// part, per lubricated pair one deviate along the line of centres. Each owner adds its atom's
// share; the deviates are keyed by the IDs and the step, so no communication is needed.
void Integrator::brownian_forces(double dt)
{
  const double kT = settings.kT;
  double **x = scene.x;
  const double *radius = scene.radius;
  const tag_t *tag = scene.tag;
  const std::uint64_t step = step_number, seed = settings.seed;
  const double mu = field->params.viscosity;
  for (int i = 0; i < scene.nlocal; i++) {
    for (int d = 0; d < 3; d++) fbrown[i][d] = 0.0;
    if (!free_flag[i]) continue;
    double self[3], normals[6];
    for (int d = 0; d < 3; d++) self[d] = stokes_resistance(mu, radius[i]);
    for (const Electrode &w : field->walls) {
      const double gap = electrode_gap(w, x[i], radius[i]);
      if (field->wall_lubrication_on && field->wall.acts(radius[i], gap))
        self[w.dim] += field->wall.resistance(radius[i], gap);
    }
    counter_normals6(seed, (std::uint64_t) tag[i], step, normals);
    for (int d = 0; d < 3; d++) fbrown[i][d] = brownian_force_scale(kT, self[d], dt) * normals[d];
  }
  for (const Coupling &c : lubricated) {
    if (!free_flag[c.i]) continue;
    const double del[3] = {x[c.i][0] - x[c.j][0], x[c.i][1] - x[c.j][1], x[c.i][2] - x[c.j][2]};
    const std::uint64_t image = pair_image_key(del, scene.period, tag[c.i] < tag[c.j]);
    const double f =
        brownian_force_scale(kT, c.beta, dt) *
        pair_normal(seed, (std::uint64_t) tag[c.i], (std::uint64_t) tag[c.j], step, image);
    for (int d = 0; d < 3; d++) fbrown[c.i][d] += f * c.n[d];    // -f n on j: n flips there
  }
  add_brownian_forces();
}

void Integrator::add_brownian_forces()
{
  for (int i = 0; i < scene.nlocal; i++)
    for (int d = 0; d < 3; d++) fext[i][d] += fbrown[i][d];
}

// A held pair turns by up to about sqrt(xfrac) R per step under the noise, and its gap, held along
// the line of centres predicted for the end of the step, then errs by about |turn error|^2/(2r),
// enough now and then to leave the contact (gap > 1.5 hmin). The end positions are projected
// back onto the held gap along their actual line of centres, each atom by its share of the pair's
// Stokes mobility (the Stokes-weighted centre stays put), in a few Jacobi sweeps for clusters.
void Integrator::project_held_gaps(double dt)
{
  const int nlocal = scene.nlocal, nall = nlocal + scene.nghost;
  double **x = scene.x;
  const double *radius = scene.radius;
  std::vector<double> &shift = held_shift;
  for (int sweep = 0; sweep < 3; sweep++) {
    host->forward(disp.flat(), 3);
    shift.assign(3 * (size_t) nall, 0.0);
    double moved = 0.0;
    for (const Contact &c : contacts) {
      if (!c.active || c.kind == ContactKind::Wall) continue;
      const int i = c.i, j = c.j;
      double del0[3], end[3];
      for (int d = 0; d < 3; d++) {
        del0[d] = x[i][d] - x[j][d];
        end[d] = del0[d] + disp[i][d] - disp[j][d];
      }
      const double r = sqrt(end[0] * end[0] + end[1] * end[1] + end[2] * end[2]);
      const double hold = c.closing + c.n[0] * del0[0] + c.n[1] * del0[1] + c.n[2] * del0[2];
      const double excess = r - hold;
      if (!(excess > 0.0) || r == 0.0) continue;
      const double mi = 1.0 / radius[i];
      const double mj = (c.kind == ContactKind::Pair) ? 1.0 / radius[j] : 0.0;
      // Each atom of a pair holds the contact and moves itself (the partner's copy is mirrored).
      for (int d = 0; d < 3; d++) shift[3 * i + d] -= excess * mi / (mi + mj) * end[d] / r;
      moved += 1.0;
    }
    host->sum(&moved, 1);
    if (moved == 0.0) break;
    // The shift along a pair's line of centres takes no atom further into an electrode than its
    // step or the electrode contact's floor does (a pair held at an angle to an electrode that
    // the atom overlaps, or touches, would push it in).
    for (const Contact &c : contacts) {
      if (c.kind != ContactKind::Wall) continue;
      double *s = &shift[3 * c.i];
      const double *dx = disp[c.i];
      const double step_n = c.n[0] * dx[0] + c.n[1] * dx[1] + c.n[2] * dx[2];
      const double shifted_n = step_n + c.n[0] * s[0] + c.n[1] * s[1] + c.n[2] * s[2];
      const double floor = std::min(c.closing, step_n);
      if (shifted_n < floor)
        for (int d = 0; d < 3; d++) s[d] += (floor - shifted_n) * c.n[d];
    }
    for (int i = 0; i < nlocal; i++) {
      if (!free_flag[i]) continue;
      for (int d = 0; d < 3; d++) {
        disp[i][d] += shift[3 * i + d];
        scene.v[i][d] += shift[3 * i + d] / dt;
      }
    }
  }
}

}    // namespace epd
