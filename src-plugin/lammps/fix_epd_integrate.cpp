#include "fix_epd_integrate.h"

#include "epd_lammps_common.h"
#include "fix_epd_field.h"
#include "pair_epd_lubricate.h"
#include "pair_epd_vdw.h"

#include "atom.h"
#include "comm.h"
#include "domain.h"
#include "error.h"
#include "force.h"
#include "group.h"
#include "memory.h"
#include "modify.h"
#include "neigh_list.h"
#include "neighbor.h"
#include "output.h"
#include "pair.h"
#include "update.h"
#include "utils.h"

#include <algorithm>
#include <cmath>
#include <cstring>

using namespace LAMMPS_NS;
using namespace FixConst;

static const char *const STYLE = "Fix epd/integrate";
// previous x (3), previous explicit f (3), set flag, last secant stiffness and resistance along it
static constexpr int NPREV = 9;
static constexpr int NPERATOM = 2 + NPREV;
static constexpr double DEPOSITED = 4.0;    // added to the status of deposited atoms

namespace {
inline bool is_free(double status)
{
  return status == 0.0 || status == DEPOSITED;
}
inline bool is_deposited(double status)
{
  return status >= DEPOSITED;
}
}    // namespace

FixEPDIntegrate::FixEPDIntegrate(LAMMPS *lmp, int narg, char **arg) :
    Fix(lmp, narg, arg), adapt(false), xfrac(0.1), dtmin(0.0), dtmax(0.0),
    deposit_mode(DEPOSIT_CONTACT), deposit_gap(epd::kDefaultGapFloor), range_factor(1.0),
    inertia(true), temperature(0.0), seed(0), log_fp(nullptr), cg_tol(1e-14), cg_maxiter(500),
    field(nullptr), lubricate(nullptr), vdw(nullptr), list(nullptr), deposit_time(nullptr),
    touched(nullptr), previous(nullptr), nmax_scratch(0), status(nullptr), resistance(nullptr),
    fext(nullptr), vterm(nullptr), cg_x(nullptr), cg_r(nullptr), cg_z(nullptr), cg_p(nullptr),
    cg_q(nullptr), vnew(nullptr), disp(nullptr), half(nullptr), xmid(nullptr),
    resistance_varies(false), comm_mode(COMM_STATUS), comm_vec(nullptr), last_cg_iterations(0),
    last_cg_residual(0.0), ncoupled_global(0), dt_next(0.0), limit_tag(0), limit_kind(0),
    max_move(0.0), max_move_user(0.0), last_clamped(0)
{
  time_integrate = 1;
  scalar_flag = 1;
  extscalar = 0;
  vector_flag = 1;
  size_vector = 7;
  extvector = 0;
  global_freq = 1;
  peratom_flag = 1;
  size_peratom_cols = 0;
  peratom_freq = 1;
  restart_peratom = 1;
  comm_forward = 3;
  nevery = 1;

  log_name = std::string("deposition.") + id + ".log";
  const std::string cmd = "fix epd/integrate";
  auto number = [&](const char *key, int index) {
    return EPD::parse_number(lmp, cmd, key, narg, arg, index);
  };
  auto positive = [&](const char *key, int index, bool allow_zero = false) {
    return EPD::parse_positive(lmp, cmd, STYLE, key, narg, arg, index, allow_zero);
  };

  bool have_seed = false;
  int iarg = 3;
  while (iarg < narg) {
    const char *key = arg[iarg];
    if (strcmp(key, "adapt") == 0) {
      xfrac = number("adapt xfrac", iarg + 1);
      dtmin = number("adapt dtmin", iarg + 2);
      dtmax = number("adapt dtmax", iarg + 3);
      if (!(xfrac > 0.0 && xfrac < 1.0))
        error->all(FLERR, "{} adapt xfrac must be in (0, 1), got {}", STYLE, arg[iarg + 1]);
      if (!(dtmin > 0.0))
        error->all(FLERR, "{} adapt dtmin must be > 0, got {}", STYLE, arg[iarg + 2]);
      if (!(dtmax >= dtmin))
        error->all(FLERR, "{} adapt dtmax must be >= dtmin, got {}", STYLE, arg[iarg + 3]);
      adapt = true;
      iarg += 4;
    } else if (strcmp(key, "deposit") == 0) {
      if (iarg + 1 >= narg)
        error->all(FLERR, "Illegal {} command: deposit expects freeze or contact", cmd);
      if (strcmp(arg[iarg + 1], "freeze") == 0)
        deposit_mode = DEPOSIT_FREEZE;
      else if (strcmp(arg[iarg + 1], "contact") == 0)
        deposit_mode = DEPOSIT_CONTACT;
      else
        error->all(FLERR, "{} deposit must be freeze or contact, got {}", STYLE, arg[iarg + 1]);
      iarg += 2;
    } else if (strcmp(key, "hmin") == 0) {
      deposit_gap = positive(key, iarg + 1);
      iarg += 2;
    } else if (strcmp(key, "range") == 0) {
      range_factor = positive(key, iarg + 1);
      iarg += 2;
    } else if (strcmp(key, "temperature") == 0) {
      temperature = positive(key, iarg + 1, true);
      iarg += 2;
    } else if (strcmp(key, "seed") == 0) {
      const double s = number(key, iarg + 1);
      if (!(s > 0.0) || s != std::floor(s))
        error->all(FLERR, "{} seed must be a positive integer, got {}", STYLE, arg[iarg + 1]);
      seed = (std::uint64_t) s;
      have_seed = true;
      iarg += 2;
    } else if (strcmp(key, "log") == 0) {
      if (iarg + 1 >= narg) error->all(FLERR, "Illegal {} command: log expects a file name", cmd);
      log_name = arg[iarg + 1];
      iarg += 2;
    } else if (strcmp(key, "inertia") == 0) {
      if (iarg + 1 >= narg) error->all(FLERR, "Illegal {} command: inertia expects yes or no", cmd);
      inertia = utils::logical(FLERR, arg[iarg + 1], false, lmp) == 1;
      iarg += 2;
    } else if (strcmp(key, "max_move") == 0) {
      max_move_user = positive(key, iarg + 1);
      iarg += 2;
    } else if (strcmp(key, "cg_tol") == 0) {
      cg_tol = positive(key, iarg + 1);
      iarg += 2;
    } else {
      error->all(FLERR, "Unknown fix epd/integrate keyword: {}", key);
    }
  }
  if (temperature > 0.0 && !have_seed)
    error->all(FLERR, "{} temperature requires the seed keyword", STYLE);
  EPD::require_si_and_spheres(lmp, STYLE);

  FixEPDIntegrate::grow_arrays(atom->nmax);
  atom->add_callback(Atom::GROW);
  atom->add_callback(Atom::RESTART);
  for (int i = 0; i < atom->nlocal; i++) set_arrays(i);

  if (comm->me == 0 && log_name != "none") {
    log_fp = fopen(log_name.c_str(), "a");
    if (!log_fp) error->one(FLERR, "{} cannot open deposition log {}", STYLE, log_name);
    fputs("# time(s) id radius(m) x y z touched (atom id; -1..-6 electrode xlo xhi ylo yhi zlo "
          "zhi)\n",
          log_fp);
    fflush(log_fp);
  }
}

