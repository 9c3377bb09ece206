/* The implicit velocity solve of one step of fix epd/integrate, host-independent.

   Free atoms that interact implicitly, through pair lubrication between two free atoms or
   through contacts held at the gap hmin, are solved together for their new velocities v:

     W_i^-1 v_i - sum_j beta_ij n n^T v_j - sum_c J_ci^T lambda_c = W_i^-1 E_i v0_i + g_i
     J_c v = target_c                                      for every active contact c

   with W_i = (I - E_i) A_i^-1 the gain of the exponential step (epd_integrator.h), beta the
   lubrication resistance, J_c v = n . (v_i - v_j) the normal velocity of contact c and lambda_c
   its net normal force, and target_c = closing_c / dt + n . v_partner. This is the KKT system of a
   velocity-level (Moreau-Jean, theta = 1) contact problem: contacts are constraints on the gap, not
   stiff springs. Contacts are unilateral with adhesion: an active contact may pull with at most its
   adhesion (the van der Waals attraction that the explicit forces already apply along -n, which is
   cancelled while the contact holds, so that the solve never sees the 1e7-times-larger internal
   force pair), and an inactive one becomes active when the step would close its gap below hmin. The
   active set is found by a primal-dual loop around one preconditioned MINRES solve per sweep.

   Internal forces of a held cluster then cancel exactly: its members move with the constrained
   velocity (a doublet of any radii in a uniform field moves at v_inf, with no field it stays at
   rest), and the velocities stored are the constrained ones.

   Coulomb friction (friction > 0) acts on the relative tangential velocity of every active
   contact, with the load N = lambda + adhesion (the normal reaction, which the adhesion presses
   on): a sticking contact adds two rows T_c v = T_c v_partner (tangential multipliers free), a
   slipping one the force mu N against its slip as a fixed force on the right-hand side. A stick
   whose multipliers exceed mu N slips; a slip that stops or turns back sticks; the slip force
   follows the new load and direction until they hold (a second loop around the active set). */

#ifndef EPD_STEP_SOLVER_H
#define EPD_STEP_SOLVER_H

#include "epd_exact_sum.h"
#include "epd_integrator.h"
#include "epd_tag.h"

#include <algorithm>
#include <cmath>
#include <cstdint>
#include <vector>

