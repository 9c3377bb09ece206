/* What the integrator's algorithm (epd_integrate.h) sees of its host, host-independent: views of
   the host's per-atom arrays (row pointers such as double** work for LAMMPS and LIGGGHTS without
   copies), the interactions per type pair, the electrodes, the settings, and a small interface
   for ghost exchange and reductions, called per solver iteration or per step, never per pair.
   Also the named per-atom state that the host keeps for it (step history, deposition events),
   each with its own pack/unpack for restart files and communication. No LAMMPS header. */

#ifndef EPD_SCENE_H
#define EPD_SCENE_H

#include "epd_lone_approach.h"
#include "epd_physics.h"
#include "epd_step_solver.h"
#include "epd_tag.h"

#include <cmath>
#include <cstdint>
#include <string>
#include <vector>

namespace epd {

// Per-atom state of a step: how its velocity is known (free: integrated here; frozen: deposited
// and fixed; prescribed: outside the group, its own v), whether it has deposited, and whether it
// is frozen because it sleeps (deposit contact with sleep: at rest, fixed until disturbed).
enum AtomState : unsigned char {
  STATE_FROZEN = 1,
  STATE_PRESCRIBED = 2,
  STATE_DEPOSITED = 4,
  STATE_ASLEEP = 8
};
inline bool is_free(unsigned char s)
{
  return !(s & (STATE_FROZEN | STATE_PRESCRIBED));
}
inline bool is_frozen(unsigned char s)
{
  return s & STATE_FROZEN;
}
inline bool is_prescribed(unsigned char s)
{
  return s & STATE_PRESCRIBED;
}
inline bool is_deposited(unsigned char s)
{
  return s & STATE_DEPOSITED;
}
inline bool is_asleep(unsigned char s)
{
  return s & STATE_ASLEEP;
}

// A half or full neighbour list of the local atoms (LAMMPS NeighList layout); entries may carry
// special bits above `mask`. No list: ilist == nullptr.
struct NeighborView {
  int inum = 0;
  const int *ilist = nullptr;
  const int *numneigh = nullptr;
  int *const *firstneigh = nullptr;
  int mask = ~0;
};

// The host's atoms: local atoms first, then ghosts; omega and torque may be null.
struct SceneView {
  int nlocal = 0, nghost = 0;
  double **x = nullptr, **v = nullptr, **f = nullptr, **omega = nullptr, **torque = nullptr;
  const double *radius = nullptr, *rmass = nullptr;
  const int *type = nullptr, *mask = nullptr;
  const tag_t *tag = nullptr;
  int groupbit = 1;                      // atoms with mask & groupbit are integrated
  NeighborView neighbors;                // pairs within the interaction cut-offs plus skin
  double skin = 0.0;                     // neighbour skin (m)
  double period[3] = {0.0, 0.0, 0.0};    // box length of each periodic dimension, 0 if not
};

// Step history of one atom, one row of `StepHistory::size` doubles in the host's per-atom array
// (restart and exchange carry it): x and the explicit force at the end of the last step, whether
// they are set, and the secant stiffness and the resistance along the force change that the last
// step used.
struct StepHistory {
  static constexpr int size = 9;
  double x[3] = {0.0, 0.0, 0.0}, f[3] = {0.0, 0.0, 0.0};
  bool set = false;
  double stiffness = 0.0, resistance = 0.0;

  static StepHistory unpack(const double *row)
  {
    StepHistory h;
    for (int d = 0; d < 3; d++) {
      h.x[d] = row[d];
      h.f[d] = row[3 + d];
    }
    h.set = row[6] > 0.0;
    h.stiffness = row[7];
    h.resistance = row[8];
    return h;
  }
  void pack(double *row) const
  {
    for (int d = 0; d < 3; d++) {
      row[d] = x[d];
      row[3 + d] = f[d];
    }
    row[6] = set ? 1.0 : 0.0;
    row[7] = stiffness;
    row[8] = resistance;
  }
};

// Whether a gap is held at hmin (to round-off) by its contact; a gap within touching (1.5 hmin)
// but above this one is still closing (or opening).
inline bool gap_held(double gap, double hmin)
{
  return gap <= hmin * (1.0 + 1e-9);
}

// A deposition event: when, which atom, where its centre is, what it touched (an atom ID, or
// -1 - face for an electrode face).
struct DepositionEvent {
  static constexpr int size = 7;    // doubles of pack()
  double time = 0.0;
  tag_t id = 0;
  double radius = 0.0;
  double x[3] = {0.0, 0.0, 0.0};
  tag_t touched = 0;