FixEPDIntegrate::~FixEPDIntegrate()
{
  if (log_fp) fclose(log_fp);
  atom->delete_callback(id, Atom::GROW);
  atom->delete_callback(id, Atom::RESTART);
  memory->destroy(deposit_time);
  memory->destroy(touched);
  memory->destroy(previous);
  destroy_scratch();
}

int FixEPDIntegrate::setmask()
{
  return INITIAL_INTEGRATE | END_OF_STEP;
}

void FixEPDIntegrate::init()
{
  EPD::require_si_and_spheres(lmp, STYLE);
  auto fields = modify->get_fix_by_style("^epd/field");
  if (fields.size() != 1)
    error->all(FLERR, "{} requires exactly one fix epd/field (found {})", STYLE, fields.size());
  field = dynamic_cast<FixEPDField *>(fields[0]);

  int missing = 0;
  for (int i = 0; i < atom->nlocal; i++)
    if ((atom->mask[i] & groupbit) && !(atom->mask[i] & field->groupbit)) missing = 1;
  int any_missing = 0;
  MPI_Allreduce(&missing, &any_missing, 1, MPI_INT, MPI_MAX, world);
  if (any_missing)
    error->all(FLERR, "{}: every atom of group {} must be in the group of fix epd/field {}", STYLE,
               group->names[igroup], field->id);

  lubricate = dynamic_cast<PairEPDLubricate *>(force->pair_match("^epd/lubricate", 0));
  vdw = dynamic_cast<PairEPDVdW *>(force->pair_match("^epd/vdw", 0));
  if (!comm->ghost_velocity)
    error->all(FLERR, "{} requires ghost atoms store velocity: use comm_modify vel yes", STYLE);

  if (force->pair) neighbor->add_request(this, NeighConst::REQ_FULL);
  resistance_varies = (!field->wall_list().empty() && field->wall_lubrication_enabled()) ||
                      lubricate != nullptr || vdw != nullptr;
  dt_next = update->dt;
}

void FixEPDIntegrate::init_list(int, NeighList *ptr)
{
  list = ptr;
}

/* ----------------------------------------------------------------------------------------------
   scratch arrays over local + ghost atoms
------------------------------------------------------------------------------------------------- */

void FixEPDIntegrate::destroy_scratch()
{
  memory->destroy(status);
  memory->destroy(resistance);
  for (double ***vec :
       {&fext, &vterm, &cg_x, &cg_r, &cg_z, &cg_p, &cg_q, &vnew, &disp, &half, &xmid})
    memory->destroy(*vec);
}

void FixEPDIntegrate::grow_scratch()
{
  if (atom->nmax <= nmax_scratch) return;
  nmax_scratch = atom->nmax;
  destroy_scratch();
  memory->create(status, nmax_scratch, "epd/integrate:status");
  memory->create(resistance, nmax_scratch, 6, "epd/integrate:resistance");
  for (double ***vec :
       {&fext, &vterm, &cg_x, &cg_r, &cg_z, &cg_p, &cg_q, &vnew, &disp, &half, &xmid})
    memory->create(*vec, nmax_scratch, 3, "epd/integrate:scratch");
}

/* ----------------------------------------------------------------------------------------------
   The linear system of the coming step, from the state at the end of the current one:
   self-resistances, explicit forces (plus lubrication with atoms of known velocity), the list
   of lubricated pairs of two free atoms, and terminal velocities for the step control.
------------------------------------------------------------------------------------------------- */

