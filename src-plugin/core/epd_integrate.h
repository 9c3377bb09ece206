/* The algorithm of fix epd/integrate, host-independent: a stiff-stable step of the EPD model.
   Stokes drag, electrode-wall and pair lubrication are integrated exactly/implicitly
   (epd_integrator.h, epd_step_solver.h), all other forces explicitly; adaptive step, deposition
   (freeze or contact), lone sub-steps and Brownian motion.

   A host binds views of its arrays (epd_scene.h) and calls, per step:
     assemble_start()  at the run's setup and at the end of every step (resistances, contacts)
     choose_step()     the adaptive step (a collective); the host applies it
     advance()         the two-pass step: new v and x, the step's deposition events
     remember_step()   the step history of the stiffness estimate
   and, at the end of every step before assemble_start(), update_sleep().
   The files: epd_assembly.cpp (pairs, resistances), epd_contacts.cpp (contact constraints,
   captures), epd_step_control.cpp (step limits), epd_advance.cpp (the two-pass step, the solve,
   Brownian forces), epd_events.cpp (deposition events, lone sub-steps), epd_group_substeps.cpp
   (sub-steps of small isolated groups), epd_sleep.cpp (deposited atoms at rest taken out). */

#ifndef EPD_INTEGRATE_H
#define EPD_INTEGRATE_H

#include "epd_integrator.h"
#include "epd_scene.h"
#include "epd_step_solver.h"

#include <vector>

namespace epd {

// Which constraint set the last adaptive step.
enum LimitKind {
  LIMIT_NONE,
  LIMIT_SKIN,
  LIMIT_WALL,
  LIMIT_PAIR,
  LIMIT_STIFFNESS,
  LIMIT_SLIDE,
  LIMIT_BROWNIAN,
  LIMIT_RETAKE,    // growing back after a step retaken shorter
  LIMIT_DRIFT      // the drift of the held gaps in the last step
};

// Per-atom 3-vectors over local + ghost atoms, contiguous (forward-communicable as one array)
// with row pointers for the double** interfaces, made when first asked for.
class Vec3Array {
 public:
  void resize(int n);
  double **rows();
  double *flat() { return data_.data(); }
  double *operator[](int i) { return &data_[3 * (size_t) i]; }
  size_t bytes() const
  {
    return data_.capacity() * sizeof(double) + rows_.capacity() * sizeof(double *);
  }

 private:
  std::vector<double> data_;
  std::vector<double *> rows_;
};

class Integrator {
 public:
  IntegrateSettings settings;

  // The views of the host's state, valid until the next call that rebinds them.
  void bind(const SceneView &view, const AtomRecords &records, const ElectrodeField &field,
            const Interactions &laws, Host &host);

  // The linear system at the start of a step (states, near pairs, resistances, contacts).
  void assemble_start();
  // The integrated atom of lowest ID whose centre lies behind an electrode (0: none; which: that
  // electrode): it cannot be placed back unambiguously. Local atoms only.
  tag_t behind_electrode(Electrode &which) const;
  // Atoms within hmin of an electrode at the run's start deposit at `now`.
  void deposit_touching(double now, std::vector<DepositionEvent> &events);
  // The adaptive step (collective, clamped to [dtmin, dtmax]); sets limit_tag and limit_kind.
  double choose_step(bool at_run_start);
  // One step of dt from t_start (step number `step`, the key of the random numbers): new
  // velocities and positions of the integrated atoms, and the step's deposition events. With
  // adapt, a step whose contact solve fails is retaken shorter (down to dtmin): step_taken()
  // is the step that was taken, which the host must then apply to its clock.
  void advance(double dt, double t_start, std::uint64_t step, std::vector<DepositionEvent> &events);
  double step_taken() const { return dt_taken; }
  // The cap on the next steps after a retaken one (HUGE_VAL: none), state of the run that a
  // restart file keeps.
  double retake_step_cap() const { return retake_cap; }
  void restore_retake_step_cap(double cap) { retake_cap = cap; }
  // After assemble_start() at the end of a step: the step history of the next stiffness estimate.
  void remember_step();
  // At the end of a step, before assemble_start(), with the ghosts' positions and velocities of
  // the step's end: who sleeps (IntegrateSettings::sleep_steps; epd_sleep.cpp).
  void update_sleep();