namespace epd {

// What the solver needs from its host: ghost exchange of per-atom values (atom-major arrays of
// `width` doubles per atom over local + ghost atoms) and global sums. Called per solver
// iteration, never per pair. Every per-atom sum is made by the atom's owner (pairs are held on
// both sides), so no ghost values are ever summed back.
class SolverHost {
 public:
  virtual ~SolverHost() = default;
  virtual void forward(double *values, int width) = 0;               // owners' values to ghosts
  virtual void sum(double *values, int count) = 0;                   // in place, over all ranks
  virtual void sum_integers(std::int64_t *values, int count) = 0;    // in place, exact
};

// Lubrication between two free atoms, seen from local atom i (the other side stores its own).
struct Coupling {
  int i, j;
  double beta;    // resistance (kg/s)
  double n[3];    // unit normal from j to i
};

enum class ContactKind : unsigned char {
  Pair,     // two free atoms (held on both sides, see Contact::mirror); j local or ghost
  Fixed,    // partner of known velocity (its normal velocity is in target)
  Wall      // an electrode plane
};

struct Contact {
  int i = -1, j = -1;    // i: local free atom; j: partner atom, -1 for a wall
  ContactKind kind = ContactKind::Pair;
  bool touching = false;    // held at the start of the step: starts active
  bool if_held = false;     // becomes active only for an atom held by another contact
  bool active = false;
  double n[3] = {0.0, 0.0, 0.0};     // constraint direction: unit normal from the partner to i
  double na[3] = {0.0, 0.0, 0.0};    // direction of the adhesion force's cancellation on i
  double closing = 0.0;       // normal displacement n.(dx_i - dx_j) that brings the gap to hmin (m)
  double partner_vn = 0.0;    // Fixed: normal velocity n.v_j of the partner (m/s)
  double adhesion = 0.0;      // attraction (N) already in the explicit forces along -n
  double lambda = 0.0;        // net normal force on i along n (N), >= -adhesion while active
  // Fixed: the partner's velocity (m/s), the target of a sticking contact's tangential rows
  double partner_v[3] = {0.0, 0.0, 0.0};
  // Restitution of the contact's impulse: 0 stops at hmin (Moreau-Jean); 1 reflects the overshoot
  // (an elastic wall for Brownian particles without adhesion: stopping there would leave a
  // spurious density at hmin, where the mobility is least and the noise cannot carry it off).
  double restitution = 0.0;
  double rebound = 0.0;    // after the active set: the fixed normal force (1 + e) lambda (N)
  // A pair contact is held by the owners of both atoms, each applying its reaction to its own
  // atom, so that every per-atom sum is made by the owner in one order on any decomposition. The
  // copy on the side of the higher ID (n, na reversed; closing, adhesion, lambda the same bits)
  // is the mirror: global sums and counts leave it out.
  bool mirror = false;
  // Friction (StepSolver::friction > 0): a tangential basis t of the contact plane (the mirror's
  // is negated, so that both copies see the same components), the state, and the tangential
  // force on i in that basis (N): the multipliers while sticking, mu N against the slip while
  // slipping.
  bool slipping = false;
  double t[2][3] = {{0.0, 0.0, 0.0}, {0.0, 0.0, 0.0}};
  double tangential[2] = {0.0, 0.0};
};

// An orthonormal basis t of the plane normal to the unit vector m (t[0] x t[1] = m): exact axes
// for an axis m (an electrode).
inline void tangent_basis(const double m[3], double t[2][3])
{
  int a = 0;    // the axis least along m
  for (int d = 1; d < 3; d++)
    if (std::fabs(m[d]) < std::fabs(m[a])) a = d;
  const int b = (a + 1) % 3, c = (a + 2) % 3;
  // t0 = e_a x m / |e_a x m|, t1 = m x t0
  const double norm = std::sqrt(m[b] * m[b] + m[c] * m[c]);
  t[0][a] = 0.0;
  t[0][b] = -m[c] / norm;
  t[0][c] = m[b] / norm;
  t[1][0] = m[1] * t[0][2] - m[2] * t[0][1];
  t[1][1] = m[2] * t[0][0] - m[0] * t[0][2];
  t[1][2] = m[0] * t[0][1] - m[1] * t[0][0];
}

class StepSolver {
 public:
  double tol = 1e-13;    // MINRES: relative residual in the preconditioner's norm
  int maxiter = 2000;
  int max_sweeps = 40;             // active-set sweeps
  double friction = 0.0;           // Coulomb friction coefficient of the contacts (0: none)
  int max_friction_sweeps = 30;    // stick-slip sweeps; then the friction state is kept
  bool reproducible = false;       // exact global dot products (epd_exact_sum.h)
  // A solve fails when MINRES stalls above fail_residual (an active set whose constraints
  // contradict each other, as in a jammed cluster) or the active set still changes after
  // max_sweeps. With stop_on_failure the solve then ends at once (its caller retakes the step
  // shorter); otherwise the active set only grows from there (see advance()).
  double fail_residual = 1e-6;
  bool stop_on_failure = false;
  // Atom IDs (local + ghost) or null: a ghost partner that is a periodic image of a local atom
  // then reads its owner's entries, and no exchange is needed when no rank has another.
  const tag_t *tag = nullptr;

  // diagnostics of the last call
  int iterations = 0;       // MINRES iterations, summed over the sweeps
  int sweeps = 0;           // active-set sweeps (stick-slip sweeps included)
  double residual = 0.0;    // relative residual of the last solve
  double nactive = 0.0;     // active contacts (global)
  double nsystem = 0.0;     // atoms in the coupled system (global)
  bool failed = false;      // the last solve failed (see fail_residual)

  double memory_usage() const;    // bytes of its per-atom and per-contact arrays

  // New velocities and displacements over dt of the local free atoms (is_free[i]), from their
  // start velocities v0 and explicit forces fext; steps[i] prepared for dt (set_step). Atoms
  // with an active contact move by dt * v (velocity-level constraint); all others by the exact
  // exponential step under their explicit force plus the lubrication of their neighbours.
  // constrained[i] (local) is set to 1 for atoms with an active contact.
  void advance(SolverHost &host, int nlocal, int nall, double dt,
               const std::vector<ExponentialStep> &steps, const unsigned char *is_free, double **v0,
               double **fext, const std::vector<Coupling> &couplings,
               std::vector<Contact> &contacts, double **vout, double **dxout,
               std::vector<unsigned char> &constrained, double **guess = nullptr);

