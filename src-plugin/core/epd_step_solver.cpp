// The step of epd::StepSolver: the system atoms, the active-set and stick-slip loops around
// the MINRES solve, and the new velocities and displacements.

#include "epd_step_solver.h"

#include <algorithm>
#include <cmath>

namespace epd {

// The system atoms: local free atoms with a lubricated free neighbour or an active contact (both
// atoms of a pair contact hold it).
void StepSolver::gather_system(const unsigned char *is_free)
{
  std::fill(member_.begin(), member_.end(), 0.0);
  for (const Coupling &c : *couplings_) member_[c.i] = 1.0;
  for (const std::vector<int> *list : {&held_, &rebounded_})
    for (int k : *list) member_[(*contacts_)[k].i] = 1.0;
  system_.clear();
  for (int i = 0; i < nlocal_; i++)
    if (is_free[i] && member_[i] > 0.0) system_.push_back(i);
}

/* ----------------------------------------------------------------------------------------------
   One update of the contacts' stick-slip states after a solve (the same decisions on both copies
   of a pair: their tangential components, loads and relative displacements are the same bits).
   The load is N = lambda + adhesion, the compressive normal reaction; a sticking contact whose
   tangential force exceeds mu N slips, with mu N along that force; a slipping one whose relative
   tangential motion over the step (from the displacements of this solve) stopped or turned along
   its friction force sticks; otherwise its force is set to mu N against that motion. True if any
   contact (on any rank) changed more than a relative 1e-9 of mu N.
------------------------------------------------------------------------------------------------- */

bool StepSolver::update_friction(SolverHost &host, double dt)
{
  double changes = 0.0;
  for (int k : held_) {
    Contact &c = (*contacts_)[k];
    const double limit = friction * std::max(c.lambda + c.adhesion, 0.0);
    double *f = c.tangential;
    if (!c.slipping) {
      const double force = std::hypot(f[0], f[1]);
      if (force > limit * (1.0 + 1e-9) + 1e-300) {
        c.slipping = true;
        for (int a = 0; a < 2; a++) f[a] *= limit / force;
        changes += 1.0;
      }
      continue;
    }
    // relative tangential displacement of the step, in the contact's basis
    double u[2];
    const double *di = &disp_[3 * c.i];
    for (int a = 0; a < 2; a++) {
      const double *t = c.t[a];
      u[a] = t[0] * di[0] + t[1] * di[1] + t[2] * di[2];
      if (c.kind == ContactKind::Pair) {
        const double *dj = &disp_[3 * c.j];
        u[a] -= t[0] * dj[0] + t[1] * dj[1] + t[2] * dj[2];
      } else if (c.kind == ContactKind::Fixed) {
        u[a] -= dt * (t[0] * c.partner_v[0] + t[1] * c.partner_v[1] + t[2] * c.partner_v[2]);
      }
    }
    const double slip = std::hypot(u[0], u[1]);
    if (!(slip > 0.0) || u[0] * f[0] + u[1] * f[1] >= 0.0) {
      c.slipping = false;    // stopped, or moving with its friction force: stick
      changes += 1.0;
      continue;
    }
    const double g[2] = {-limit * u[0] / slip, -limit * u[1] / slip};
    if (std::hypot(g[0] - f[0], g[1] - f[1]) > 1e-9 * limit) changes += 1.0;
    f[0] = g[0];
    f[1] = g[1];
  }
  host.sum(&changes, 1);
  return changes != 0.0;
}

void StepSolver::advance(SolverHost &host, int nlocal, int nall, double dt,
                         const std::vector<ExponentialStep> &steps, const unsigned char *is_free,
                         double **v0, double **fext, const std::vector<Coupling> &couplings,
                         std::vector<Contact> &contacts, double **vout, double **dxout,
                         std::vector<unsigned char> &constrained, double **guess)
{
  nlocal_ = nlocal;
  nall_ = nall;
  steps_ = &steps;
  couplings_ = &couplings;
  contacts_ = &contacts;
  iterations = 0;
  sweeps = 0;
  residual = 0.0;
  failed = false;

  double counts[3] = {(double) contacts.size(), (double) couplings.size(), find_images()};
  host.sum(counts, 3);
  exchange_ = counts[2] > 0.0;
  // Gains of all atoms, ghosts included, for the contact preconditioner J W J^T (no contact on
  // any rank: not needed).
  if (counts[0] > 0.0) {
    gain_.assign(6 * (size_t) nall, 0.0);
    for (int i = 0; i < nlocal; i++) {
      if (!is_free[i]) continue;
      const double e[3][3] = {{1, 0, 0}, {0, 1, 0}, {0, 0, 1}};
      double col[3][3];
      for (int d = 0; d < 3; d++) steps[i].apply_gain(e[d], col[d]);
      double *g = &gain_[6 * i];
      g[0] = col[0][0], g[1] = col[1][1], g[2] = col[2][2];
      g[3] = col[0][1], g[4] = col[0][2], g[5] = col[1][2];
    }
    to_ghosts(host, gain_.data(), 6);
  }
  auto jwj = [&](int atom, const double n[3]) {
    const double *g = &gain_[6 * atom];
    return n[0] * (g[0] * n[0] + g[3] * n[1] + g[4] * n[2]) +
           n[1] * (g[3] * n[0] + g[1] * n[1] + g[5] * n[2]) +
           n[2] * (g[4] * n[0] + g[5] * n[1] + g[2] * n[2]);
  };

  // Every entry that is read is written first (member_ and geff_ per sweep, vel_ and disp_ of
  // the free atoms and their ghosts): sized, not cleared.
  member_.resize(nlocal);
  geff_.resize(3 * (size_t) nlocal);
  vel_.resize(3 * (size_t) nall);
  disp_.resize(3 * (size_t) nall);
  // Ghost entries where they are exchanged: the operands of apply() (x_, vk_); the others
  // (its result y_, the residuals that take turns with it) over the local atoms.
  for (auto *k : {&x_, &vk_}) resize(*k, nall);
  for (auto *k : {&b_, &r1_, &r2_, &y_, &w_, &w1_, &w2_}) resize(*k, nlocal);
  const bool frictional = friction > 0.0;
  const size_t ncontacts = contacts.size();
  precond_.assign((frictional ? 3 : 1) * ncontacts, 0.0);
  for (size_t k = 0; k < ncontacts; k++) {
    Contact &c = contacts[k];
    // (a capture that ends within a hundredth of the step: one closing from a few nm, not one
    // whose approach the step resolves)
    c.active = c.warm_start
                   ? c.warm_active
                   : ((c.touching && !c.lifted) || (!c.touching && c.closing_time <= 0.01 * dt));
    c.released = false;
    c.lambda = 0.0;
    c.rebound = 0.0;
    double s = jwj(c.i, c.n);
    if (c.kind == ContactKind::Pair) s += jwj(c.j, c.n);
    precond_[k] = (s > 0.0) ? 1.0 / s : 0.0;
    if (!frictional) continue;
    // Both copies of a pair take the basis of the non-mirror's normal (negated on the mirror).
    c.slipping = false;
    c.tangential[0] = c.tangential[1] = 0.0;
    const double m[3] = {c.mirror ? -c.n[0] : c.n[0], c.mirror ? -c.n[1] : c.n[1],
                         c.mirror ? -c.n[2] : c.n[2]};
    tangent_basis(m, c.t);
    for (int a = 0; a < 2; a++) {
      if (c.mirror)
        for (int d = 0; d < 3; d++) c.t[a][d] = -c.t[a][d];
      double st = jwj(c.i, c.t[a]);
      if (c.kind == ContactKind::Pair) st += jwj(c.j, c.t[a]);
      precond_[ncontacts + 2 * k + a] = (st > 0.0) ? 1.0 / st : 0.0;
    }
  }
  constrained.assign(nlocal, 0);
  in_system_.assign(nlocal, 0);
  solved_.assign(nlocal, 0);

  // After max_sweeps the active set only grows (no contact releases), so that the loop ends
  // within as many more sweeps as there are contacts, with every contact that the step would
  // close below hmin held: an active set that cycles never lets a step pass through an
  // electrode or a particle (found by the fuzz suite: 40 sweeps cycling on two ranks).
  // The stick-slip sweeps do not count towards max_sweeps.
  int friction_sweeps = 0;
  for (sweeps = 1;; sweeps++) {
    const bool may_release = sweeps - friction_sweeps < max_sweeps;
    held_.clear();
    rebounded_.clear();
    for (size_t k = 0; k < ncontacts; k++) {
      if (contacts[k].active) held_.push_back((int) k);
      if (contacts[k].rebound != 0.0) rebounded_.push_back((int) k);
    }
    active_ = held_;
    if (frictional)
      for (int k : held_)
        if (!contacts[k].slipping)
          for (int a = 0; a < 2; a++) active_.push_back((int) ncontacts + 2 * k + a);
    gather_system(is_free);

    // Explicit force with the adhesion of active contacts cancelled, and the constrained atoms.
    std::fill(geff_.begin(), geff_.end(), 0.0);
    std::fill(member_.begin(), member_.end(), 0.0);
    // A rebounded contact's atoms stay in the system (they move by dt v, as when it held).
    for (const std::vector<int> *list : {&held_, &rebounded_})
      for (int k : *list) {
        const Contact &c = contacts[k];
        const double *dir = c.active ? c.na : c.n;
        const double force = c.active ? c.adhesion : c.rebound;
        for (int d = 0; d < 3; d++) geff_[3 * c.i + d] += force * dir[d];
        if (c.active && c.slipping)    // the slip's friction force, fixed for the sweep
          for (int d = 0; d < 3; d++)
            geff_[3 * c.i + d] += c.tangential[0] * c.t[0][d] + c.tangential[1] * c.t[1][d];
        member_[c.i] = 1.0;
      }
    for (int i = 0; i < nlocal; i++) {
      constrained[i] = (is_free[i] && member_[i] > 0.0) ? 1 : 0;
      for (int d = 0; d < 3; d++) geff_[3 * i + d] += fext[i][d];
    }

    // First guess: v = E v0 + W g (exact for atoms outside the system); for system atoms the
    // solution of the previous sweep, or the caller's guess (the predictor pass). The
    // right-hand side W^-1 E v0 + g.
    std::fill(in_system_.begin(), in_system_.end(), 0);
    for (int i : system_) in_system_[i] = 1;
    for (int i = 0; i < nlocal; i++) {
      if (!is_free[i] || !in_system_[i]) continue;    // the others: the exponential step below
      double ev[3], wg[3], winv_ev[3];
      steps[i].apply_decay(v0[i], ev);
      steps[i].apply_gain(&geff_[3 * i], wg);
      steps[i].apply_inverse_gain(ev, winv_ev);
      const bool warm = solved_[i] || guess;
      for (int d = 0; d < 3; d++) {
        if (!warm)
          x_.v[3 * i + d] = ev[d] + wg[d];
        else if (!solved_[i])
          x_.v[3 * i + d] = guess[i][d];
        b_.v[3 * i + d] = winv_ev[d] + geff_[3 * i + d];
      }
    }
    for (int k : held_) {
      const Contact &c = contacts[k];
      const double unsettled = c.settle * std::max(0.0, 1.0 - dt / c.closing_time);
      b_.l[k] = -((c.closing + unsettled) / dt + c.partner_vn);
      x_.l[k] = contacts[k].lambda;
    }
    for (size_t r = held_.size(); r < active_.size(); r++) {    // sticking: T v = T v_partner
      const int row = active_[r], a = (row - (int) ncontacts) % 2;
      const Contact &c = contacts[contact_of(row)];
      b_.l[row] =
          -(c.t[a][0] * c.partner_v[0] + c.t[a][1] * c.partner_v[1] + c.t[a][2] * c.partner_v[2]);
      x_.l[row] = c.tangential[a];
    }
    double nsys[2] = {(double) system_.size(), 0.0};
    for (int k : held_) nsys[1] += contacts[k].mirror ? 0.0 : 1.0;
    host.sum(nsys, 2);
    nsystem = nsys[0];
    nactive = nsys[1];
    if (nsystem > 0.0 && (method != LinearSolver::Direct || !direct(host))) minres(host);
    // (residual and sweeps are global: every rank decides alike) A sweep whose active set the
    // loop then changes may contradict itself (redundant contacts with unequal gaps, a sphere
    // in a pocket that a pull lifts off one of them): its solve stalls wherever the iteration
    // happens to stop, and only its multipliers are used, to release the pulled-off contacts.
    // Only the solve of the active set that holds is judged (below), and a set still changing
    // after max_sweeps.
    failed = failed || !may_release;
    if (failed && stop_on_failure) return;
    for (int i : system_) solved_[i] = 1;
    for (int k : held_) contacts[k].lambda = x_.l[k];
    for (size_t r = held_.size(); r < active_.size(); r++)
      contacts[contact_of(active_[r])].tangential[(active_[r] - (int) ncontacts) % 2] =
          x_.l[active_[r]];

    // Velocities, then displacements: dt v for constrained atoms, the exponential step under
    // the explicit force plus the lubrication of the neighbours' new velocities otherwise.
    for (int i = 0; i < nall; i++)
      for (int d = 0; d < 3; d++) vel_[3 * i + d] = (i < nlocal) ? x_.v[3 * i + d] : 0.0;
    if (counts[1] > 0.0) to_ghosts(host, vel_.data(), 3);
    std::vector<double> &cforce = y_.v;
    std::fill(cforce.begin(), cforce.end(), 0.0);
    for (const Coupling &c : couplings) {
      const double *p = &vel_[3 * c.j];
      const double bpn = c.beta * (c.n[0] * p[0] + c.n[1] * p[1] + c.n[2] * p[2]);
      for (int d = 0; d < 3; d++) cforce[3 * c.i + d] += bpn * c.n[d];
    }
    for (int i = 0; i < nlocal; i++) {
      if (!is_free[i]) continue;
      double *dx = &disp_[3 * i];
      if (constrained[i]) {
        for (int d = 0; d < 3; d++) dx[d] = dt * vel_[3 * i + d];
        continue;
      }
      double g[3], v[3] = {v0[i][0], v0[i][1], v0[i][2]};
      for (int d = 0; d < 3; d++) g[d] = geff_[3 * i + d] + cforce[3 * i + d];
      steps[i].advance(g, v, dx);
      for (int d = 0; d < 3; d++) vel_[3 * i + d] = v[d];
    }
    if (counts[0] == 0.0) break;
    to_ghosts(host, disp_.data(), 3);

    // Active set: hold the contacts that the step would close below hmin; only when it closes
    // none, release those pulled harder than their adhesion, and of these the ones that the
    // step closed (not touching at its start) first, alone. The multipliers of a sweep that
    // leaves a closing contact out (its attraction, as strong as the adhesion of the network's
    // contacts, an explicit force on it) or holds a capture that the network cannot follow within
    // the step (which drags it at the capture's speed, thousands of v_inf in a step of
    // microseconds) say nothing about the others: released at once, the contacts of a whole
    // deposit let go and it flies apart.
    auto pulled_off = [&](const Contact &c) {
      return may_release && !c.released && c.lambda < -c.adhesion * (1.0 + 1e-9) - 1e-30;
    };
    double counts_of[3] = {0.0, 0.0, 0.0};    // closed, pulled off, of these not touching
    for (size_t k = 0; k < contacts.size(); k++) {
      Contact &c = contacts[k];
      if (c.active) {
        if (pulled_off(c)) counts_of[1] += 1.0, counts_of[2] += c.touching ? 0.0 : 1.0;
        continue;
      }
      if (c.if_held && !constrained[c.i]) continue;
      const double *di = &disp_[3 * c.i];
      double closing = c.n[0] * di[0] + c.n[1] * di[1] + c.n[2] * di[2];
      if (c.kind == ContactKind::Pair) {
        const double *dj = &disp_[3 * c.j];
        closing -= c.n[0] * dj[0] + c.n[1] * dj[1] + c.n[2] * dj[2];
      }
      const double allowed = c.closing + dt * c.partner_vn;
      // (a slack of round-off: a gap closed within it ends below hmin by as much)
      if (closing < allowed - 1e-14 * std::fabs(allowed)) {
        c.active = true;
        counts_of[0] += 1.0;
        // A reflected contact that the step still closes (the contacts released since changed
        // how its doubled impulse moves its atoms) is held at its floor instead, for this step.
        if (c.rebound != 0.0) c.rebound = 0.0, c.restitution = 0.0;
      }
    }
    host.sum(counts_of, 3);
    double changes = counts_of[0];
    if (changes == 0.0 && counts_of[1] > 0.0) {
      const bool closed_first = counts_of[2] > 0.0;
      changes = closed_first ? counts_of[2] : counts_of[1];
      for (Contact &c : contacts) {
        if (!c.active || !pulled_off(c) || (closed_first && c.touching)) continue;
        c.active = false;
        c.released = true;
        c.lambda = 0.0;
        c.slipping = false;
        c.tangential[0] = c.tangential[1] = 0.0;
      }
    }
    if (changes != 0.0) continue;
    // The normal active set holds: then the stick-slip states (a sweep cap, then kept).
    if (frictional && friction_sweeps < max_friction_sweeps && update_friction(host, dt)) {
      friction_sweeps++;
      continue;
    }
    // The active set holds: elastic contacts that pushed now push (1 + e) times as hard, as a
    // fixed force, and the step is solved again (other contacts may close in turn).
    double rebounds = 0.0;
    for (Contact &c : contacts) {
      if (!c.active || !(c.restitution > 0.0) || !(c.lambda > 0.0)) continue;
      c.rebound = (1.0 + c.restitution) * c.lambda;
      c.active = false;
      rebounds += 1.0;
    }
    host.sum(&rebounds, 1);
    if (rebounds == 0.0) break;
  }
  // (a solve that met a tolerance looser than fail_residual, cg_tol, has not failed)
  failed = failed || residual > std::max(fail_residual, tol);
  if (failed && stop_on_failure) return;
  for (int i = 0; i < nlocal; i++) {
    if (!is_free[i]) continue;
    for (int d = 0; d < 3; d++) {
      vout[i][d] = vel_[3 * i + d];
      dxout[i][d] = disp_[3 * i + d];
    }
  }
}

}    // namespace epd