void FixEPDIntegrate::assemble(double **x, bool midpoint)
{
  grow_scratch();
  double **v = atom->v;
  double **f = atom->f;
  const double *radius = atom->radius;
  const double *rmass = atom->rmass;
  const int *mask = atom->mask;
  const int *type = atom->type;
  const int nlocal = atom->nlocal;

  if (!midpoint) {
    for (int i = 0; i < nlocal; i++) {
      double s = (mask[i] & groupbit) ? FREE : PRESCRIBED;
      if (s == FREE && deposit_time[i] >= 0.0 && deposit_mode == DEPOSIT_FREEZE) s = FROZEN;
      if (deposit_time[i] >= 0.0) s += DEPOSITED;
      status[i] = s;
    }
    comm_mode = COMM_STATUS;
    comm->forward_comm(this, 1);
  }

  const epd::FieldParameters &fp = field->field_parameters();
  const epd::WallLubrication &wall = field->wall_lubrication();
  for (int i = 0; i < nlocal; i++) {
    for (int k = 0; k < 6; k++) resistance[i][k] = 0.0;
    for (int d = 0; d < 3; d++) fext[i][d] = 0.0;
    if (!is_free(status[i])) continue;
    const double gamma = epd::stokes_resistance(fp.viscosity, radius[i]);
    for (int d = 0; d < 3; d++) {
      resistance[i][d] = gamma;
      fext[i][d] = f[i][d];
    }
    for (const FixEPDField::Wall &w : field->wall_list()) {
      const double gap = w.side * (x[i][w.dim] - w.coord) - radius[i];
      if (field->wall_lubrication_enabled() && wall.acts(radius[i], gap))
        resistance[i][w.dim] += wall.resistance(radius[i], gap);
    }
  }

  // At the midpoint, the van der Waals attraction (explicit, steep near contact) is taken at the
  // midpoint too, which makes a capture second order like the lubrication.
  if (midpoint && vdw && list) {
    double **x0 = atom->x;
    for (int ii = 0; ii < list->inum; ii++) {
      const int i = list->ilist[ii];
      if (!is_free(status[i])) continue;
      const int *jlist = list->firstneigh[i];
      for (int jj = 0; jj < list->numneigh[i]; jj++) {
        const int j = jlist[jj] & NEIGHMASK;
        if (!vdw->acts_on_types(type[i], type[j])) continue;
        const epd::PairVanDerWaals pair = vdw->evaluator(type[i], type[j]);
        for (int k = 0; k < 2; k++) {
          double **pos = (k == 0) ? x : x0;
          const double sign = (k == 0) ? 1.0 : -1.0;
          const double del[3] = {pos[i][0] - pos[j][0], pos[i][1] - pos[j][1],
                                 pos[i][2] - pos[j][2]};
          const double r = sqrt(del[0] * del[0] + del[1] * del[1] + del[2] * del[2]);
          const double gap = r - radius[i] - radius[j];
          if (r == 0.0 || !pair.acts(radius[i], radius[j], gap)) continue;
          const double fpair = pair.force_over_r(radius[i], radius[j], gap, r);
          for (int d = 0; d < 3; d++) fext[i][d] += sign * fpair * del[d];
        }
      }
    }
  }

  couplings.clear();
  if (list && lubricate) {
    const epd::PairLubrication lub = lubricate->lubrication();
    for (int ii = 0; ii < list->inum; ii++) {
      const int i = list->ilist[ii];
      if (!is_free(status[i])) continue;
      const int *jlist = list->firstneigh[i];
      for (int jj = 0; jj < list->numneigh[i]; jj++) {
        const int j = jlist[jj] & NEIGHMASK;
        if (!lubricate->acts_on_types(type[i], type[j])) continue;
        const double del[3] = {x[i][0] - x[j][0], x[i][1] - x[j][1], x[i][2] - x[j][2]};
        const double r = sqrt(del[0] * del[0] + del[1] * del[1] + del[2] * del[2]);
        const double gap = r - radius[i] - radius[j];
        if (r == 0.0 || !lub.acts(radius[i], radius[j], gap)) continue;
        const double beta = lub.resistance(radius[i], radius[j], gap);
        const double n[3] = {del[0] / r, del[1] / r, del[2] / r};
        double *a = resistance[i];
        a[0] += beta * n[0] * n[0];
        a[1] += beta * n[1] * n[1];
        a[2] += beta * n[2] * n[2];
        a[3] += beta * n[0] * n[1];
        a[4] += beta * n[0] * n[2];
        a[5] += beta * n[1] * n[2];
        if (is_free(status[j])) {
          couplings.push_back({i, j, beta, {n[0], n[1], n[2]}});
        } else {
          // A neighbour of known velocity (deposited, or outside the group) drags along.
          const double vn = n[0] * v[j][0] + n[1] * v[j][1] + n[2] * v[j][2];
          for (int d = 0; d < 3; d++) fext[i][d] += beta * vn * n[d];
        }
      }
    }
  }
  coupled.clear();
  for (const Coupling &c : couplings)
    if (coupled.empty() || coupled.back() != c.i) coupled.push_back(c.i);
  bigint ncoupled = couplings.size();
  MPI_Allreduce(&ncoupled, &ncoupled_global, 1, MPI_LMP_BIGINT, MPI_SUM, world);
  ncoupled_global /= 2;    // the full list holds each pair twice

  steps.resize(nlocal);
  for (int i = 0; i < nlocal; i++) {
    if (!is_free(status[i])) {
      const double scale = (status[i] == FROZEN || status[i] == FROZEN + DEPOSITED) ? 0.0 : 1.0;
      for (int d = 0; d < 3; d++) vterm[i][d] = scale * v[i][d];
      continue;
    }
    const double *a = resistance[i];
    const double a3[3][3] = {{a[0], a[3], a[4]}, {a[3], a[1], a[5]}, {a[4], a[5], a[2]}};
    const double mass = inertia ? rmass[i] + epd::added_mass(radius[i], fp.fluid_density) : 0.0;
    steps[i] = epd::ExponentialStep(a3, mass);
    steps[i].terminal(fext[i], vterm[i]);
  }
}

/* ----------------------------------------------------------------------------------------------
   Largest step allowed on this rank: no free atom moves more than xfrac of its radius, closes
   more than xfrac of a gap (electrode or interacting neighbour), or outruns the stiffness of its
   explicit forces (secant estimate from the last step).
------------------------------------------------------------------------------------------------- */

