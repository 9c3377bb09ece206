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
#include <memory>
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
  // Every rank's `mine` concatenated in rank order, on every rank (one rank: a copy); returns
  // where this rank's part starts in `all`.
  virtual size_t gather(const std::vector<double> &mine, std::vector<double> &all)
  {
    all = mine;
    return 0;
  }
};

// How the KKT system of a sweep is solved: preconditioned MINRES (iterative, distributed), or
// gathered on every rank and factorised (sparse LU, refined): exact for the stiff, redundant
// contact networks of a deposit, on which MINRES with a diagonal preconditioner needs thousands of
// iterations (the Delassus operator of a connected network is a weighted graph Laplacian).
enum class LinearSolver : unsigned char { Minres, Direct };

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
  // A touching electrode contact whose gap is above hmin (one that a step released, its atom
  // pulled off by its network; or one not yet closed): it starts as a candidate (active only if
  // the step closes it), not pulled back to hmin to be released again in every step.
  bool lifted = false;
  bool if_held = false;    // becomes active only for an atom held by another contact
  // A candidate pair whose attraction alone closes its gap to hmin within closing_time (s) starts
  // active in a step a hundred times as long: a capture inside a held cluster or a deposit, left
  // to the sweeps, first drags the whole network at the capture's speed (hundreds of v_inf over
  // the step), whose contacts then all close at once and contradict each other. A touching pair
  // above hmin settles its gap `settle` (m) to hmin no faster than over closing_time, the time its
  // atoms (or the field) take to move that far: a drift of the last step (gaps held along lines
  // predicted for its end) demanded back within a step of microseconds would drag its network at
  // thousands of v_inf, pulling its contacts apart beyond their adhesion.
  double closing_time = HUGE_VAL;
  double settle = 0.0;
  bool active = false;
  // Released once in this step's active-set loop: if the step then closes it again it stays
  // active (a contact at zero load whose multiplier's sign is round-off, as in a redundant
  // network of sticking contacts, would otherwise be released and closed in turn forever).
  bool released = false;
  // The corrector pass starts its sweeps from the active set that the predictor pass of the same
  // step ended with (warm_start; warm_active: active there) instead of the touching contacts:
  // the contacts that the step closes are then held from the first sweep.
  bool warm_start = false, warm_active = false;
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

struct DirectSystem;

class StepSolver {
 public:
  StepSolver();
  ~StepSolver();
  double tol = 1e-13;    // MINRES: relative residual in the preconditioner's norm
  int maxiter = 2000;
  int max_sweeps = 40;             // active-set sweeps
  double friction = 0.0;           // Coulomb friction coefficient of the contacts (0: none)
  int max_friction_sweeps = 30;    // stick-slip sweeps; then the friction state is kept
  bool reproducible = false;       // exact global dot products (epd_exact_sum.h)
  LinearSolver method = LinearSolver::Minres;
  // A solve fails when the active set still changes after max_sweeps, or when the solve of the
  // active set that holds ends above fail_residual and tol (its constraints contradict each
  // other, as in a jammed cluster); a sweep whose set the loop changes is not judged. With
  // stop_on_failure the solve then ends at once (its caller retakes the step shorter); otherwise
  // the active set only grows from max_sweeps on (see advance()).
  double fail_residual = 1e-6;
  bool stop_on_failure = false;
  // Atom IDs (local + ghost) or null: a ghost partner that is a periodic image of a local atom
  // then reads its owner's entries, and no exchange is needed when no rank has another.
  const tag_t *tag = nullptr;

  // diagnostics of the last call
  int iterations = 0;       // MINRES (or refinement) iterations, summed over the sweeps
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
  bool direct(SolverHost &host);    // false (on every rank): not solved, then MINRES
  void gather_direct(SolverHost &host);
  bool scatter_direct(SolverHost &host);
  double direct_memory_usage() const;
  std::unique_ptr<DirectSystem> direct_;    // its gathered system (epd_solver_direct.cpp)
  void gather_system(const unsigned char *is_free);
  double find_images();
  void to_ghosts(SolverHost &host, double *values, int width);
};

}    // namespace epd

#endif