  // diagnostics
  int cg_iterations() const { return last_cg_iterations; }
  double cg_residual() const { return last_cg_residual; }
  double coupled_pairs() const { return ncoupled_global; }
  tag_t limiting_atom() const { return limit_tag; }
  int limiting_kind() const { return limit_kind; }
  double clamped() const { return last_clamped; }
  double active_contacts() const { return solver.nactive; }
  int solver_sweeps() const { return solver.sweeps; }
  double substeps() const { return substeps_last; }
  int retakes() const { return retakes_last; }
  double memory_usage() const;

 private:
  SceneView scene;
  AtomRecords rec;
  const ElectrodeField *field = nullptr;
  const Interactions *laws = nullptr;
  Host *host = nullptr;
  std::uint64_t step_number = 0;

  // per-atom scratch of the current step (local + ghost)
  std::vector<unsigned char> status;    // AtomState bits, forward-communicated
  std::vector<double> resistance;       // self-resistance A: xx yy zz xy xz yz (local)
  // (local: over local atoms; all: local + ghost; sized by grow_scratch() when the run uses them)
  Vec3Array fext;          // local: explicit force + coupling to prescribed/frozen neighbours
  Vec3Array fheld;         // local, adapt: explicit force with the held adhesion cancelled
  Vec3Array fstiff;        // local: explicit force whose stiffness the step resolves (no vdW)
  Vec3Array vterm;         // all, adapt: terminal velocity A^-1 force, for the step control
  Vec3Array vbound;        // all, adapt: velocity the step control follows (captures as if caught)
  Vec3Array fcapture;      // local, adapt: the capturing attraction on each atom
  Vec3Array vnew;          // local: the step's new v (the predictor's: the corrector's guess)
  Vec3Array disp;          // all: the step's displacement
  Vec3Array half, xmid;    // all, midpoint pass: half the predictor's displacement; midpoints
  Vec3Array xowner;        // all, periodic: positions as their owners hold them (ghosts: no
                           // periodic shift)
  Vec3Array fbrown;        // local, Brownian: the step's random force, drawn at its start
  std::vector<ExponentialStep> steps;
  std::vector<unsigned char> free_flag;      // per local atom: integrated here
  std::vector<unsigned char> constrained;    // per local atom: moved by a contact this step
  std::vector<unsigned char> held;           // per local atom: touching at the step's start
  std::vector<unsigned char> on_deposit;     // ... touching the deposit or an electrode
  std::vector<unsigned char> lone;           // per local atom: sub-stepped on its own, 1 alone
                                             // (find_lone), 2 in an isolated group (find_groups)
  std::vector<int> group_first;      // groups: group g's members are group_atoms[first[g]..]
  std::vector<int> group_atoms;      // (first[g + 1] ends them; empty: no group)
  std::vector<int> partner_first;    // ... and its partners partner_atoms[first[g]..]
  std::vector<int> partner_atoms;
  std::vector<int> group_scratch;             // find_groups: list rows, visited atoms
  std::vector<int> near_first, near_count;    // per local atom: its run of entries in `near`

  // Pairs within reach of any interaction, found once per step at its start and reused by the
  // midpoint pass and the step control.
  struct NearPair {
    int i, j;
    bool touching;    // a contact held at the start of the step (gap <= 1.5 hmin)
  };
  std::vector<NearPair> near;
  // Per near pair: a capture's closing speed and the closing speed of its attraction alone
  // (m/s; 0 and 0: not a capture)
  struct CaptureRates {
    double closing = 0.0, attraction = 0.0;
  };
  std::vector<CaptureRates> capture_rates;
  // step_limit: a capture's bound, kept until the other bounds are known (a capture that ends
  // within a hundredth of the step they allow starts held, see Contact::closing_time)
  struct PendingCapture {
    double bound, capture_time;
    tag_t who;
  };
  std::vector<PendingCapture> fast_captures;
  std::vector<Coupling> couplings;     // lubrication between two free atoms
  std::vector<Coupling> lubricated;    // every lubricated pair of a free atom at the step's
                                       // start (any partner): the pairs of Brownian forces
  std::vector<Contact> contacts;       // contact constraints (held and candidates)
  // The predictor pass's contacts and whether each ended active (the corrector's warm start).
  struct PredictedContact {
    int i, j;
    ContactKind kind;
    bool active;
  };
  std::vector<PredictedContact> predicted;
  std::vector<double> held_shift;        // project_held_gaps: the moves of the projection
  std::vector<FixedPartner> partners;    // advance_lone: the partners of one lone atom
  StepSolver solver;