double FixEPDIntegrate::step_limit(bool at_run_start)
{
  double **x = atom->x;
  double **v = atom->v;
  double **f = atom->f;
  const double *radius = atom->radius;
  const int nlocal = atom->nlocal;
  const tagint *tag = atom->tag;
  double limit = HUGE_VAL;
  limit_tag = 0;
  limit_kind = 0;
  auto consider = [&](double bound, tagint who, int kind) {
    if (bound < limit) {
      limit = bound;
      limit_tag = who;
      limit_kind = kind;
    }
  };

  forward_vec3(vterm);

  // Terminal velocities for the speed bound: along the normal of a pair held together by
  // hold_free_contacts() a particle moves with its partner, whatever the attraction between them.
  double **vfree = cg_z;
  for (int i = 0; i < nlocal; i++) {
    for (int d = 0; d < 3; d++) vfree[i][d] = vterm[i][d];
    if (deposit_mode != DEPOSIT_FREEZE || !list || !is_free(status[i])) continue;
    const int *jlist = list->firstneigh[i];
    for (int jj = 0; jj < list->numneigh[i]; jj++) {
      const int j = jlist[jj] & NEIGHMASK;
      if (is_deposited(status[j])) continue;
      double n[3] = {x[i][0] - x[j][0], x[i][1] - x[j][1], x[i][2] - x[j][2]};
      const double r = sqrt(n[0] * n[0] + n[1] * n[1] + n[2] * n[2]);
      if (r == 0.0 || r - radius[i] - radius[j] > (1.0 + xfrac) * deposit_gap) continue;
      for (double &c : n) c /= r;
      const double excess = (vfree[i][0] - v[j][0]) * n[0] + (vfree[i][1] - v[j][1]) * n[1] +
                            (vfree[i][2] - v[j][2]) * n[2];
      for (int d = 0; d < 3; d++) vfree[i][d] -= excess * n[d];
    }
  }

  for (int i = 0; i < nlocal; i++) {
    if (!is_free(status[i])) continue;
    const double speed = std::max(
        sqrt(v[i][0] * v[i][0] + v[i][1] * v[i][1] + v[i][2] * v[i][2]),
        sqrt(vfree[i][0] * vfree[i][0] + vfree[i][1] * vfree[i][1] + vfree[i][2] * vfree[i][2]));
    consider(epd::step_bound(xfrac, radius[i], speed), tag[i], LIMIT_RADIUS);
    for (const FixEPDField::Wall &w : field->wall_list()) {
      // Closing allowed per step: xfrac of the gap, but never less than xfrac*hmin, so that a
      // gap collapsing under attraction is crossed in a few steps instead of ever more.
      const double gap = w.side * (x[i][w.dim] - w.coord) - radius[i];
      const double closing = std::max({0.0, -w.side * v[i][w.dim], -w.side * vterm[i][w.dim]});
      consider(epd::step_bound(xfrac, std::max(gap, deposit_gap), closing), tag[i], LIMIT_WALL);
    }
    // Secant stiffness of the explicit forces and the resistance along the direction in which
    // they changed (a stiff contact along a lubricated normal relaxes slowly). What a step used
    // is kept, so that the first step of a restarted or continued run is the same.
    double *prev = previous[i];
    if (prev[6] > 0.0 && !at_run_start) {
      double dx2 = 0.0, df2 = 0.0, df[3];
      for (int d = 0; d < 3; d++) {
        df[d] = f[i][d] - prev[3 + d];
        dx2 += (x[i][d] - prev[d]) * (x[i][d] - prev[d]);
        df2 += df[d] * df[d];
      }
      prev[7] = prev[8] = 0.0;
      if (dx2 > 0.0 && df2 > 0.0) {
        const double *a = resistance[i];
        const double adf[3] = {a[0] * df[0] + a[3] * df[1] + a[4] * df[2],
                               a[3] * df[0] + a[1] * df[1] + a[5] * df[2],
                               a[4] * df[0] + a[5] * df[1] + a[2] * df[2]};
        prev[7] = sqrt(df2 / dx2);
        prev[8] = (df[0] * adf[0] + df[1] * adf[1] + df[2] * adf[2]) / df2;
      }
    }
    if (prev[7] > 0.0) {
      const double stiffness = prev[7];
      const double relax = std::max(prev[8] / stiffness, sqrt(steps[i].mass / stiffness));
      consider(xfrac * relax, tag[i], LIMIT_STIFFNESS);
    }
  }

  if (list) {
    for (int ii = 0; ii < list->inum; ii++) {
      const int i = list->ilist[ii];
      if (!is_free(status[i])) continue;
      const int *jlist = list->firstneigh[i];
      for (int jj = 0; jj < list->numneigh[i]; jj++) {
        const int j = jlist[jj] & NEIGHMASK;
        const double del[3] = {x[i][0] - x[j][0], x[i][1] - x[j][1], x[i][2] - x[j][2]};
        const double r = sqrt(del[0] * del[0] + del[1] * del[1] + del[2] * del[2]);
        const double gap = r - radius[i] - radius[j];
        if (r == 0.0 || gap > range_factor * std::max(radius[i], radius[j])) continue;
        // Pairs held at hmin by hold_free_contacts() need no resolving.
        if (deposit_mode == DEPOSIT_FREEZE && !is_deposited(status[j]) &&
            gap <= (1.0 + xfrac) * deposit_gap)
          continue;
        double now = 0.0, terminal = 0.0;
        for (int d = 0; d < 3; d++) {
          now += (v[i][d] - v[j][d]) * del[d] / r;
          terminal += (vterm[i][d] - vterm[j][d]) * del[d] / r;
        }
        consider(
            epd::step_bound(xfrac, std::max(gap, deposit_gap), std::max({0.0, -now, -terminal})),
            tag[i], LIMIT_PAIR);
      }
    }
  }
  return limit;
}

void FixEPDIntegrate::choose_dt(bool at_run_start)
{
  const double local = step_limit(at_run_start);
  double global = HUGE_VAL;
  MPI_Allreduce(&local, &global, 1, MPI_DOUBLE, MPI_MIN, world);
  // Which atom and which constraint set the step (lowest id among ties), for the output.
  double who[2] = {HUGE_VAL, 0.0}, whoall[2];
  if (local == global && limit_tag > 0) who[0] = (double) limit_tag;
  MPI_Allreduce(who, whoall, 1, MPI_DOUBLE, MPI_MIN, world);
  who[1] = (who[0] == whoall[0]) ? limit_kind : 0.0;
  MPI_Allreduce(&who[1], &whoall[1], 1, MPI_DOUBLE, MPI_MAX, world);
  limit_tag = (whoall[0] < HUGE_VAL) ? (tagint) whoall[0] : 0;
  limit_kind = (int) whoall[1];
  const double dt = std::min(dtmax, std::max(dtmin, global));
  dt_next = dt;
  if (dt == update->dt) return;
  update->update_time();
  update->dt = dt;
  update->dt_default = 0;
  if (force->pair) force->pair->reset_dt();
  for (auto &ifix : modify->get_fix_list()) ifix->reset_dt();
  output->reset_dt();
}

void FixEPDIntegrate::reset_dt() {}

/* ----------------------------------------------------------------------------------------------
   run start, step, end of step
------------------------------------------------------------------------------------------------- */