 private:
  int nlocal_ = 0, nall_ = 0;
  // The ghost partners of the couplings and pair contacts (the only ghost entries read), with
  // the local atom of the same ID (-1: owned by another rank); exchanged when some rank has
  // one of another rank.
  struct Image {
    int ghost, owner;
  };
  std::vector<Image> images_;
  std::vector<int> slots_;    // find_images: hash table of the images' IDs
  bool exchange_ = true;
  const std::vector<ExponentialStep> *steps_ = nullptr;
  const std::vector<Coupling> *couplings_ = nullptr;
  std::vector<Contact> *contacts_ = nullptr;

  std::vector<int> system_;                          // local atoms in the coupled system
  std::vector<unsigned char> in_system_, solved_;    // per local atom: in it; solved once
  // Rows of the KKT system's contact part: the normal row of contact k is k, the tangential rows
  // of a sticking contact k are ncontacts + 2k and + 1 (friction only).
  std::vector<int> active_;           // active rows (normal, then tangential)
  std::vector<int> held_;             // indices of active contacts
  std::vector<int> rebounded_;        // ... of contacts with a fixed rebound
  std::vector<double> gain_;          // per atom (local + ghost): W as xx yy zz xy xz yz
  std::vector<double> precond_;       // per row: 1 / (J W J^T)
  std::vector<double> member_;        // per local atom: in the system
  std::vector<double> geff_;          // explicit force with held adhesion cancelled
  std::vector<double> vel_, disp_;    // per atom (local + ghost), 3 each

  // Krylov vectors: velocity part (3 per atom, local + ghost) and contact part.
  struct KVec {
    std::vector<double> v, l;
  };
  KVec x_, b_, r1_, r2_, y_, w_, w1_, w2_, vk_;