  // diagnostics
  int last_cg_iterations = 0;
  double last_cg_residual = 0.0;
  double ncoupled_global = 0.0;
  tag_t limit_tag = 0;
  int limit_kind = LIMIT_NONE;
  double last_clamped = 0.0;
  double substeps_last = 0.0;
  int retakes_last = 0;     // times the last step was retaken shorter
  double dt_taken = 0.0;    // the last step as taken
  // Half the bound on the next step: after a retake (doubles per step), or from the drift of the
  // held gaps (follow_held_drift); cap_from_drift: set by the drift (for the output only).
  double retake_cap = HUGE_VAL;
  bool cap_from_drift = false;

  bool resistance_varies() const;
  bool periodic() const
  {
    return scene.period[0] > 0.0 || scene.period[1] > 0.0 || scene.period[2] > 0.0;
  }
  void grow_scratch();
  // assembly (epd_assembly.cpp; contacts in epd_contacts.cpp)
  void set_states();
  void find_near_pairs();
  bool within_reach(int i, int j, double reach) const;
  void find_held();
  void find_lone();
  void find_groups();    // epd_group_substeps.cpp
  void assemble(double **x, bool midpoint);
  void add_self_resistances(double **x);
  void add_midpoint_surface_forces(double **x);
  void add_pair_terms(double **x, bool midpoint);
  void add_pair_contact(const NearPair &p, double **x, double r, double fnet);
  void add_pair_contacts(double **x);
  void add_wall_contacts();
  bool contact_lines(int i, int j, double **x, double del0[3], double del[3]);
  bool contact_partner(int i, int j) const;
  bool contact_holds(int i, int j, double gap) const;
  double capture_speed(int i, int j, double gap, double closing) const;
  double attraction_speed(int i, int j, double gap) const;
  // fpair (F_i = fpair del) of the van der Waals and/or double-layer force of a pair.
  // A switched-off force costs no call and no lookup.
  double surface_fpair(int i, int j, double gap, double r, bool with_vdw, bool with_dl) const
  {
    with_vdw = with_vdw && laws->vdw_on;
    with_dl = with_dl && laws->dlayer_on;
    return (with_vdw || with_dl) ? surface_fpair_of(i, j, gap, r, with_vdw, with_dl) : 0.0;
  }
  double surface_fpair_of(int i, int j, double gap, double r, bool with_vdw, bool with_dl) const;
  // step control (epd_step_control.cpp)
  double step_limit(bool at_run_start);
  void follow_captures();
  // the step (epd_advance.cpp)
  bool solve_step(double dt, bool may_retake);
  void advance_free(double dt, bool corrector);
  void brownian_forces(double dt);
  void add_brownian_forces();
  void project_held_gaps(double dt);
  void follow_held_drift(double dt);
  void remember_active_set();
  void warm_start_active_set();
  void clamp_moves();
  void check_finite_step(double dt);
  // events (epd_events.cpp)
  void locate_events(double dt, double t_start, std::vector<DepositionEvent> &events);
  void advance_lone(double dt, double t_start, std::vector<DepositionEvent> &events);
  void advance_groups(double dt, double t_start, std::vector<DepositionEvent> &events);
  void held_deposits(double dt, double t_start, std::vector<DepositionEvent> &events);
  void deposit(int i, double time, double what, const double *dx,
               std::vector<DepositionEvent> &events);
};

}    // namespace epd

#endif