void FixEPDIntegrate::setup(int /*vflag*/)
{
  // Default largest move: the neighbour cut-off (a move up to it is followed by the next
  // neighbour-list build and ghost exchange), and less than half of any periodic box length.
  // Set here, after Neighbor::init().
  max_move = neighbor->cutneighmax;
  for (int d = 0; d < 3; d++)
    if (domain->periodicity[d]) max_move = std::min(max_move, 0.5 * domain->prd[d]);
  if (max_move_user > 0.0) max_move = max_move_user;
  if (!(max_move > 0.0)) max_move = HUGE_VAL;

  // An atom whose centre lies behind an electrode cannot be placed back unambiguously.
  const int nlocal = atom->nlocal;
  double **x = atom->x;
  for (int i = 0; i < nlocal; i++) {
    if (!(atom->mask[i] & groupbit)) continue;
    for (const FixEPDField::Wall &w : field->wall_list())
      if (w.side * (x[i][w.dim] - w.coord) < 0.0)
        error->one(FLERR, "{}: atom {} starts inside the electrode {}{} (centre behind the wall)",
                   STYLE, atom->tag[i], "xyz"[w.dim], w.side > 0 ? "lo" : "hi");
  }
  assemble(atom->x, false);

  // Atoms starting within hmin of an electrode are deposited at once.
  std::vector<double> events;
  const double now = update->atime + (update->ntimestep - update->atimestep) * update->dt;
  for (int i = 0; i < nlocal; i++) {
    if (!is_free(status[i]) || deposit_time[i] >= 0.0) continue;
    for (const FixEPDField::Wall &w : field->wall_list()) {
      const double gap = w.side * (x[i][w.dim] - w.coord) - atom->radius[i];
      if (gap > deposit_gap || deposit_time[i] >= 0.0) continue;
      deposit_time[i] = now;
      touched[i] = -1.0 - (2 * w.dim + (w.side > 0 ? 0 : 1));
      if (deposit_mode == DEPOSIT_FREEZE)
        for (int d = 0; d < 3; d++) atom->v[i][d] = 0.0;
      events.insert(events.end(), {now, (double) atom->tag[i], atom->radius[i], x[i][0], x[i][1],
                                   x[i][2], touched[i]});
    }
  }
  if (record_events(events) > 0) assemble(atom->x, false);
  if (adapt) choose_dt(true);
}

void FixEPDIntegrate::initial_integrate(int /*vflag*/)
{
  const double dt = update->dt;
  double **x = atom->x;
  double **v = atom->v;
  double **omega = atom->omega;
  double **torque = atom->torque;
  const double *radius = atom->radius;
  const double *rmass = atom->rmass;
  const tagint *tag = atom->tag;
  const int nlocal = atom->nlocal;

  // Pass 1 with the resistances at the start of the step; pass 2 with those at its midpoint,
  // which makes the position-dependent lubrication second order in the step.
  advance_free(dt, vnew, disp);
  if (resistance_varies) {
    for (int i = 0; i < nlocal; i++) {
      const double scale = is_free(status[i]) ? 0.5 : (status[i] == PRESCRIBED ? 0.5 * dt : 0.0);
      for (int d = 0; d < 3; d++) half[i][d] = scale * (is_free(status[i]) ? disp[i][d] : v[i][d]);
    }
    forward_vec3(half);
    const int nall = nlocal + atom->nghost;
    for (int i = 0; i < nall; i++)
      for (int d = 0; d < 3; d++) xmid[i][d] = x[i][d] + half[i][d];
    assemble(xmid, true);
    advance_free(dt, vnew, disp);
  }

  const double kT = force->boltz * temperature;
  const double t_start = update->atime + (update->ntimestep - 1 - update->atimestep) * dt;
  std::vector<double> events;

  for (int i = 0; i < nlocal; i++) {
    if (!is_free(status[i])) {
      if (status[i] == FROZEN || status[i] == FROZEN + DEPOSITED)
        for (int d = 0; d < 3; d++) v[i][d] = 0.0;
      continue;
    }
    for (int d = 0; d < 3; d++) v[i][d] = vnew[i][d];
    if (kT > 0.0) {
      double normals[6], dv[3], dxt[3];
      epd::counter_normals6(seed, (std::uint64_t) tag[i], (std::uint64_t) update->ntimestep,
                            normals);
      steps[i].thermal_kick(kT, normals, normals + 3, dv, dxt);
      for (int d = 0; d < 3; d++) {
        v[i][d] += dv[d];
        disp[i][d] += dxt[d];
      }
    }
  }

  if (deposit_mode == DEPOSIT_FREEZE) hold_free_contacts(dt);

  // Safeguard of very large fixed steps (as fix nve/limit): no atom moves more than max_move
  // in one step, so none jumps past the neighbour lists or out of a periodic box.
  int nclamped = 0;
  for (int i = 0; i < nlocal; i++) {
    if (!is_free(status[i])) continue;
    const double move =
        sqrt(disp[i][0] * disp[i][0] + disp[i][1] * disp[i][1] + disp[i][2] * disp[i][2]);
    if (move <= max_move) continue;
    for (int d = 0; d < 3; d++) disp[i][d] *= max_move / move;
    nclamped++;
  }
  MPI_Allreduce(&nclamped, &last_clamped, 1, MPI_INT, MPI_SUM, world);

  // Deposition events: the first time within the step at which the gap to an electrode or to a
  // deposited atom reaches hmin (linear in the step's displacement).
  for (int i = 0; i < nlocal; i++) {
    if (!is_free(status[i])) continue;
    double *dxi = disp[i];
    double first = 2.0, what = 0.0;
    if (deposit_time[i] < 0.0 || deposit_mode == DEPOSIT_FREEZE) {
      for (const FixEPDField::Wall &w : field->wall_list()) {
        const double g0 = w.side * (x[i][w.dim] - w.coord) - radius[i];
        const double g1 = g0 + w.side * dxi[w.dim];
        if (g1 > deposit_gap) continue;
        const double s = (g0 > deposit_gap) ? (g0 - deposit_gap) / (g0 - g1) : 0.0;
        if (s < first) {
          first = s;
          what = -1.0 - (2 * w.dim + (w.side > 0 ? 0 : 1));
        }
      }
      if (list) {
        const int *jlist = list->firstneigh[i];
        for (int jj = 0; jj < list->numneigh[i]; jj++) {
          const int j = jlist[jj] & NEIGHMASK;
          if (!is_deposited(status[j])) continue;
          double r0 = 0.0, r1 = 0.0;
          for (int d = 0; d < 3; d++) {
            const double del = x[i][d] - x[j][d];
            r0 += del * del;
            r1 += (del + dxi[d]) * (del + dxi[d]);
          }
          const double g0 = sqrt(r0) - radius[i] - radius[j];
          const double g1 = sqrt(r1) - radius[i] - radius[j];
          if (g1 > deposit_gap) continue;
          const double s = (g0 > deposit_gap) ? (g0 - deposit_gap) / (g0 - g1) : 0.0;
          if (s < first) {
            first = s;
            what = (double) atom->tag[j];
          }
        }
      }
    }
    if (first <= 1.0 && deposit_time[i] < 0.0) {
      deposit_time[i] = t_start + first * dt;
      touched[i] = what;
      if (deposit_mode == DEPOSIT_FREEZE) {
        for (int d = 0; d < 3; d++) {
          dxi[d] *= first;
          v[i][d] = 0.0;
        }
      }
      events.insert(events.end(), {deposit_time[i], (double) tag[i], radius[i], x[i][0] + dxi[0],
                                   x[i][1] + dxi[1], x[i][2] + dxi[2], what});
    }
    for (int d = 0; d < 3; d++) x[i][d] += dxi[d];

    if (omega && torque && !(deposit_mode == DEPOSIT_FREEZE && deposit_time[i] >= 0.0)) {
      const double moment = 0.4 * rmass[i] * radius[i] * radius[i];
      for (int d = 0; d < 3; d++) omega[i][d] += dt * torque[i][d] / moment;
    } else if (omega) {
      for (int d = 0; d < 3; d++) omega[i][d] = 0.0;
    }
  }
  record_events(events);
}

