/* fix epd/integrate: stiff-stable integrator of the EPD model. Stokes drag, electrode-wall and
   pair lubrication are integrated exactly/implicitly (see epd_integrator.h), all other forces
   explicitly; optional adaptive step, deposition (freeze or contact) and Brownian motion. */

#ifdef FIX_CLASS
// clang-format off
FixStyle(epd/integrate,FixEPDIntegrate);
// clang-format on
#else

#ifndef LMP_FIX_EPD_INTEGRATE_H
#define LMP_FIX_EPD_INTEGRATE_H

#include "epd_brownian.h"
#include "epd_integrator.h"
#include "epd_lone_approach.h"
#include "epd_physics.h"
#include "epd_step_solver.h"
#include "fix.h"

#include <cstdio>
#include <string>
#include <vector>

namespace LAMMPS_NS {

class FixEPDIntegrate : public Fix {
 public:
  FixEPDIntegrate(class LAMMPS *, int, char **);
  ~FixEPDIntegrate() override;

  int setmask() override;
  void init() override;
  void init_list(int, class NeighList *) override;
  void setup(int) override;
  void initial_integrate(int) override;
  void end_of_step() override;
  void reset_dt() override;
  double compute_scalar() override;
  double compute_vector(int) override;
  double memory_usage() override;

  void grow_arrays(int) override;
  void copy_arrays(int, int, int) override;
  void set_arrays(int) override;
  int pack_exchange(int, double *) override;
  int unpack_exchange(int, double *) override;
  int pack_restart(int, double *) override;
  void unpack_restart(int, int) override;
  int size_restart(int) override;
  int maxsize_restart() override;

  int pack_forward_comm(int, int *, double *, int, int *) override;
  void unpack_forward_comm(int, int, double *) override;
  int pack_reverse_comm(int, int, double *) override;
  void unpack_reverse_comm(int, int *, double *) override;

  // Per-atom state of a step (the `status` bits): how its velocity is known (free: integrated
  // here; frozen: deposited and fixed; prescribed: outside the group, its own v) and whether it
  // has deposited.
  enum StateFlag : unsigned char { STATE_FROZEN = 1, STATE_PRESCRIBED = 2, STATE_DEPOSITED = 4 };

 private:
  enum DepositMode { DEPOSIT_CONTACT, DEPOSIT_FREEZE };

  // settings
  bool adapt;
  double xfrac, dtmin, dtmax;
  DepositMode deposit_mode;
  double deposit_gap;     // hmin of the deposition criterion
  double range_factor;    // neighbours count for the step control when h <= range*max(Ri,Rj)
  bool inertia;           // false: overdamped, v = A^-1 G (the ablation without inertia)
  double temperature;
  std::uint64_t seed;
  std::string log_name;
  FILE *log_fp;
  double cg_tol;
  int cg_maxiter;

  class FixEPDField *field;
  class PairEPDLubricate *lubricate;
  class PairEPDVdW *vdw;
  class PairEPDYukawa *dlayer = nullptr;    // double layer: a surface force like van der Waals
  class NeighList *list;

  // per-atom persistent state (exchanged with atoms and kept in restarts)
  double *deposit_time;    // -1 until deposited (the per-atom vector output)
  double *touched;         // what it deposited on: atom id > 0, -1-face for an electrode face
  double **previous;       // x and explicit f at the previous step, and whether they are set

  // per-atom scratch of the current step (local + ghost)
  int nmax_scratch;
  unsigned char *status;     // StateFlag bits, forward-communicated
  double **resistance;       // self-resistance A: xx yy zz xy xz yz
  double **fext;             // explicit force + coupling to prescribed/frozen neighbours
  double **fheld;            // explicit force with the adhesion of touching contacts cancelled
  double **fstiff;           // explicit force whose stiffness the step resolves (no van der Waals)
  double **vterm;            // terminal velocity A^-1 force, for the step control
  double **vbound;           // velocity the step control follows (captures as if caught)
  double **vnew, **vpred;    // the step's new v; the predictor's (a guess)
  double **disp, **half, **xmid;    // the step's displacement, midpoint
  double **fbrown;                  // the step's random force (Brownian), drawn at its start
  bool resistance_varies;           // walls or pair lubrication: resistances depend on position
  std::vector<epd::ExponentialStep> steps;
  std::vector<unsigned char> free_flag;       // per local atom: integrated here
  std::vector<unsigned char> constrained;     // per local atom: moved by a contact this step
  std::vector<unsigned char> held;            // per local atom: touching at the step's start
  std::vector<unsigned char> on_deposit;      // ... touching the deposit or an electrode
  std::vector<unsigned char> lone;            // per local atom: sub-stepped alone (see find_lone)
  std::vector<int> near_first, near_count;    // per local atom: its run of entries in `near`
  bool substep;                               // sub-steps of lone approaches (adapt, freeze)
  bool catch_captures;                        // a capture ends within one step (see step_limit)
  bigint substeps_last;                       // sub-steps taken in the last step (global)