  void resize(KVec &k, int natoms) const;
  void apply(SolverHost &host, KVec &in, KVec &out);
  int contact_of(int row) const
  {
    const int n = (int) contacts_->size();
    return row < n ? row : (row - n) / 2;
  }
  bool update_friction(SolverHost &host, double dt);
  // The local parts of dot products over the system atoms and active contacts (the mirror
  // copies of pair contacts left out), each atom's three products summed in one order, and their
  // global values, several in one reduction. With `reproducible` the sum over the atoms (whose
  // order follows the ranks' local indices) is exact.
  struct Dots {
    static constexpr int kMax = 2;
    double plain[kMax];
    ExactSum exact[kMax];
  };
  Dots dots_;
  void start_dots(int count)
  {
    for (int k = 0; k < count; k++) {
      dots_.plain[k] = 0.0;
      if (reproducible) dots_.exact[k].clear();
    }
  }
  void add_term(int k, double term)
  {
    if (reproducible)
      dots_.exact[k].add(term);
    else
      dots_.plain[k] += term;
  }
  void add_atom(int k, const double *a, const double *b)
  {
    add_term(k, a[0] * b[0] + a[1] * b[1] + a[2] * b[2]);
  }
  void add_contacts(int k, const KVec &a, const KVec &b);
  void reduce_dots(SolverHost &host, int count, double *out);
  void minres(SolverHost &host);
  void gather_system(const unsigned char *is_free);
  double find_images();
  void to_ghosts(SolverHost &host, double *values, int width);
};

// ------------------------------------------------------------------------------------------------

inline void StepSolver::resize(KVec &k, int natoms) const
{
  k.v.resize(3 * (size_t) natoms);
  k.l.resize((friction > 0.0 ? 3 : 1) * contacts_->size());
}

inline double StepSolver::memory_usage() const
{
  double bytes = (double) (system_.capacity() + active_.capacity() + held_.capacity() +
                           rebounded_.capacity()) *
                 sizeof(int);
  bytes += (double) (in_system_.capacity() + solved_.capacity());
  bytes += (double) images_.capacity() * sizeof(Image) + slots_.capacity() * sizeof(int);
  for (const std::vector<double> *a : {&gain_, &precond_, &member_, &geff_, &vel_, &disp_})
    bytes += (double) a->capacity() * sizeof(double);
  for (const KVec *k : {&x_, &b_, &r1_, &r2_, &y_, &w_, &w1_, &w2_, &vk_})
    bytes += (double) (k->v.capacity() + k->l.capacity()) * sizeof(double);
  return bytes;
}

inline void StepSolver::add_contacts(int k, const KVec &a, const KVec &b)
{
  for (int c : active_)
    if (!(*contacts_)[contact_of(c)].mirror) add_term(k, a.l[c] * b.l[c]);
}

inline void StepSolver::reduce_dots(SolverHost &host, int count, double *out)
{
  Dots &dots = dots_;
  if (reproducible) {
    std::int64_t words[Dots::kMax * ExactSum::kWords];
    for (int k = 0; k < count; k++) dots.exact[k].pack(words + k * ExactSum::kWords);
    host.sum_integers(words, count * ExactSum::kWords);
    for (int k = 0; k < count; k++) {
      dots.exact[k].unpack(words + k * ExactSum::kWords);
      out[k] = dots.exact[k].value();
    }
    return;
  }
  for (int k = 0; k < count; k++) out[k] = dots.plain[k];
  host.sum(out, count);
}

// out = [K v - J^T lambda ; -J v] over the system atoms and active contacts.
inline void StepSolver::apply(SolverHost &host, KVec &in, KVec &out)
{
  to_ghosts(host, in.v.data(), 3);
  for (int i : system_) (*steps_)[i].apply_inverse_gain(&in.v[3 * i], &out.v[3 * i]);
  for (const Coupling &c : *couplings_) {
    const double *p = &in.v[3 * c.j];
    const double bpn = c.beta * (c.n[0] * p[0] + c.n[1] * p[1] + c.n[2] * p[2]);
    double *o = &out.v[3 * c.i];
    for (int d = 0; d < 3; d++) o[d] -= bpn * c.n[d];
  }
  const int ncontacts = (int) contacts_->size();
  for (int k : active_) {
    const Contact &c = (*contacts_)[contact_of(k)];
    // the row's direction: the normal, or a tangent of a sticking contact
    const double *dir = (k < ncontacts) ? c.n : c.t[(k - ncontacts) % 2];
    const double *vi = &in.v[3 * c.i];
    double jv = dir[0] * vi[0] + dir[1] * vi[1] + dir[2] * vi[2];
    if (c.kind == ContactKind::Pair) {
      const double *vj = &in.v[3 * c.j];
      jv -= dir[0] * vj[0] + dir[1] * vj[1] + dir[2] * vj[2];
    }
    for (int d = 0; d < 3; d++) out.v[3 * c.i + d] -= in.l[k] * dir[d];
    out.l[k] = -jv;
  }
}

// Preconditioned MINRES (Paige & Saunders 1975) on the symmetric indefinite KKT system, from
// the first guess in x_ (right-hand side in b_). Only the entries of system atoms and active
// contacts are ever read: the vectors are updated there alone (O(system) per iteration, not
// O(atoms)), each update in the pass that first reads its result. An iteration's two dot
// products depend on each other (beta needs the vector that alfa updates): two reductions.
inline void StepSolver::minres(SolverHost &host)
{
  const std::vector<ExponentialStep> &steps = *steps_;
  KVec &r = r1_;
  apply(host, x_, y_);
  // The norms of b and of the first residual (preconditioned) in one reduction.
  start_dots(2);
  for (int i : system_) {
    double *ri = &r.v[3 * i], mb[3], mr[3];
    for (int d = 0; d < 3; d++) ri[d] = b_.v[3 * i + d] - y_.v[3 * i + d];
    steps[i].apply_gain(&b_.v[3 * i], mb);
    add_atom(0, &b_.v[3 * i], mb);
    steps[i].apply_gain(ri, mr);
    add_atom(1, ri, mr);
    for (int d = 0; d < 3; d++) y_.v[3 * i + d] = mr[d];
  }
  for (int k : active_) {
    r.l[k] = b_.l[k] - y_.l[k];
    y_.l[k] = r.l[k] * precond_[k];
  }
  // (the contacts' terms after the atoms', as in every dot product here)
  for (int c : active_)
    if (!(*contacts_)[contact_of(c)].mirror) {
      add_term(0, b_.l[c] * (b_.l[c] * precond_[c]));
      add_term(1, r.l[c] * y_.l[c]);
    }
  double norms[2];
  reduce_dots(host, 2, norms);
  const double bnorm = std::sqrt(std::max(norms[0], 0.0));
  double beta1 = std::sqrt(std::max(norms[1], 0.0));
  residual = (bnorm > 0.0) ? beta1 / bnorm : 0.0;
  if (!(beta1 > tol * bnorm) || beta1 == 0.0) return;

  for (int i : system_)
    for (int d = 0; d < 3; d++) {
      const int m = 3 * i + d;
      r2_.v[m] = r.v[m];
      w_.v[m] = w1_.v[m] = w2_.v[m] = 0.0 * r.v[m];    // (the signs of zero of 0 r)
      vk_.v[m] = y_.v[m] * (1.0 / beta1);
    }
  for (int k : active_) {
    r2_.l[k] = r.l[k];
    w_.l[k] = w1_.l[k] = w2_.l[k] = 0.0 * r.l[k];
    vk_.l[k] = y_.l[k] * (1.0 / beta1);
  }
  double oldb = 0.0, beta = beta1, dbar = 0.0, epsln = 0.0, phibar = beta1;
  double cs = -1.0, sn = 0.0;
  for (int itn = 1; itn <= maxiter; itn++) {
    // vk = y / beta (made by the previous pass); y = K vk - (beta / oldb) r1; alfa = vk . y
    apply(host, vk_, y_);
    const double c1 = (itn >= 2) ? -beta / oldb : 0.0;
    start_dots(1);
    for (int i : system_) {
      double *y = &y_.v[3 * i];
      if (itn >= 2)
        for (int d = 0; d < 3; d++) y[d] = y[d] + c1 * r1_.v[3 * i + d];
      add_atom(0, &vk_.v[3 * i], y);
    }
    if (itn >= 2)
      for (int k : active_) y_.l[k] = y_.l[k] + c1 * r1_.l[k];
    add_contacts(0, vk_, y_);
    double alfa;
    reduce_dots(host, 1, &alfa);

    // r1 = r2, r2 = y - (alfa / beta) r2, y = M r2; beta = sqrt(r2 . y)
    const double c2 = -alfa / beta;
    std::swap(r1_, r2_);
    std::swap(r2_, y_);
    start_dots(1);
    for (int i : system_) {
      double *r2 = &r2_.v[3 * i];
      for (int d = 0; d < 3; d++) r2[d] = r2[d] + c2 * r1_.v[3 * i + d];
      steps[i].apply_gain(r2, &y_.v[3 * i]);
      add_atom(0, r2, &y_.v[3 * i]);
    }
    for (int k : active_) {
      r2_.l[k] = r2_.l[k] + c2 * r1_.l[k];
      y_.l[k] = r2_.l[k] * precond_[k];
    }
    add_contacts(0, r2_, y_);
    double beta2;
    reduce_dots(host, 1, &beta2);
    oldb = beta;
    beta = std::sqrt(std::max(beta2, 0.0));

    const double oldeps = epsln;
    const double delta = cs * dbar + sn * alfa;
    const double gbar = sn * dbar - cs * alfa;
    epsln = sn * beta;
    dbar = -cs * beta;
    const double gamma = std::max(std::hypot(gbar, beta), 1e-300);
    cs = gbar / gamma;
    sn = beta / gamma;
    const double phi = cs * phibar;
    phibar = sn * phibar;
    const double denom = 1.0 / gamma;
    std::swap(w1_, w2_);    // w1 = w2, w2 = w
    std::swap(w2_, w_);
    // w = (vk - oldeps w1 - delta w2) / gamma, x += phi w; the next vk = y / beta
    const double next = 1.0 / beta;
    for (int i : system_)
      for (int d = 0; d < 3; d++) {
        const int m = 3 * i + d;
        w_.v[m] = (vk_.v[m] - oldeps * w1_.v[m] - delta * w2_.v[m]) * denom;
        x_.v[m] += phi * w_.v[m];
        vk_.v[m] = y_.v[m] * next;
      }
    for (int k : active_) {
      w_.l[k] = (vk_.l[k] - oldeps * w1_.l[k] - delta * w2_.l[k]) * denom;
      x_.l[k] += phi * w_.l[k];
      vk_.l[k] = y_.l[k] * next;
    }
    iterations++;
    residual = (bnorm > 0.0) ? std::fabs(phibar) / bnorm : 0.0;
    if (residual <= tol || beta == 0.0) break;
  }
}

// Returns the number of ghost partners that no local atom owns.
inline double StepSolver::find_images()
{
  images_.clear();
  for (const Coupling &c : *couplings_)
    if (c.j >= nlocal_) images_.push_back({c.j, -1});
  for (const Contact &c : *contacts_)
    if (c.kind == ContactKind::Pair && c.j >= nlocal_) images_.push_back({c.j, -1});
  if (images_.empty() || !tag) return (double) images_.size();
  // Each ghost once, then its owner by ID: a hash table of the ghosts' IDs (open addressing,
  // at most half full) probed once per local atom.
  std::sort(images_.begin(), images_.end(),
            [](const Image &a, const Image &b) { return a.ghost < b.ghost; });
  images_.erase(std::unique(images_.begin(), images_.end(),
                            [](const Image &a, const Image &b) { return a.ghost == b.ghost; }),
                images_.end());
  int bits = 1;
  while ((size_t) 1 << bits < 2 * images_.size()) bits++;
  slots_.assign((size_t) 1 << bits, -1);
  const size_t mask = slots_.size() - 1;
  auto home = [&](tag_t t) {
    return (size_t) (((std::uint64_t) t * 0x9E3779B97F4A7C15ull) >> (64 - bits));
  };
  for (int k = 0; k < (int) images_.size(); k++) {
    size_t h = home(tag[images_[k].ghost]);
    while (slots_[h] >= 0) h = (h + 1) & mask;
    slots_[h] = k;
  }
  // (IDs 0: atoms without IDs, whose owners cannot be told apart, stay exchanged)
  for (int i = 0; i < nlocal_; i++) {
    if (tag[i] <= 0) continue;
    for (size_t h = home(tag[i]); slots_[h] >= 0; h = (h + 1) & mask)
      if (tag[images_[slots_[h]].ghost] == tag[i]) images_[slots_[h]].owner = i;
  }
  double remote = 0.0;
  for (const Image &g : images_) remote += (g.owner < 0) ? 1.0 : 0.0;
  return remote;
}

// The owners' entries of `values` (width per atom) to the ghosts that are read: the host's
// exchange, or a copy from the local owners (the same values) when every rank owns its own.
inline void StepSolver::to_ghosts(SolverHost &host, double *values, int width)
{
  if (exchange_) {
    host.forward(values, width);
    return;
  }
  for (const Image &g : images_)
    for (int d = 0; d < width; d++) values[width * g.ghost + d] = values[width * g.owner + d];
}

// The system atoms: local free atoms with a lubricated free neighbour or an active contact (both
// atoms of a pair contact hold it).
inline void StepSolver::gather_system(const unsigned char *is_free)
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

inline bool StepSolver::update_friction(SolverHost &host, double dt)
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

inline void StepSolver::advance(SolverHost &host, int nlocal, int nall, double dt,
                                const std::vector<ExponentialStep> &steps,
                                const unsigned char *is_free, double **v0, double **fext,
                                const std::vector<Coupling> &couplings,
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
    c.active = c.touching;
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
      b_.l[k] = -(contacts[k].closing / dt + contacts[k].partner_vn);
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
    if (nsystem > 0.0) minres(host);
    // (residual and sweeps are global: every rank decides alike)
    failed = failed || residual > fail_residual || !may_release;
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

    // Active set: release contacts pulled harder than their adhesion, hold those the step
    // would close below hmin.
    double changes = 0.0;
    for (size_t k = 0; k < contacts.size(); k++) {
      Contact &c = contacts[k];
      if (c.active) {
        if (may_release && c.lambda < -c.adhesion * (1.0 + 1e-9) - 1e-30) {
          c.active = false;
          c.lambda = 0.0;
          c.slipping = false;
          c.tangential[0] = c.tangential[1] = 0.0;
          changes += 1.0;
        }
        continue;
      }
      if (c.rebound != 0.0 || (c.if_held && !constrained[c.i])) continue;
      const double *di = &disp_[3 * c.i];
      double closing = c.n[0] * di[0] + c.n[1] * di[1] + c.n[2] * di[2];
      if (c.kind == ContactKind::Pair) {
        const double *dj = &disp_[3 * c.j];
        closing -= c.n[0] * dj[0] + c.n[1] * dj[1] + c.n[2] * dj[2];
      }
      const double allowed = c.closing + dt * c.partner_vn;
      if (closing < allowed - 1e-12 * std::fabs(allowed)) {
        c.active = true;
        changes += 1.0;
      }
    }
    host.sum(&changes, 1);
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
  for (int i = 0; i < nlocal; i++) {
    if (!is_free[i]) continue;
    for (int d = 0; d < 3; d++) {
      vout[i][d] = vel_[3 * i + d];
      dxout[i][d] = disp_[3 * i + d];
    }
  }
}

}    // namespace epd

#endif