/* ----------------------------------------------------------------------------------------------
   With deposit freeze, two free particles that meet stick without overlapping: the step's
   displacements are projected so that no free-free gap closes below hmin (simultaneous Jacobi
   sweeps, the correction shared in inverse proportion to the Stokes resistance), and the
   velocities follow the projection. Their approach is then not resolved by tiny steps and the
   stiff contact force never acts; the pair drifts on together.
------------------------------------------------------------------------------------------------- */

void FixEPDIntegrate::hold_free_contacts(double /*dt*/)
{
  if (!list) return;
  double **x = atom->x;
  double **v = atom->v;
  const double *radius = atom->radius;
  const int nlocal = atom->nlocal;

  // The change of the gap of pair (i, j) over the step along the current line of centres
  // (linear in the displacements, so a large step cannot carry one particle through the
  // other), its gap now, and i's share of a correction.
  auto held_pair = [&](int i, int j, double n[3], double &gap, double &change, double &share) {
    if (is_deposited(status[j])) return false;    // a deposition event instead
    for (int d = 0; d < 3; d++) n[d] = x[i][d] - x[j][d];
    const double r = sqrt(n[0] * n[0] + n[1] * n[1] + n[2] * n[2]);
    gap = r - radius[i] - radius[j];
    if (r == 0.0 || gap > range_factor * std::max(radius[i], radius[j])) return false;
    for (int d = 0; d < 3; d++) n[d] /= r;
    change = 0.0;
    for (int d = 0; d < 3; d++) change += (disp[i][d] - disp[j][d]) * n[d];
    share = is_free(status[j]) ? radius[j] / (radius[i] + radius[j]) : 1.0;
    return true;
  };

  for (int sweep = 0; sweep < 50; sweep++) {
    forward_vec3(disp);
    int active = 0;
    for (int i = 0; i < nlocal; i++) {
      for (int d = 0; d < 3; d++) half[i][d] = 0.0;
      if (!is_free(status[i])) continue;
      const int *jlist = list->firstneigh[i];
      for (int jj = 0; jj < list->numneigh[i]; jj++) {
        double n[3], gap, change, share;
        if (!held_pair(i, jlist[jj] & NEIGHMASK, n, gap, change, share)) continue;
        // Stop the approach at hmin; a pair that starts closer (overlapping) is not pushed
        // apart, only kept from closing further. 1e-9 slack against endless round-off sweeps.
        const double deficit = std::min(gap, deposit_gap) - (gap + change);
        if (deficit <= 0.0) continue;
        for (int d = 0; d < 3; d++) half[i][d] += (1.0 + 1e-9) * deficit * share * n[d];
        active = 1;
      }
    }
    for (int i = 0; i < nlocal; i++)
      for (int d = 0; d < 3; d++) disp[i][d] += half[i][d];
    int any = 0;
    MPI_Allreduce(&active, &any, 1, MPI_INT, MPI_MAX, world);
    if (!any) break;
  }

  // Velocities: a held pair keeps no approaching normal velocity (an inelastic contact).
  for (int i = 0; i < nlocal; i++)
    for (int d = 0; d < 3; d++) cg_p[i][d] = v[i][d];
  forward_vec3(cg_p);
  for (int i = 0; i < nlocal; i++) {
    for (int d = 0; d < 3; d++) half[i][d] = 0.0;
    if (!is_free(status[i])) continue;
    const int *jlist = list->firstneigh[i];
    for (int jj = 0; jj < list->numneigh[i]; jj++) {
      const int j = jlist[jj] & NEIGHMASK;
      double n[3], gap, change, share;
      if (!held_pair(i, j, n, gap, change, share)) continue;
      if (gap + change > std::min(gap, deposit_gap) * (1.0 + 1e-6) + 1e-6 * deposit_gap) continue;
      double approach = 0.0;
      for (int d = 0; d < 3; d++) approach += (cg_p[i][d] - cg_p[j][d]) * n[d];
      if (approach >= 0.0) continue;
      for (int d = 0; d < 3; d++) half[i][d] -= share * approach * n[d];
    }
  }
  for (int i = 0; i < nlocal; i++)
    for (int d = 0; d < 3; d++) v[i][d] += half[i][d];
}