  void pack(double *buf) const
  {
    buf[0] = time;
    buf[1] = (double) id;
    buf[2] = radius;
    for (int d = 0; d < 3; d++) buf[3 + d] = x[d];
    buf[6] = (double) touched;
  }
  static DepositionEvent unpack(const double *buf)
  {
    DepositionEvent e;
    e.time = buf[0];
    e.id = (tag_t) buf[1];
    e.radius = buf[2];
    for (int d = 0; d < 3; d++) e.x[d] = buf[3 + d];
    e.touched = (tag_t) buf[6];
    return e;
  }
};

// The host's per-atom state of the integrator (local atoms; it travels with them).
struct AtomRecords {
  double *deposit_time = nullptr;    // -1 until deposited
  double *touched = nullptr;         // what it deposited on: atom ID > 0, -1 - face
  double **history = nullptr;        // StepHistory rows
  double *rest_steps = nullptr;      // steps in a row at rest (sleep); >= sleep_steps: asleep
};

// The laws acting between two atom types.
struct TypePairLaws {
  bool lubricated = false, attracts = false, repels = false;
  PairVanDerWaals vdw;
  PairDoubleLayer dlayer;
};

// The pair interactions the integrator treats itself: whether each style is present, the
// lubrication law, and per type pair (types 1..ntypes) which laws act.
struct Interactions {
  bool lubrication_on = false, vdw_on = false, dlayer_on = false;
  PairLubrication lubrication;
  int ntypes = 0;
  std::vector<TypePairLaws> table;    // (ntypes + 1)^2

  void resize(int n)
  {
    ntypes = n;
    table.assign((size_t) (n + 1) * (n + 1), TypePairLaws());
  }
  TypePairLaws &at(int itype, int jtype) { return table[(size_t) itype * (ntypes + 1) + jtype]; }
  const TypePairLaws &at(int itype, int jtype) const
  {
    return table[(size_t) itype * (ntypes + 1) + jtype];
  }
};

// The field's drag parameters and the electrodes.
struct ElectrodeField {
  FieldParameters params;
  WallLubrication wall;
  bool wall_lubrication_on = true;
  std::vector<Electrode> walls;
};

struct IntegrateSettings {
  bool adapt = false;
  double xfrac = 0.1, dtmin = 0.0, dtmax = 0.0;
  bool freeze = false;                      // deposit freeze (false: deposit contact)
  double deposit_gap = kDefaultGapFloor;    // hmin of the deposition criterion
  double range_factor = 1.0;    // neighbours count for the step control when h <= range*max(R)
  bool inertia = true;          // false: overdamped, v = A^-1 G
  double temperature = 0.0;
  double kT = 0.0;    // Boltzmann constant times temperature (J)
  std::uint64_t seed = 0;
  double cg_tol = 1e-14;
  // The linear solver of the coupled system: direct (gathered, factorised), MINRES, or auto
  // (direct with deposit contact, whose deposits are connected contact networks; MINRES with
  // deposit freeze, whose systems are small clusters and lubricated pairs).
  enum class Solver : unsigned char { Auto, Minres, Direct } solver = Solver::Auto;
  bool substep = true;           // sub-steps of lone approaches (adapt, freeze)
  int group_size = 1;            // ... and of isolated groups of up to this many (1: none)
  bool catch_captures = true;    // a capture ends within one step (see step_limit)
  double max_move = HUGE_VAL;    // largest displacement per step (m)
  double friction = 0.0;         // Coulomb friction coefficient of the contacts (deposit contact)
  // Deposit contact: a deposited atom at rest (slower than rest_speed(), epd_physics.h)
  // and undisturbed for this many steps in a row sleeps: it is fixed, out of the solve and of
  // the step control, until an awake atom moving faster than that disturbs it (epd_sleep.cpp).
  // 0: never.
  int sleep_steps = 0;
  // The same bits on any number of ranks: exact global sums in the solve (epd_exact_sum.h) and
  // the EPD pair styles' forces summed per atom in the order of the partners' positions.
  bool reproducible = false;

  // Whether deposited atoms can sleep: deposit contact (with deposit freeze every deposited atom
  // is fixed anyway) without Brownian motion (the noise never rests).
  bool sleeping() const { return sleep_steps > 0 && !freeze && !(temperature > 0.0); }
  // Whether an atom with these records sleeps.
  bool asleep(double deposit_time, double rest_steps) const
  {
    return sleeping() && deposit_time >= 0.0 && rest_steps >= sleep_steps;
  }
};

// The host's communication: ghost exchange of per-atom arrays (SolverHost), reductions over all
// ranks in place, and stopping every rank with the message of the lowest flagged atom.
class Host : public SolverHost {
 public:
  virtual void forward_flags(unsigned char *flags) = 0;    // owners' AtomState to their ghosts
  virtual void min(double *values, int count) = 0;
  virtual void max(double *values, int count) = 0;
  // Collective: mine is the ID of this rank's flagged atom (0: none); if any rank flagged one,
  // all stop with the message of the lowest ID.
  virtual void stop_at_lowest(tag_t mine, const std::string &message) = 0;
};

}    // namespace epd

#endif