  // Pairs within reach of any interaction, found once per step at its start and reused by the
  // midpoint pass and the step control.
  struct NearPair {
    int i, j;
    bool touching;    // a contact held at the start of the step (gap <= 1.5 hmin)
  };
  std::vector<NearPair> near;
  std::vector<double> capture_closing;      // per near pair: closing speed of a capture, or 0
  std::vector<epd::Coupling> couplings;     // lubrication between two free atoms
  std::vector<epd::Coupling> lubricated;    // every lubricated pair of a free atom at the step's
                                            // start (any partner): the pairs of Brownian forces
  std::vector<epd::Contact> contacts;       // contact constraints (held and candidates)
  std::vector<double> held_shift;           // project_held_gaps: the moves of the projection
  epd::StepSolver solver;

  // communication of the solver's flat per-atom arrays
  class Host : public epd::SolverHost {
   public:
    explicit Host(FixEPDIntegrate *f) : fix(f) {}
    void forward(double *values, int width) override;
    void reverse_sum(double *values, int width) override;
    void sum(double *values, int count) override;

   private:
    FixEPDIntegrate *fix;
  };
  Host host;
  int comm_mode, comm_width;
  double **comm_vec;
  double *comm_flat;
  enum { COMM_STATUS, COMM_VEC3, COMM_FLAT };
  friend class Host;

  // diagnostics
  int last_cg_iterations;
  double last_cg_residual;
  bigint ncoupled_global;
  double dt_next;
  tagint limit_tag;                  // atom whose constraint set the last adaptive step
  int limit_kind;                    // which constraint: see LimitKind
  double max_move, max_move_user;    // largest displacement per step (default: half the skin)
  int last_clamped;                  // atoms whose displacement was limited in the last step
  enum LimitKind {
    LIMIT_NONE,
    LIMIT_SKIN,
    LIMIT_WALL,
    LIMIT_PAIR,
    LIMIT_STIFFNESS,
    LIMIT_SLIDE,
    LIMIT_BROWNIAN
  };

  void grow_scratch();
  void destroy_scratch();
  void find_near_pairs();
  void find_held();
  void find_lone();
  // A deposition event: when, which atom, where its centre is, what it touched (an atom ID,
  // or -1 - face for an electrode face xlo xhi ylo yhi zlo zhi).
  struct DepositionEvent {
    double time;
    tagint id;
    double radius;
    double x[3];
    tagint touched;
  };
  void advance_lone(double dt, double t_start, std::vector<DepositionEvent> &events);
  void held_deposits(double dt, double t_start, std::vector<DepositionEvent> &events);
  double wall_coord(int dim, int side) const;
  void assemble(double **x, bool midpoint);
  void add_contacts(double **x, bool midpoint);
  void advance_free(double dt, bool corrector);
  void brownian_forces(double dt);
  void add_brownian_forces();
  void project_held_gaps(double dt);
  double step_limit(bool at_run_start);
  void choose_dt(bool at_run_start);
  void deposit(int i, double time, double what, const double *dx,
               std::vector<DepositionEvent> &events);
  int record_events(const std::vector<DepositionEvent> &events);    // returns the global count
  void forward_vec3(double **vec);
  bool contact_partner(int i, int j) const;
  bool contact_holds(int i, int j, double gap) const;
  bool capturing(int i, int j, double gap, double closing) const;
  // fpair (F_i = fpair del) of the van der Waals and/or double-layer force of a pair.
  double surface_fpair(int i, int j, double gap, double r, bool with_vdw, bool with_dl) const;
  double count_resting();
  void check_finite_step(double dt);
};

}    // namespace LAMMPS_NS

#endif
#endif