// New velocities (vout) and displacements (dx) of the free atoms for the assembled system.
void FixEPDIntegrate::advance_free(double dt, double **vout, double **dx)
{
  const int nlocal = atom->nlocal;
  for (int i = 0; i < nlocal; i++)
    if (is_free(status[i])) steps[i].set_step(dt);

  // The coupled system fixes the new velocities; the force each atom then feels over the step
  // includes the lubrication of its moving neighbours at those velocities.
  if (ncoupled_global > 0) {
    solve_coupled(dt);
    coupled_product(cg_x, cg_q);
  } else {
    last_cg_iterations = 0;
    last_cg_residual = 0.0;
  }
  for (int i = 0; i < nlocal; i++) {
    for (int d = 0; d < 3; d++) {
      vout[i][d] = atom->v[i][d];
      dx[i][d] = 0.0;
    }
    if (!is_free(status[i])) continue;
    double g[3];
    for (int d = 0; d < 3; d++) g[d] = fext[i][d] + (ncoupled_global > 0 ? cg_q[i][d] : 0.0);
    steps[i].advance(g, vout[i], dx[i]);
  }
}

void FixEPDIntegrate::end_of_step()
{
  assemble(atom->x, false);
  if (adapt) choose_dt(false);
  double **x = atom->x;
  double **f = atom->f;
  for (int i = 0; i < atom->nlocal; i++) {
    for (int d = 0; d < 3; d++) {
      previous[i][d] = x[i][d];
      previous[i][3 + d] = f[i][d];
    }
    previous[i][6] = 1.0;
  }
}

/* ----------------------------------------------------------------------------------------------
   Coupled velocities by preconditioned conjugate gradients on the SPD system
     (W^-1 - C) v1 = W^-1 E v0 + g,   W = (I - E) A^-1 per atom, C the lubrication coupling.
------------------------------------------------------------------------------------------------- */

void FixEPDIntegrate::coupled_product(double **in, double **out)
{
  forward_vec3(in);
  const int nlocal = atom->nlocal;
  for (int i = 0; i < nlocal; i++) out[i][0] = out[i][1] = out[i][2] = 0.0;
  for (const Coupling &c : couplings) {
    const double *p = in[c.j];
    const double pn = c.n[0] * p[0] + c.n[1] * p[1] + c.n[2] * p[2];
    for (int d = 0; d < 3; d++) out[c.i][d] += c.beta * pn * c.n[d];
  }
}

double FixEPDIntegrate::dot3(double **a, double **b)
{
  double local = 0.0, global = 0.0;
  for (int i : coupled) local += a[i][0] * b[i][0] + a[i][1] * b[i][1] + a[i][2] * b[i][2];
  MPI_Allreduce(&local, &global, 1, MPI_DOUBLE, MPI_SUM, world);
  return global;
}

// Only atoms with a lubricated free neighbour take part: for all others the uncoupled first
// guess is already exact.
void FixEPDIntegrate::solve_coupled(double /*dt*/)
{
  double **v = atom->v;

  // b = W^-1 E v0 + g (in cg_r for now) and the uncoupled solution E v0 + W g as first guess.
  for (int i : coupled) {
    double ev[3], wg[3], winv_ev[3];
    steps[i].apply_decay(v[i], ev);
    steps[i].apply_gain(fext[i], wg);
    steps[i].apply_inverse_gain(ev, winv_ev);
    for (int d = 0; d < 3; d++) {
      cg_r[i][d] = winv_ev[d] + fext[i][d];
      cg_x[i][d] = ev[d] + wg[d];
    }
  }
  const double bnorm = sqrt(dot3(cg_r, cg_r));

  // r = b - K x
  coupled_product(cg_x, cg_q);
  for (int i : coupled) {
    double kx[3];
    steps[i].apply_inverse_gain(cg_x[i], kx);
    for (int d = 0; d < 3; d++) cg_r[i][d] -= kx[d] - cg_q[i][d];
  }

  for (int i : coupled) {
    steps[i].apply_gain(cg_r[i], cg_z[i]);    // block-Jacobi preconditioner W
    for (int d = 0; d < 3; d++) cg_p[i][d] = cg_z[i][d];
  }
  double rz = dot3(cg_r, cg_z);
  double rnorm = sqrt(dot3(cg_r, cg_r));
  int iter = 0;
  while (rnorm > cg_tol * bnorm && iter < cg_maxiter) {
    coupled_product(cg_p, cg_q);
    for (int i : coupled) {
      double kp[3];
      steps[i].apply_inverse_gain(cg_p[i], kp);
      for (int d = 0; d < 3; d++) cg_q[i][d] = kp[d] - cg_q[i][d];
    }
    const double pq = dot3(cg_p, cg_q);
    if (!(pq > 0.0)) break;
    const double alpha = rz / pq;
    for (int i : coupled) {
      for (int d = 0; d < 3; d++) {
        cg_x[i][d] += alpha * cg_p[i][d];
        cg_r[i][d] -= alpha * cg_q[i][d];
      }
      steps[i].apply_gain(cg_r[i], cg_z[i]);
    }
    const double rz_new = dot3(cg_r, cg_z);
    const double beta = rz_new / rz;
    rz = rz_new;
    for (int i : coupled)
      for (int d = 0; d < 3; d++) cg_p[i][d] = cg_z[i][d] + beta * cg_p[i][d];
    rnorm = sqrt(dot3(cg_r, cg_r));
    iter++;
  }
  last_cg_iterations = iter;
  last_cg_residual = (bnorm > 0.0) ? rnorm / bnorm : 0.0;
}

/* ----------------------------------------------------------------------------------------------
   deposition log: events gathered on rank 0, sorted by time then id, written and flushed
------------------------------------------------------------------------------------------------- */

int FixEPDIntegrate::record_events(const std::vector<double> &events)
{
  int nlocal_values = (int) events.size();
  int ntotal = 0;
  MPI_Allreduce(&nlocal_values, &ntotal, 1, MPI_INT, MPI_SUM, world);
  if (ntotal == 0) return 0;
  std::vector<int> counts(comm->nprocs), displs(comm->nprocs, 0);
  MPI_Gather(&nlocal_values, 1, MPI_INT, counts.data(), 1, MPI_INT, 0, world);
  std::vector<double> all(comm->me == 0 ? ntotal : 0);
  if (comm->me == 0)
    for (int p = 1; p < comm->nprocs; p++) displs[p] = displs[p - 1] + counts[p - 1];
  MPI_Gatherv(events.data(), nlocal_values, MPI_DOUBLE, all.data(), counts.data(), displs.data(),
              MPI_DOUBLE, 0, world);
  const int nevents = ntotal / 7;
  if (comm->me != 0 || !log_fp) return nevents;
  std::vector<int> order(nevents);
  for (int k = 0; k < nevents; k++) order[k] = k;
  std::sort(order.begin(), order.end(), [&](int a, int b) {
    return all[7 * a] != all[7 * b] ? all[7 * a] < all[7 * b] : all[7 * a + 1] < all[7 * b + 1];
  });
  for (int k : order) {
    const double *e = &all[7 * k];
    utils::print(log_fp, "{:.17g} {} {:.17g} {:.17g} {:.17g} {:.17g} {}\n", e[0], (bigint) e[1],
                 e[2], e[3], e[4], e[5], (bigint) e[6]);
  }
  fflush(log_fp);
  return nevents;
}

/* ----------------------------------------------------------------------------------------------
   output
------------------------------------------------------------------------------------------------- */

double FixEPDIntegrate::compute_scalar()
{
  double local = 0.0, global = 0.0;
  for (int i = 0; i < atom->nlocal; i++)
    if ((atom->mask[i] & groupbit) && deposit_time[i] >= 0.0) local += 1.0;
  MPI_Allreduce(&local, &global, 1, MPI_DOUBLE, MPI_SUM, world);
  return global;
}

double FixEPDIntegrate::compute_vector(int n)
{
  switch (n) {
    case 0:
      return dt_next;
    case 1:
      return last_cg_iterations;
    case 2:
      return last_cg_residual;
    case 3:
      return (double) ncoupled_global;
    case 4:
      return (double) limit_tag;
    case 5:
      return (double) limit_kind;
    default:
      return (double) last_clamped;
  }
}

double FixEPDIntegrate::memory_usage()
{
  double bytes = (double) atom->nmax * NPERATOM * sizeof(double);
  bytes += (double) nmax_scratch * (1 + 6 + 3 * 11) * sizeof(double);
  bytes += (double) steps.capacity() * sizeof(epd::ExponentialStep);
  bytes += (double) couplings.capacity() * sizeof(Coupling);
  return bytes;
}

/* ----------------------------------------------------------------------------------------------
   per-atom state that travels with atoms and into restart files
------------------------------------------------------------------------------------------------- */

void FixEPDIntegrate::grow_arrays(int nmax)
{
  memory->grow(deposit_time, nmax, "epd/integrate:deposit_time");
  memory->grow(touched, nmax, "epd/integrate:touched");
  memory->grow(previous, nmax, NPREV, "epd/integrate:previous");
  vector_atom = deposit_time;
}

void FixEPDIntegrate::copy_arrays(int i, int j, int /*delflag*/)
{
  deposit_time[j] = deposit_time[i];
  touched[j] = touched[i];
  for (int k = 0; k < NPREV; k++) previous[j][k] = previous[i][k];
}

void FixEPDIntegrate::set_arrays(int i)
{
  deposit_time[i] = -1.0;
  touched[i] = 0.0;
  for (int k = 0; k < NPREV; k++) previous[i][k] = 0.0;
}

int FixEPDIntegrate::pack_exchange(int i, double *buf)
{
  buf[0] = deposit_time[i];
  buf[1] = touched[i];
  for (int k = 0; k < NPREV; k++) buf[2 + k] = previous[i][k];
  return NPERATOM;
}

int FixEPDIntegrate::unpack_exchange(int nlocal, double *buf)
{
  deposit_time[nlocal] = buf[0];
  touched[nlocal] = buf[1];
  for (int k = 0; k < NPREV; k++) previous[nlocal][k] = buf[2 + k];
  return NPERATOM;
}

int FixEPDIntegrate::pack_restart(int i, double *buf)
{
  buf[0] = NPERATOM + 1;
  return pack_exchange(i, buf + 1) + 1;
}

void FixEPDIntegrate::unpack_restart(int nlocal, int nth)
{
  double **extra = atom->extra;
  int m = 0;
  for (int k = 0; k < nth; k++) m += static_cast<int>(extra[nlocal][m]);
  unpack_exchange(nlocal, &extra[nlocal][m + 1]);
}

int FixEPDIntegrate::size_restart(int)
{
  return NPERATOM + 1;
}

int FixEPDIntegrate::maxsize_restart()
{
  return NPERATOM + 1;
}

/* ----------------------------------------------------------------------------------------------
   ghost communication: atom status, or one 3-vector per atom (velocity-like: no PBC shift)
------------------------------------------------------------------------------------------------- */

void FixEPDIntegrate::forward_vec3(double **vec)
{
  comm_mode = COMM_VEC3;
  comm_vec = vec;
  comm->forward_comm(this, 3);
}

int FixEPDIntegrate::pack_forward_comm(int n, int *list_, double *buf, int, int *)
{
  int m = 0;
  if (comm_mode == COMM_STATUS) {
    for (int k = 0; k < n; k++) buf[m++] = status[list_[k]];
  } else {
    for (int k = 0; k < n; k++) {
      const double *p = comm_vec[list_[k]];
      buf[m++] = p[0];
      buf[m++] = p[1];
      buf[m++] = p[2];
    }
  }
  return m;
}

void FixEPDIntegrate::unpack_forward_comm(int n, int first, double *buf)
{
  int m = 0;
  const int last = first + n;
  if (comm_mode == COMM_STATUS) {
    for (int i = first; i < last; i++) status[i] = buf[m++];
  } else {
    for (int i = first; i < last; i++) {
      comm_vec[i][0] = buf[m++];
      comm_vec[i][1] = buf[m++];
      comm_vec[i][2] = buf[m++];
    }
  }
}
