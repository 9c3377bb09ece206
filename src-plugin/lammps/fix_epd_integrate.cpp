#include "fix_epd_integrate.h"

#include "epd_lammps_common.h"
#include "fix_epd_field.h"
#include "pair_epd_lubricate.h"
#include "pair_epd_vdw.h"
#include "pair_epd_yukawa.h"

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
// Per-atom history of the stiffness estimate, one row of `previous` (restart and exchange
// carry it): x and the explicit force at the end of the last step, whether they are set, and
// the secant stiffness and the resistance along the force change that the last step used.
enum PreviousSlot { PREV_X = 0, PREV_F = 3, PREV_SET = 6, PREV_STIFFNESS = 7, PREV_RESISTANCE = 8 };
static constexpr int NPREV = 9;
static constexpr int NPERATOM = 2 + NPREV;

namespace {
inline bool is_free(unsigned char state)
{
  return !(state & (FixEPDIntegrate::STATE_FROZEN | FixEPDIntegrate::STATE_PRESCRIBED));
}
inline bool is_frozen(unsigned char state)
{
  return state & FixEPDIntegrate::STATE_FROZEN;
}
inline bool is_prescribed(unsigned char state)
{
  return state & FixEPDIntegrate::STATE_PRESCRIBED;
}
inline bool is_deposited(unsigned char state)
{
  return state & FixEPDIntegrate::STATE_DEPOSITED;
}
}    // namespace

FixEPDIntegrate::FixEPDIntegrate(LAMMPS *lmp, int narg, char **arg) :
    Fix(lmp, narg, arg), adapt(false), xfrac(0.1), dtmin(0.0), dtmax(0.0),
    deposit_mode(DEPOSIT_CONTACT), deposit_gap(epd::kDefaultGapFloor), range_factor(1.0),
    inertia(true), temperature(0.0), seed(0), log_fp(nullptr), cg_tol(1e-14), cg_maxiter(500),
    field(nullptr), lubricate(nullptr), vdw(nullptr), list(nullptr), deposit_time(nullptr),
    touched(nullptr), previous(nullptr), nmax_scratch(0), status(nullptr), resistance(nullptr),
    fext(nullptr), fheld(nullptr), fstiff(nullptr), vterm(nullptr), vbound(nullptr), vnew(nullptr),
    vpred(nullptr), disp(nullptr), half(nullptr), xmid(nullptr), fbrown(nullptr),
    resistance_varies(false), host(this), comm_mode(COMM_STATUS), comm_width(3), comm_vec(nullptr),
    comm_flat(nullptr), last_cg_iterations(0), last_cg_residual(0.0), ncoupled_global(0),
    dt_next(0.0), limit_tag(0), limit_kind(0), max_move(0.0), max_move_user(0.0), last_clamped(0)
{
  substep = true;
  substeps_last = 0;
  catch_captures = true;
  time_integrate = 1;
  scalar_flag = 1;
  extscalar = 0;
  vector_flag = 1;
  size_vector = 11;
  extvector = 0;
  global_freq = 1;
  peratom_flag = 1;
  size_peratom_cols = 0;
  peratom_freq = 1;
  restart_peratom = 1;
  comm_forward = 6;
  comm_reverse = 3;
  nevery = 1;

  log_name = std::string("deposition.") + id + ".log";
  const std::string cmd = "fix epd/integrate";
  auto number = [&](const char *key, int index) {
    return EPD::parse_number(lmp, cmd, key, narg, arg, index);
  };
  auto positive = [&](const char *key, int index, bool allow_zero = false) {
    return EPD::parse_positive(lmp, cmd, STYLE, key, narg, arg, index, allow_zero);
  };

  // A keyword with one of two words (true for the first), or with yes/no.
  auto either = [&](const char *key, int index, const char *first, const char *second) {
    if (index >= narg)
      error->all(FLERR, "Illegal {} command: {} expects {} or {}", cmd, key, first, second);
    if (strcmp(arg[index], first) == 0) return true;
    if (strcmp(arg[index], second) == 0) return false;
    error->all(FLERR, "{} {} must be {} or {}, got {}", STYLE, key, first, second, arg[index]);
    return false;
  };
  auto yes_no = [&](const char *key, int index) {
    if (index >= narg) error->all(FLERR, "Illegal {} command: {} expects yes or no", cmd, key);
    return utils::logical(FLERR, arg[index], false, lmp) == 1;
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
      deposit_mode = either(key, iarg + 1, "freeze", "contact") ? DEPOSIT_FREEZE : DEPOSIT_CONTACT;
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
      inertia = yes_no(key, iarg + 1);
      iarg += 2;
    } else if (strcmp(key, "max_move") == 0) {
      max_move_user = positive(key, iarg + 1);
      iarg += 2;
    } else if (strcmp(key, "substep") == 0) {
      substep = yes_no(key, iarg + 1);
      iarg += 2;
    } else if (strcmp(key, "capture") == 0) {
      catch_captures = either(key, iarg + 1, "catch", "resolve");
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

  EPD::require_extended_particles(lmp, STYLE, [&](int i) { return atom->mask[i] & groupbit; });

  lubricate = dynamic_cast<PairEPDLubricate *>(force->pair_match("^epd/lubricate", 0));
  vdw = dynamic_cast<PairEPDVdW *>(force->pair_match("^epd/vdw", 0));
  dlayer = dynamic_cast<PairEPDYukawa *>(force->pair_match("^epd/yukawa", 0));
  if (!comm->ghost_velocity)
    error->all(FLERR, "{} requires ghost atoms store velocity: use comm_modify vel yes", STYLE);

  if (force->pair) neighbor->add_request(this, NeighConst::REQ_FULL);
  resistance_varies = (!field->wall_list().empty() && field->wall_lubrication_enabled()) ||
                      lubricate != nullptr || vdw != nullptr || dlayer != nullptr;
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
       {&fext, &fheld, &fstiff, &vterm, &vbound, &vnew, &vpred, &disp, &half, &xmid, &fbrown})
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
       {&fext, &fheld, &fstiff, &vterm, &vbound, &vnew, &vpred, &disp, &half, &xmid, &fbrown})
    memory->create(*vec, nmax_scratch, 3, "epd/integrate:scratch");
}

/* ----------------------------------------------------------------------------------------------
   Whether free atom i can hold a contact with atom j: with deposit freeze a free atom meeting
   a deposited (frozen) one deposits instead; with deposit contact every partner holds.
------------------------------------------------------------------------------------------------- */

bool FixEPDIntegrate::contact_partner(int /*i*/, int j) const
{
  if (is_prescribed(status[j])) return true;
  if (!is_free(status[j])) return false;
  return deposit_mode == DEPOSIT_CONTACT || !is_deposited(status[j]);
}

// Whether a touching pair (i, j) is held by its contact: a partner that can hold it, and with
// Brownian motion only one that adheres (a net surface attraction; a contact that does not adhere
// holds nothing against the noise: it stays a candidate, reflecting, and the pair keeps its
// lubrication).
bool FixEPDIntegrate::contact_holds(int i, int j, double gap) const
{
  if (!contact_partner(i, j)) return false;
  if (!(temperature > 0.0)) return true;
  const double r = atom->radius[i] + atom->radius[j] + gap;
  return surface_fpair(i, j, gap, r, true, true) < 0.0;    // a net attraction
}

// Pairs (free i, any j) within reach of an interaction or a contact at the start of the step,
// with a margin of the neighbour skin for the midpoint pass.
void FixEPDIntegrate::find_near_pairs()
{
  near.clear();
  near_first.assign(atom->nlocal, 0);
  near_count.assign(atom->nlocal, 0);
  if (!list) return;
  double **x = atom->x;
  const double *radius = atom->radius;
  const int *type = atom->type;
  const double skin = neighbor->skin;
  const epd::PairLubrication lub = lubricate ? lubricate->lubrication() : epd::PairLubrication();
  for (int ii = 0; ii < list->inum; ii++) {
    const int i = list->ilist[ii];
    if (!is_free(status[i])) continue;
    near_first[i] = (int) near.size();
    const int *jlist = list->firstneigh[i];
    for (int jj = 0; jj < list->numneigh[i]; jj++) {
      const int j = jlist[jj] & NEIGHMASK;
      const epd::PairGeometry g = epd::pair_geometry(x[i], x[j], radius[i], radius[j]);
      if (g.r == 0.0) continue;
      const double gap = g.gap;
      const double reach = gap - skin;
      bool within = reach <= range_factor * std::max(radius[i], radius[j]);
      if (lubricate && lubricate->acts_on_types(type[i], type[j]))
        within = within || lub.acts(radius[i], radius[j], reach);
      if (vdw && vdw->acts_on_types(type[i], type[j]))
        within = within || vdw->evaluator(type[i], type[j]).acts(radius[i], radius[j], reach);
      if (dlayer && dlayer->acts_on_types(type[i], type[j]))
        within = within || dlayer->evaluator(type[i], type[j]).acts(radius[i], radius[j], reach);
      if (!within) continue;
      near.push_back({i, j, gap <= 1.5 * deposit_gap && contact_holds(i, j, gap)});
    }
    near_count[i] = (int) near.size() - near_first[i];
  }
}

// Atoms whose only neighbours within reach are deposited (frozen) atoms: nothing they do
// changes the motion of another free atom over a step, so their approach to the deposit or the
// electrode is integrated alone with sub-steps (epd_lone_approach.h), not by the global step.
void FixEPDIntegrate::find_lone()
{
  const int nlocal = atom->nlocal;
  lone.assign(nlocal, 0);
  if (!substep || !adapt || deposit_mode != DEPOSIT_FREEZE) return;
  for (int i = 0; i < nlocal; i++) {
    if (!is_free(status[i]) || held[i]) continue;
    bool alone = true;
    for (int k = near_first[i]; k < near_first[i] + near_count[i] && alone; k++)
      alone = is_frozen(status[near[k].j]) && is_deposited(status[near[k].j]);
    lone[i] = alone ? 1 : 0;
  }
}

// Atoms held by a touching contact at the start of the step (pairs, and electrodes with
// deposit contact): their stiff internal forces are balanced by the constraints.
void FixEPDIntegrate::find_held()
{
  const int nlocal = atom->nlocal;
  held.assign(nlocal, 0);
  on_deposit.assign(nlocal, 0);
  for (const NearPair &p : near) {
    if (!p.touching) continue;
    held[p.i] = 1;
    if (is_deposited(status[p.j])) on_deposit[p.i] = 1;
  }
  if (deposit_mode != DEPOSIT_CONTACT || temperature > 0.0) return;    // walls do not adhere
  for (int i = 0; i < nlocal; i++) {
    if (!is_free(status[i])) continue;
    for (const FixEPDField::Wall &w : field->wall_list())
      if (epd::wall_gap(atom->x[i][w.dim], w.coord, w.side, atom->radius[i]) <= 1.5 * deposit_gap)
        held[i] = on_deposit[i] = 1;
  }
}

/* ----------------------------------------------------------------------------------------------
   The linear system of a step, at positions x (the start of the step, or its midpoint):
   self-resistances, explicit forces (plus lubrication with atoms of known velocity), the
   lubricated pairs of two free atoms, the contacts, and terminal velocities for the step
   control. The lubrication of a touching pair is replaced by its contact constraint.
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
      unsigned char s = (mask[i] & groupbit) ? 0 : STATE_PRESCRIBED;
      if (s == 0 && deposit_time[i] >= 0.0 && deposit_mode == DEPOSIT_FREEZE) s = STATE_FROZEN;
      if (deposit_time[i] >= 0.0) s |= STATE_DEPOSITED;
      status[i] = s;
    }
    comm_mode = COMM_STATUS;
    comm->forward_comm(this, 1);
    find_near_pairs();
    find_held();
    find_lone();
  }
  free_flag.assign(nlocal, 0);

  const epd::FieldParameters &fp = field->field_parameters();
  const epd::WallLubrication &wall = field->wall_lubrication();
  for (int i = 0; i < nlocal; i++) {
    for (int k = 0; k < 6; k++) resistance[i][k] = 0.0;
    for (int d = 0; d < 3; d++) fext[i][d] = 0.0;
    if (!is_free(status[i])) continue;
    free_flag[i] = lone[i] ? 0 : 1;
    const double gamma = epd::stokes_resistance(fp.viscosity, radius[i]);
    for (int d = 0; d < 3; d++) {
      resistance[i][d] = gamma;
      fext[i][d] = f[i][d];
    }
    for (const FixEPDField::Wall &w : field->wall_list()) {
      const double gap = epd::wall_gap(x[i][w.dim], w.coord, w.side, radius[i]);
      if (field->wall_lubrication_enabled() && wall.acts(radius[i], gap))
        resistance[i][w.dim] += wall.resistance(radius[i], gap);
    }
  }

  // At the midpoint, the van der Waals attraction (explicit, steep near contact) and the double
  // layer are taken at the midpoint too, which makes a capture second order like the lubrication.
  if (midpoint && (vdw || dlayer)) {
    double **x0 = atom->x;
    for (const NearPair &p : near) {
      const int i = p.i, j = p.j;
      for (int k = 0; k < 2; k++) {
        double **pos = (k == 0) ? x : x0;
        const double sign = (k == 0) ? 1.0 : -1.0;
        const double del[3] = {pos[i][0] - pos[j][0], pos[i][1] - pos[j][1], pos[i][2] - pos[j][2]};
        const double r = sqrt(del[0] * del[0] + del[1] * del[1] + del[2] * del[2]);
        const double gap = epd::surface_gap(r, radius[i], radius[j]);
        if (r == 0.0) continue;
        const double fpair = surface_fpair(i, j, gap, r, true, true);
        for (int d = 0; d < 3; d++) fext[i][d] += sign * fpair * del[d];
      }
    }
  }

  for (int i = 0; i < nlocal; i++)
    for (int d = 0; d < 3; d++) fheld[i][d] = fstiff[i][d] = fext[i][d];
  couplings.clear();
  // The pairs of the Brownian forces, at the step's start (with Brownian motion only).
  const bool keep_lubricated = !midpoint && temperature > 0.0;
  lubricated.clear();
  const epd::PairLubrication lub = lubricate ? lubricate->lubrication() : epd::PairLubrication();
  for (const NearPair &p : near) {
    const int i = p.i, j = p.j;
    const epd::PairGeometry g = epd::pair_geometry(x[i], x[j], radius[i], radius[j]);
    if (g.r == 0.0) continue;
    const double *del = g.del, *n = g.n, r = g.r, gap = g.gap;
    // The adhesion that holds a touching pair (the net surface force: van der Waals + double
    // layer) is internal to it: cancelled while the contact holds. The van der Waals force is
    // taken at the midpoint and its capture resolved by the gap bound, so it is left out of the
    // stiffness estimate; the double layer (an opening pair has no gap bound) stays in it.
    const double fvdw = surface_fpair(i, j, gap, r, true, false);
    const double fsurf = p.touching ? fvdw + surface_fpair(i, j, gap, r, false, true) : 0.0;
    for (int d = 0; d < 3; d++) {
      fheld[i][d] -= fsurf * del[d];
      fstiff[i][d] -= fvdw * del[d];
    }
    if (p.touching) continue;
    if (!lubricate || !lubricate->acts_on_types(type[i], type[j])) continue;
    if (!lub.acts(radius[i], radius[j], gap)) continue;
    const double beta = lub.resistance(radius[i], radius[j], gap);
    if (keep_lubricated) lubricated.push_back({i, j, beta, {n[0], n[1], n[2]}});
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
      for (int d = 0; d < 3; d++) {
        fext[i][d] += beta * vn * n[d];
        fheld[i][d] += beta * vn * n[d];
        fstiff[i][d] += beta * vn * n[d];
      }
    }
  }
  bigint ncoupled = couplings.size();
  MPI_Allreduce(&ncoupled, &ncoupled_global, 1, MPI_LMP_BIGINT, MPI_SUM, world);
  ncoupled_global /= 2;    // both sides hold each pair
  add_contacts(x, midpoint);

  steps.resize(nlocal);
  for (int i = 0; i < nlocal; i++) {
    if (!is_free(status[i])) {
      const double scale = is_frozen(status[i]) ? 0.0 : 1.0;
      for (int d = 0; d < 3; d++) vterm[i][d] = scale * v[i][d];
      continue;
    }
    const double *a = resistance[i];
    const double a3[3][3] = {{a[0], a[3], a[4]}, {a[3], a[1], a[5]}, {a[4], a[5], a[2]}};
    const double mass = inertia ? rmass[i] + epd::added_mass(radius[i], fp.fluid_density) : 0.0;
    steps[i] = epd::ExponentialStep(a3, mass);
    steps[i].terminal(fheld[i], vterm[i]);
  }
}

/* ----------------------------------------------------------------------------------------------
   Contacts of the step: pairs (free-free, stored on the side of the lower ID; free with an atom
   of known velocity) and, with deposit contact, the electrode planes. A contact touching at the
   start of the step (gap <= 1.5 hmin) starts active; the others within reach are candidates
   that become active if the step would close them below hmin. An active contact ends the step
   at the gap hmin (an overlap is kept, not pushed out) along the line of centres predicted for the
   end of the step, e: e . (r0 + dx_i - dx_j) = Ri + Rj + hmin. Then |r0 + d| >= e . (r0 + d):
   a held pair never overlaps, and its gap errs by |d - d_predicted|^2 / (2r) only.
------------------------------------------------------------------------------------------------- */

void FixEPDIntegrate::add_contacts(double **x, bool /*midpoint*/)
{
  contacts.clear();
  double **x0 = atom->x;
  double **v = atom->v;
  const double *radius = atom->radius;
  const tagint *tag = atom->tag;
  // With deposit freeze, a free atom deposits where it meets a deposited atom or an electrode;
  // an atom held in a cluster meets them as contacts (if_held), so that the cluster stops there.
  const bool freeze = deposit_mode == DEPOSIT_FREEZE;
  // Brownian particles reflect off contacts that do not adhere (see epd::Contact).
  const bool brownian = temperature > 0.0;
  for (const NearPair &p : near) {
    const int i = p.i, j = p.j;
    const bool deposit = freeze && is_frozen(status[j]) && is_deposited(status[j]);
    if (!contact_partner(i, j) && !deposit) continue;
    const bool pair = is_free(status[j]);
    if (pair && tag[i] >= tag[j]) continue;
    // Line of centres now (r0), at the assembly positions (r: start or midpoint) and as
    // predicted for the end of the step (2 r - r0).
    double del0[3], del[3], end[3];
    for (int d = 0; d < 3; d++) {
      del0[d] = x0[i][d] - x0[j][d];
      del[d] = x[i][d] - x[j][d];
      end[d] = 2.0 * del[d] - del0[d];
    }
    const double r = sqrt(del[0] * del[0] + del[1] * del[1] + del[2] * del[2]);
    const double rend = sqrt(end[0] * end[0] + end[1] * end[1] + end[2] * end[2]);
    if (r == 0.0 || rend == 0.0) continue;
    epd::Contact c;
    c.i = i;
    c.j = j;
    c.kind = pair ? epd::ContactKind::Pair : epd::ContactKind::Fixed;
    for (int d = 0; d < 3; d++) {
      c.n[d] = end[d] / rend;
      c.na[d] = del[d] / r;
    }
    // A pair that starts closer than hmin (overlapping) is kept from closing, not pushed apart.
    const double gap0 = epd::surface_gap(
        sqrt(del0[0] * del0[0] + del0[1] * del0[1] + del0[2] * del0[2]), radius[i], radius[j]);
    const double hold = radius[i] + radius[j] + std::min(gap0, deposit_gap);
    c.closing = hold - (c.n[0] * del0[0] + c.n[1] * del0[1] + c.n[2] * del0[2]);
    if (!pair) c.partner_vn = c.n[0] * v[j][0] + c.n[1] * v[j][1] + c.n[2] * v[j][2];
    c.touching = p.touching;
    c.if_held = deposit;
    const double gap = epd::surface_gap(r, radius[i], radius[j]);
    // the net attraction (negative: a double-layer repulsion that the contact must overcome)
    c.adhesion = -surface_fpair(i, j, gap, r, true, true) * r;
    c.restitution = (brownian && !(c.adhesion > 0.0) && !c.if_held) ? 1.0 : 0.0;
    contacts.push_back(c);
  }
  for (int i = 0; i < atom->nlocal; i++) {
    if (!is_free(status[i])) continue;
    for (const FixEPDField::Wall &w : field->wall_list()) {
      // An electrode is a candidate of every atom that a step can bring to it: no displacement
      // exceeds max_move (a longer one is shortened along itself).
      const double gap0 = epd::wall_gap(x0[i][w.dim], w.coord, w.side, radius[i]);
      if (gap0 > deposit_gap + max_move) continue;
      epd::Contact c;
      c.i = i;
      c.kind = epd::ContactKind::Wall;
      c.n[w.dim] = c.na[w.dim] = w.side;
      c.closing = std::min(gap0, deposit_gap) - gap0;
      c.touching = !freeze && !brownian && gap0 <= 1.5 * deposit_gap;
      c.if_held = freeze;
      c.restitution = (brownian && !freeze) ? 1.0 : 0.0;
      contacts.push_back(c);
    }
  }
}

/* ----------------------------------------------------------------------------------------------
   Largest step allowed on this rank. Free flight under constant forces is exact, so the step
   follows only what changes the forces and resistances: no free atom closes more than xfrac
   of its gap to an electrode or an interacting neighbour, no held pair turns by more than
   xfrac of a radius, no atom outruns the stiffness of its explicit forces (secant estimate
   from the last step), and no atom moves more than half the neighbour skin (so no pair is
   met that the neighbour lists do not hold).
------------------------------------------------------------------------------------------------- */

double FixEPDIntegrate::step_limit(bool at_run_start)
{
  double **x = atom->x;
  // With Brownian motion the velocities are mostly noise: the bounds follow the deterministic
  // (terminal) ones, and the diffusion has a bound of its own.
  const bool brownian = temperature > 0.0;
  double **v = brownian ? vterm : atom->v;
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

  // Terminal velocities (of the forces with held adhesion cancelled) anticipate a change of
  // speed. A capture under way ends within the step (the contact catches it): what follows is
  // the motion of the captured pair, so the capturing attraction is left out of them too.
  // An atom resting on the deposit or the electrode (deposit contact) moves as its contacts let
  // it: the terminal velocity of its own forces (the field pressing it on) says nothing, neither
  // for its own bounds nor for the closing speed of a capture it takes part in.
  for (int i = 0; i < nlocal; i++)
    if (on_deposit[i])
      for (int d = 0; d < 3; d++) vterm[i][d] = v[i][d];
  forward_vec3(vterm);
  capture_closing.assign(near.size(), 0.0);
  double **fcap = half;    // scratch: the capturing attraction on each atom
  for (int i = 0; i < nlocal; i++) fcap[i][0] = fcap[i][1] = fcap[i][2] = 0.0;
  bool any_capture = false;
  for (size_t k = 0; k < near.size(); k++) {
    const NearPair &p = near[k];
    if (p.touching || lone[p.i]) continue;
    const epd::PairGeometry g = epd::pair_geometry(x[p.i], x[p.j], radius[p.i], radius[p.j]);
    if (g.r == 0.0) continue;
    double now = 0.0, terminal = 0.0;
    for (int d = 0; d < 3; d++) {
      now += (v[p.i][d] - v[p.j][d]) * g.n[d];
      terminal += (vterm[p.i][d] - vterm[p.j][d]) * g.n[d];
    }
    const double closing = std::max({0.0, -now, -terminal});
    if (!capturing(p.i, p.j, g.gap, closing)) continue;
    capture_closing[k] = closing;
    const double pull = -surface_fpair(p.i, p.j, g.gap, g.r, true, true) * g.r;    // net
    for (int d = 0; d < 3; d++) fcap[p.i][d] -= pull * g.n[d];
    any_capture = true;
  }
  // The velocities the bounds follow: the present ones, but for an atom in a capture the
  // terminal velocity it will have once caught.
  for (int i = 0; i < nlocal; i++)
    for (int d = 0; d < 3; d++) vbound[i][d] = v[i][d];
  int any_local = any_capture ? 1 : 0, any_global = 0;
  MPI_Allreduce(&any_local, &any_global, 1, MPI_INT, MPI_MAX, world);
  if (any_global) {
    for (int i = 0; i < nlocal; i++) {
      if (!is_free(status[i]) || (fcap[i][0] == 0.0 && fcap[i][1] == 0.0 && fcap[i][2] == 0.0))
        continue;
      double dv[3];
      steps[i].terminal(fcap[i], dv);
      for (int d = 0; d < 3; d++) {
        vterm[i][d] -= dv[d];
        vbound[i][d] = vterm[i][d];
      }
    }
  }
  forward_vec3(vterm);
  forward_vec3(vbound);
  v = vbound;    // from here on the bounds follow vbound

  const double skin = neighbor->skin;
  for (int i = 0; i < nlocal; i++) {
    if (!is_free(status[i])) continue;
    const double speed = std::max(
        sqrt(v[i][0] * v[i][0] + v[i][1] * v[i][1] + v[i][2] * v[i][2]),
        sqrt(vterm[i][0] * vterm[i][0] + vterm[i][1] * vterm[i][1] + vterm[i][2] * vterm[i][2]));
    if (skin > 0.0) consider(epd::step_bound(0.5, skin, speed), tag[i], LIMIT_SKIN);
    if (brownian) {
      // Accuracy (sqrt(2 D dt) = sqrt(xfrac) R) and five standard deviations of the diffusion
      // within half the skin, with the free diffusivity D (the largest, far from surfaces).
      const double diff = force->boltz * temperature /
                          epd::stokes_resistance(field->field_parameters().viscosity, radius[i]);
      consider(epd::brownian_step_bound(xfrac, radius[i], diff), tag[i], LIMIT_BROWNIAN);
      if (skin > 0.0)
        consider(epd::brownian_step_bound(1.0, 0.1 * skin, diff), tag[i], LIMIT_BROWNIAN);
    }
    if (lone[i]) continue;    // its approach takes sub-steps of its own
    for (const FixEPDField::Wall &w : field->wall_list()) {
      // Closing allowed per step: xfrac of the gap, but never less than xfrac*hmin, so that a
      // gap collapsing under attraction is crossed in a few steps instead of ever more.
      const double gap = epd::wall_gap(x[i][w.dim], w.coord, w.side, radius[i]);
      if (deposit_mode == DEPOSIT_CONTACT && gap <= 1.5 * deposit_gap) continue;    // held
      const double closing = std::max({0.0, -w.side * v[i][w.dim], -w.side * vterm[i][w.dim]});
      const double cutoff = field->wall_lubrication().cutoff_factor * radius[i];
      consider(epd::gap_step_bound(xfrac, gap, cutoff, deposit_gap, closing), tag[i], LIMIT_WALL);
    }
    // Secant stiffness of the explicit forces (but van der Waals, see assemble()) and the
    // resistance along the direction in which they changed (a stiff contact along a
    // lubricated normal relaxes slowly). What a step used is kept, so that the first step of a
    // restarted or continued run is the same.
    double *prev = previous[i];
    if (prev[PREV_SET] > 0.0 && !at_run_start) {
      double dx2 = 0.0, df2 = 0.0, df[3];
      for (int d = 0; d < 3; d++) {
        df[d] = fstiff[i][d] - prev[PREV_F + d];
        dx2 += (x[i][d] - prev[PREV_X + d]) * (x[i][d] - prev[PREV_X + d]);
        df2 += df[d] * df[d];
      }
      prev[PREV_STIFFNESS] = prev[PREV_RESISTANCE] = 0.0;
      if (dx2 > 0.0 && df2 > 0.0) {
        const double *a = resistance[i];
        const double adf[3] = {a[0] * df[0] + a[3] * df[1] + a[4] * df[2],
                               a[3] * df[0] + a[1] * df[1] + a[5] * df[2],
                               a[4] * df[0] + a[5] * df[1] + a[2] * df[2]};
        prev[PREV_STIFFNESS] = sqrt(df2 / dx2);
        prev[PREV_RESISTANCE] = (df[0] * adf[0] + df[1] * adf[1] + df[2] * adf[2]) / df2;
      }
    }
    if (prev[PREV_STIFFNESS] > 0.0 && !held[i]) {    // a held atom's stiff forces are balanced
      const double stiffness = prev[PREV_STIFFNESS];
      const double relax =
          std::max(prev[PREV_RESISTANCE] / stiffness, sqrt(steps[i].mass / stiffness));
      consider(xfrac * relax, tag[i], LIMIT_STIFFNESS);
    }
  }

  for (size_t k = 0; k < near.size(); k++) {
    const NearPair &p = near[k];
    const int i = p.i, j = p.j;
    if (lone[i]) continue;
    if (capture_closing[k] > 0.0) {
      // A capture accelerates to contact: the step need only not outrun its present closing
      // rate; the contact constraint catches the pair at hmin within the step.
      const double gap = epd::pair_geometry(x[i], x[j], radius[i], radius[j]).gap;
      consider((gap - deposit_gap) / capture_closing[k], tag[i], LIMIT_PAIR);
      continue;
    }
    const epd::PairGeometry g = epd::pair_geometry(x[i], x[j], radius[i], radius[j]);
    if (g.r == 0.0) continue;
    const double *del = g.del, r = g.r, gap = g.gap;
    double now = 0.0, terminal = 0.0, rel[3];
    for (int d = 0; d < 3; d++) {
      rel[d] = v[i][d] - v[j][d];
      now += rel[d] * del[d] / r;
      terminal += (vterm[i][d] - vterm[j][d]) * del[d] / r;
    }
    if (p.touching) {
      // A held pair keeps its gap; its line of centres turns by at most xfrac of a radius.
      double slide2 = 0.0;
      for (int d = 0; d < 3; d++)
        slide2 += (rel[d] - now * del[d] / r) * (rel[d] - now * del[d] / r);
      consider(epd::step_bound(xfrac, std::min(radius[i], radius[j]), sqrt(slide2)), tag[i],
               LIMIT_SLIDE);
      continue;
    }
    const double closing = std::max({0.0, -now, -terminal});
    consider(epd::gap_step_bound(xfrac, gap, range_factor * std::max(radius[i], radius[j]),
                                 deposit_gap, closing),
             tag[i], LIMIT_PAIR);
  }
  return limit;
}

// Whether the pair (i, j), closing at `closing`, is captured by the van der Waals attraction:
// two atoms that can hold a contact, whose closing speed under their attraction alone (against
// the lubrication and the Stokes drag of the pair) is at least half of the closing speed.
// Such an approach accelerates (the attraction grows like 1/h^2, the lubrication like 1/h).
bool FixEPDIntegrate::capturing(int i, int j, double gap, double closing) const
{
  if (!catch_captures || !(closing > 0.0) || !vdw || gap <= deposit_gap || !contact_partner(i, j))
    return false;
  const int *type = atom->type;
  if (!vdw->acts_on_types(type[i], type[j])) return false;
  const double *radius = atom->radius;
  const epd::PairVanDerWaals law = vdw->evaluator(type[i], type[j]);
  if (!law.acts(radius[i], radius[j], gap)) return false;
  const double mu = field->field_parameters().viscosity;
  const double gi = epd::stokes_resistance(mu, radius[i]),
               gj = epd::stokes_resistance(mu, radius[j]);
  double resistance = gi * gj / (gi + gj);
  if (lubricate && lubricate->acts_on_types(type[i], type[j])) {
    const epd::PairLubrication lub = lubricate->lubrication();
    if (lub.acts(radius[i], radius[j], gap))
      resistance += lub.resistance(radius[i], radius[j], gap);
  }
  double pull = law.attraction(radius[i], radius[j], gap);    // net of the double layer
  if (dlayer && dlayer->acts_on_types(type[i], type[j])) {
    const epd::PairDoubleLayer dl = dlayer->evaluator(type[i], type[j]);
    if (dl.acts(radius[i], radius[j], gap)) pull += dl.attraction(radius[i], radius[j], gap);
  }
  return pull / resistance >= 0.5 * closing;
}

double FixEPDIntegrate::surface_fpair(int i, int j, double gap, double r, bool with_vdw,
                                      bool with_dl) const
{
  const int *type = atom->type;
  const double *radius = atom->radius;
  double fpair = 0.0;
  if (with_vdw && vdw && vdw->acts_on_types(type[i], type[j])) {
    const epd::PairVanDerWaals law = vdw->evaluator(type[i], type[j]);
    if (law.acts(radius[i], radius[j], gap))
      fpair += law.force_over_r(radius[i], radius[j], gap, r);
  }
  if (with_dl && dlayer && dlayer->acts_on_types(type[i], type[j])) {
    const epd::PairDoubleLayer law = dlayer->evaluator(type[i], type[j]);
    if (law.acts(radius[i], radius[j], gap))
      fpair += law.force_over_r(radius[i], radius[j], gap, r);
  }
  return fpair;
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
  tagint behind = 0;
  double face[2] = {0.0, 0.0}, which[2];
  for (int i = 0; i < nlocal; i++) {
    if (!(atom->mask[i] & groupbit)) continue;
    for (const FixEPDField::Wall &w : field->wall_list())
      if (w.side * (x[i][w.dim] - w.coord) < 0.0 && (behind == 0 || atom->tag[i] < behind)) {
        behind = atom->tag[i];
        face[0] = w.dim;
        face[1] = w.side;
      }
  }
  tagint tag;
  if (EPD::lowest_flagged_atom(lmp, behind, face, tag, which))
    error->all(FLERR, "{}: atom {} starts inside the electrode {}{} (centre behind the wall)",
               STYLE, tag, "xyz"[(int) which[0]], which[1] > 0 ? "lo" : "hi");
  assemble(atom->x, false);

  // Atoms starting within hmin of an electrode are deposited at once.
  std::vector<DepositionEvent> events;
  const double now = update->atime + (update->ntimestep - update->atimestep) * update->dt;
  for (int i = 0; i < nlocal; i++) {
    if (!is_free(status[i]) || deposit_time[i] >= 0.0) continue;
    for (const FixEPDField::Wall &w : field->wall_list()) {
      const double gap = epd::wall_gap(x[i][w.dim], w.coord, w.side, atom->radius[i]);
      if (gap > deposit_gap || deposit_time[i] >= 0.0) continue;
      if (deposit_mode == DEPOSIT_FREEZE)
        for (int d = 0; d < 3; d++) atom->v[i][d] = 0.0;
      deposit(i, now, -1.0 - (2 * w.dim + (w.side > 0 ? 0 : 1)), nullptr, events);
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
  const bool brownian = temperature > 0.0;
  if (brownian) brownian_forces(dt);
  advance_free(dt, false);
  if (resistance_varies) {
    for (int i = 0; i < nlocal; i++) {
      const double scale = is_free(status[i]) ? 0.5 : (is_prescribed(status[i]) ? 0.5 * dt : 0.0);
      for (int d = 0; d < 3; d++) half[i][d] = scale * (is_free(status[i]) ? disp[i][d] : v[i][d]);
    }
    forward_vec3(half);
    const int nall = nlocal + atom->nghost;
    for (int i = 0; i < nall; i++)
      for (int d = 0; d < 3; d++) xmid[i][d] = x[i][d] + half[i][d];
    assemble(xmid, true);
    if (brownian) add_brownian_forces();    // Fixman's midpoint: x_n's force, x*'s mobility
    advance_free(dt, true);
  }

  const double t_start = update->atime + (update->ntimestep - 1 - update->atimestep) * dt;
  std::vector<DepositionEvent> events;
  advance_lone(dt, t_start, events);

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
  forward_vec3(disp);    // deposited partners move too with deposit contact (frozen: zero)

  // Deposition events: the first time within the step at which the gap to an electrode or to a
  // deposited atom reaches hmin (linear in the step's displacement). With deposit contact the
  // gap is held at hmin from above, so touching (gap <= 1.5 hmin) counts.
  const double reach_held = 1.5 * deposit_gap;
  const double kT = force->boltz * temperature;
  const double mu = field->field_parameters().viscosity;
  for (int i = 0; i < nlocal; i++) {
    if (!is_free(status[i]) || lone[i]) continue;    // lone atoms: events found in sub-steps
    double *dxi = disp[i];
    double first = 2.0, what = 0.0;
    // With deposit freeze a held atom deposits where its contact with the electrode or the
    // deposit holds it (at hmin): those contacts are checked below, after this loop.
    if (deposit_mode == DEPOSIT_FREEZE && constrained[i]) continue;
    const double reach = deposit_mode == DEPOSIT_CONTACT ? reach_held : deposit_gap;
    auto locate = [&](double g0, double g1, double partner) {
      if (g1 > reach) return;
      const double s = (g0 > reach && g0 > g1) ? std::min(1.0, (g0 - deposit_gap) / (g0 - g1))
                                               : 0.0;
      if (s < first) {
        first = s;
        what = partner;
      }
    };
    if (deposit_time[i] < 0.0) {
      for (const FixEPDField::Wall &w : field->wall_list()) {
        const double g0 = epd::wall_gap(x[i][w.dim], w.coord, w.side, radius[i]);
        const double g1 = g0 + w.side * dxi[w.dim];
        const double face = -1.0 - (2 * w.dim + (w.side > 0 ? 0 : 1));
        locate(g0, g1, face);
        if (!brownian || deposit_mode != DEPOSIT_FREEZE || first <= 1.0 || g1 <= reach) continue;
        // A Brownian excursion to hmin within the step (epd::bridge_crossing).
        const double gamma = epd::stokes_resistance(mu, radius[i]);
        const double c = field->wall_lubrication_enabled() ? gamma * radius[i] : 0.0;
        const double reach_lub = field->wall_lubrication().cutoff_factor * radius[i];
        auto y = [&](double h) {
          return epd::wall_lamperti(field->wall_lubrication(), radius[i], h, gamma, c, reach_lub,
                                    kT);
        };
        const double p = epd::bridge_crossing(y(g0), y(g1), y(deposit_gap), dt);
        if (p > 1e-300 &&
            epd::counter_uniform(seed, (std::uint64_t) tag[i], (std::uint64_t) update->ntimestep,
                                 16 + 2 * w.dim + (w.side > 0 ? 0 : 1)) < p) {
          first = 0.5;    // the excursion's time is not known better than within the step
          what = face;
          dxi[w.dim] = 2.0 * w.side * (deposit_gap - g0);    // halved below: the gap is hmin
        }
      }
      for (int k = near_first[i]; k < near_first[i] + near_count[i]; k++) {
        const NearPair &p = near[k];    // the run of atom i's pairs
        if (!is_deposited(status[p.j])) continue;
        const int j = p.j;
        double r0 = 0.0, r1 = 0.0;
        for (int d = 0; d < 3; d++) {
          const double del = x[i][d] - x[j][d];
          const double del1 = del + dxi[d] - disp[j][d];
          r0 += del * del;
          r1 += del1 * del1;
        }
        locate(epd::surface_gap(sqrt(r0), radius[i], radius[j]),
               epd::surface_gap(sqrt(r1), radius[i], radius[j]), (double) tag[j]);
      }
    }
    if (first <= 1.0) {
      if (deposit_mode == DEPOSIT_FREEZE) {
        for (int d = 0; d < 3; d++) {    // frozen at the located position
          dxi[d] *= first;
          v[i][d] = 0.0;
        }
      }
      deposit(i, t_start + first * dt, what, dxi, events);
    }
  }
  if (deposit_mode == DEPOSIT_FREEZE) held_deposits(dt, t_start, events);

  // Positions after every event is found (the partners' gaps are those of the step's start).
  for (int i = 0; i < nlocal; i++) {
    if (!is_free(status[i])) continue;
    for (int d = 0; d < 3; d++) x[i][d] += disp[i][d];

    if (omega && torque && !(deposit_mode == DEPOSIT_FREEZE && deposit_time[i] >= 0.0)) {
      const double moment = 0.4 * rmass[i] * radius[i] * radius[i];
      for (int d = 0; d < 3; d++) omega[i][d] += dt * torque[i][d] / moment;
    } else if (omega) {
      for (int d = 0; d < 3; d++) omega[i][d] = 0.0;
    }
  }
  record_events(events);
}

// A number that is not finite in the step, or in the forces, resistances, new velocities and
// displacements of the integrated atoms, is an error at once, naming the atom and the term.
void FixEPDIntegrate::check_finite_step(double dt)
{
  if (!(dt > 0.0) || !std::isfinite(dt))
    error->all(FLERR, "{}: the time step {} at step {} is not a finite number > 0", STYLE, dt,
               update->ntimestep);
  tagint bad_tag = 0;    // the first atom (lowest ID) of this rank with a non-finite number
  std::string message;
  for (int i = 0; i < atom->nlocal; i++) {
    if (!is_free(status[i]) || (bad_tag != 0 && atom->tag[i] >= bad_tag)) continue;
    const char *term = !epd::all_finite(atom->f[i], 3)      ? "force (pair styles and fixes)"
                       : !epd::all_finite(resistance[i], 6) ? "resistance"
                       : !epd::all_finite(atom->v[i], 3)    ? "velocity"
                       : !epd::all_finite(disp[i], 3)       ? "displacement"
                                                            : nullptr;
    if (!term) continue;
    const double *bad = term[0] == 'f'   ? atom->f[i]
                        : term[0] == 'r' ? resistance[i]
                        : term[0] == 'v' ? atom->v[i]
                                         : disp[i];
    bad_tag = atom->tag[i];
    message = fmt::format("{}: atom {} has a non-finite {} at step {} ({} {} {}; time step {} s)",
                          STYLE, atom->tag[i], term, update->ntimestep, bad[0], bad[1], bad[2], dt);
  }
  EPD::stop_at_lowest(lmp, bad_tag, message);
}

// With deposit freeze, held atoms that the step's contacts stopped at the electrode or at a
// deposited atom (active if_held contacts) deposit there, at the end of the step (or at its
// start if they touched already); the first such contact of an atom names what it touched.
void FixEPDIntegrate::held_deposits(double dt, double t_start, std::vector<DepositionEvent> &events)
{
  double **x = atom->x;
  for (const epd::Contact &c : contacts) {
    const int i = c.i;
    if (!c.if_held || !c.active || deposit_time[i] >= 0.0) continue;
    double gap0;
    if (c.kind == epd::ContactKind::Wall) {
      const int dim = c.n[0] != 0.0 ? 0 : (c.n[1] != 0.0 ? 1 : 2);
      const int side = c.n[dim] > 0.0 ? 1 : -1;
      gap0 = epd::wall_gap(x[i][dim], wall_coord(dim, side), side, atom->radius[i]);
      touched[i] = -1.0 - (2 * dim + (side > 0 ? 0 : 1));
    } else {
      gap0 = epd::pair_geometry(x[i], x[c.j], atom->radius[i], atom->radius[c.j]).gap;
      touched[i] = (double) atom->tag[c.j];
    }
    for (int d = 0; d < 3; d++) atom->v[i][d] = 0.0;
    deposit(i, t_start + (gap0 > 1.5 * deposit_gap ? dt : 0.0), touched[i], disp[i], events);
  }
}

double FixEPDIntegrate::wall_coord(int dim, int side) const
{
  for (const FixEPDField::Wall &w : field->wall_list())
    if (w.dim == dim && w.side == side) return w.coord;
  return 0.0;
}

// Lone atoms over the step, each with sub-steps of its own: new velocity, displacement and,
// where it reaches the electrode or the deposit, its deposition event.
void FixEPDIntegrate::advance_lone(double dt, double t_start, std::vector<DepositionEvent> &events)
{
  const int nlocal = atom->nlocal;
  double **x = atom->x;
  const double *radius = atom->radius;
  const int *type = atom->type;
  const epd::FieldParameters &fp = field->field_parameters();
  epd::LoneSettings settings;
  settings.viscosity = fp.viscosity;
  settings.wall_lubrication = field->wall_lubrication_enabled();
  settings.wall = field->wall_lubrication();
  if (lubricate) settings.lubrication = lubricate->lubrication();
  settings.hmin = deposit_gap;
  settings.xfrac = xfrac;
  settings.min_substep = dtmin;
  settings.kT = force->boltz * temperature;
  settings.seed = seed;
  settings.step = (std::uint64_t) update->ntimestep;
  std::vector<epd::Electrode> walls;
  for (const FixEPDField::Wall &w : field->wall_list())
    walls.push_back({w.dim, w.side, w.coord, 2 * w.dim + (w.side > 0 ? 0 : 1)});
  std::vector<epd::FixedPartner> partners;
  const epd::LoneApproach approach;
  bigint count = 0;
  for (int i = 0; i < nlocal; i++) {
    if (!lone[i]) continue;
    partners.clear();
    for (int k = near_first[i]; k < near_first[i] + near_count[i]; k++) {
      const int j = near[k].j;
      epd::FixedPartner p;
      for (int d = 0; d < 3; d++) p.x[d] = x[j][d];
      p.radius = radius[j];
      p.tag = atom->tag[j];
      p.lubricated = lubricate && lubricate->acts_on_types(type[i], type[j]);
      p.attracts = vdw && vdw->acts_on_types(type[i], type[j]);
      if (p.attracts) p.vdw = vdw->evaluator(type[i], type[j]);
      p.repels = dlayer && dlayer->acts_on_types(type[i], type[j]);
      if (p.repels) p.dlayer = dlayer->evaluator(type[i], type[j]);
      partners.push_back(p);
    }
    // The force array holds the attraction at the start of the step, re-evaluated here.
    double fvdw[3], fconst[3];
    epd::LoneApproach::attraction(x[i], radius[i], partners, fvdw);
    for (int d = 0; d < 3; d++) fconst[d] = atom->f[i][d] - fvdw[d];
    const double mass = steps[i].mass;
    settings.tag = (std::uint64_t) atom->tag[i];
    const epd::LoneResult res = approach.integrate(x[i], atom->v[i], radius[i], mass, fconst,
                                                   partners, walls, settings, dt);
    count += res.substeps;
    for (int d = 0; d < 3; d++) {
      vnew[i][d] = res.v[d];
      disp[i][d] = res.dx[d];
    }
    if (res.deposited && deposit_time[i] < 0.0) {
      deposit(i, t_start + res.event_time, (double) res.touched, disp[i], events);
    }
  }
  MPI_Allreduce(&count, &substeps_last, 1, MPI_LMP_BIGINT, MPI_SUM, world);
}

// A held pair turns by up to about sqrt(xfrac) R per step under the noise, and its gap, held along
// the line of centres predicted for the end of the step, then errs by about |turn error|^2/(2r),
// enough now and then to leave the contact (gap > 1.5 hmin). The end positions are projected
// back onto the held gap along their actual line of centres, each atom by its share of the pair's
// Stokes mobility (the Stokes-weighted centre stays put), in a few Jacobi sweeps for clusters.
void FixEPDIntegrate::project_held_gaps(double dt)
{
  const int nlocal = atom->nlocal, nall = nlocal + atom->nghost;
  double **x = atom->x;
  const double *radius = atom->radius;
  std::vector<double> &shift = held_shift;
  for (int sweep = 0; sweep < 3; sweep++) {
    forward_vec3(disp);
    shift.assign(3 * (size_t) nall, 0.0);
    double moved = 0.0;
    for (const epd::Contact &c : contacts) {
      if (!c.active || c.kind == epd::ContactKind::Wall) continue;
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
      const double mj = (c.kind == epd::ContactKind::Pair) ? 1.0 / radius[j] : 0.0;
      for (int d = 0; d < 3; d++) {
        shift[3 * i + d] -= excess * mi / (mi + mj) * end[d] / r;
        shift[3 * j + d] += excess * mj / (mi + mj) * end[d] / r;
      }
      moved += 1.0;
    }
    host.sum(&moved, 1);
    if (moved == 0.0) break;
    host.reverse_sum(shift.data(), 3);
    for (int i = 0; i < nlocal; i++) {
      if (!free_flag[i]) continue;
      for (int d = 0; d < 3; d++) {
        disp[i][d] += shift[3 * i + d];
        atom->v[i][d] += shift[3 * i + d] / dt;
      }
    }
  }
}

// The random force of the step (epd_brownian.h), drawn with the resistances at its start (the
// assembly of the last end_of_step or setup): per atom and axis the Stokes and electrode part,
// per lubricated pair one deviate along the line of centres. Each owner adds its atom's share;
// the deviates are keyed by the IDs and the step, so no communication is needed.
void FixEPDIntegrate::brownian_forces(double dt)
{
  const double kT = force->boltz * temperature;
  double **x = atom->x;
  const double *radius = atom->radius;
  const tagint *tag = atom->tag;
  const int nlocal = atom->nlocal;
  const std::uint64_t step = update->ntimestep;
  const double mu = field->field_parameters().viscosity;
  const epd::WallLubrication &wall = field->wall_lubrication();
  for (int i = 0; i < nlocal; i++) {
    for (int d = 0; d < 3; d++) fbrown[i][d] = 0.0;
    if (!free_flag[i]) continue;
    double self[3], normals[6];
    for (int d = 0; d < 3; d++) self[d] = epd::stokes_resistance(mu, radius[i]);
    for (const FixEPDField::Wall &w : field->wall_list()) {
      const double gap = epd::wall_gap(x[i][w.dim], w.coord, w.side, radius[i]);
      if (field->wall_lubrication_enabled() && wall.acts(radius[i], gap))
        self[w.dim] += wall.resistance(radius[i], gap);
    }
    epd::counter_normals6(seed, (std::uint64_t) tag[i], step, normals);
    for (int d = 0; d < 3; d++)
      fbrown[i][d] = epd::brownian_force_scale(kT, self[d], dt) * normals[d];
  }
  double period[3];
  for (int d = 0; d < 3; d++) period[d] = domain->periodicity[d] ? domain->prd[d] : 0.0;
  for (const epd::Coupling &c : lubricated) {
    if (!free_flag[c.i]) continue;
    const double del[3] = {x[c.i][0] - x[c.j][0], x[c.i][1] - x[c.j][1], x[c.i][2] - x[c.j][2]};
    const std::uint64_t image = epd::pair_image_key(del, period, tag[c.i] < tag[c.j]);
    const double f =
        epd::brownian_force_scale(kT, c.beta, dt) *
        epd::pair_normal(seed, (std::uint64_t) tag[c.i], (std::uint64_t) tag[c.j], step, image);
    for (int d = 0; d < 3; d++) fbrown[c.i][d] += f * c.n[d];    // -f n on j: n flips there
  }
  add_brownian_forces();
}

void FixEPDIntegrate::add_brownian_forces()
{
  for (int i = 0; i < atom->nlocal; i++)
    for (int d = 0; d < 3; d++) fext[i][d] += fbrown[i][d];
}

// New velocities (vnew) and displacements (disp) of the free atoms for the assembled system.
void FixEPDIntegrate::advance_free(double dt, bool corrector)
{
  const int nlocal = atom->nlocal;
  // The corrector pass starts its solve from the predictor's velocities.
  if (corrector)
    for (int i = 0; i < nlocal; i++)
      for (int d = 0; d < 3; d++) vpred[i][d] = vnew[i][d];
  for (int i = 0; i < nlocal; i++) {
    if (free_flag[i]) steps[i].set_step(dt);
    for (int d = 0; d < 3; d++) {
      vnew[i][d] = atom->v[i][d];    // atoms not integrated here keep theirs and do not move
      disp[i][d] = 0.0;
    }
  }
  solver.tol = cg_tol;
  solver.advance(host, nlocal, nlocal + atom->nghost, dt, steps, free_flag.data(), atom->v, fext,
                 couplings, contacts, vnew, disp, constrained, corrector ? vpred : nullptr);
  last_cg_iterations = solver.iterations;
  last_cg_residual = solver.residual;
}

void FixEPDIntegrate::end_of_step()
{
  assemble(atom->x, false);
  if (adapt) choose_dt(false);
  double **x = atom->x;
  for (int i = 0; i < atom->nlocal; i++) {
    for (int d = 0; d < 3; d++) {
      previous[i][PREV_X + d] = x[i][d];
      previous[i][PREV_F + d] = fstiff[i][d];
    }
    previous[i][PREV_SET] = 1.0;
  }
}

/* ----------------------------------------------------------------------------------------------
   the solver's host: ghost exchange of flat per-atom arrays and global sums
------------------------------------------------------------------------------------------------- */

void FixEPDIntegrate::Host::forward(double *values, int width)
{
  fix->comm_mode = COMM_FLAT;
  fix->comm_flat = values;
  fix->comm_width = width;
  fix->comm->forward_comm(fix, width);
}

void FixEPDIntegrate::Host::reverse_sum(double *values, int width)
{
  fix->comm_mode = COMM_FLAT;
  fix->comm_flat = values;
  fix->comm_width = width;
  fix->comm->reverse_comm(fix, width);
}

void FixEPDIntegrate::Host::sum(double *values, int count)
{
  MPI_Allreduce(MPI_IN_PLACE, values, count, MPI_DOUBLE, MPI_SUM, fix->world);
}

/* ----------------------------------------------------------------------------------------------
   deposition log: events gathered on rank 0, sorted by time then id, written and flushed
------------------------------------------------------------------------------------------------- */

// Atom i deposits at `time` on `what` (atom ID, or -1 - face), its centre then at x + dx.
void FixEPDIntegrate::deposit(int i, double time, double what, const double *dx,
                              std::vector<DepositionEvent> &events)
{
  deposit_time[i] = time;
  touched[i] = what;
  DepositionEvent e;
  e.time = time;
  e.id = atom->tag[i];
  e.radius = atom->radius[i];
  for (int d = 0; d < 3; d++) e.x[d] = atom->x[i][d] + (dx ? dx[d] : 0.0);
  e.touched = (tagint) what;
  events.push_back(e);
}

// The step's events of all ranks, written by rank 0 in the order of time (then ID).
int FixEPDIntegrate::record_events(const std::vector<DepositionEvent> &events)
{
  const int size = (int) sizeof(DepositionEvent);
  int nlocal_bytes = (int) events.size() * size;
  int ntotal = 0;
  MPI_Allreduce(&nlocal_bytes, &ntotal, 1, MPI_INT, MPI_SUM, world);
  if (ntotal == 0) return 0;
  std::vector<int> counts(comm->nprocs), displs(comm->nprocs, 0);
  MPI_Gather(&nlocal_bytes, 1, MPI_INT, counts.data(), 1, MPI_INT, 0, world);
  std::vector<DepositionEvent> all(comm->me == 0 ? ntotal / size : 0);
  if (comm->me == 0)
    for (int p = 1; p < comm->nprocs; p++) displs[p] = displs[p - 1] + counts[p - 1];
  MPI_Gatherv(events.data(), nlocal_bytes, MPI_BYTE, all.data(), counts.data(), displs.data(),
              MPI_BYTE, 0, world);
  const int nevents = ntotal / size;
  if (comm->me != 0 || !log_fp) return nevents;
  std::sort(all.begin(), all.end(), [](const DepositionEvent &a, const DepositionEvent &b) {
    return a.time != b.time ? a.time < b.time : a.id < b.id;
  });
  for (const DepositionEvent &e : all)
    utils::print(log_fp, "{:.17g} {} {:.17g} {:.17g} {:.17g} {:.17g} {}\n", e.time, e.id, e.radius,
                 e.x[0], e.x[1], e.x[2], e.touched);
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

// Deposited atoms of the group at rest: slower than 1e-3 of their field-driven speed (Eq 3/4)
// (with deposit freeze, every deposited atom).
double FixEPDIntegrate::count_resting()
{
  const epd::FieldParameters &fp = field->field_parameters();
  const double e =
      sqrt(fp.efield[0] * fp.efield[0] + fp.efield[1] * fp.efield[1] + fp.efield[2] * fp.efield[2]);
  double **v = atom->v;
  double local = 0.0, global = 0.0;
  for (int i = 0; i < atom->nlocal; i++) {
    if (!(atom->mask[i] & groupbit) || deposit_time[i] < 0.0) continue;
    const double drift =
        fabs(epd::mobility(atom->radius[i], fp.rel_permittivity, fp.zeta, fp.viscosity, fp.kappa)) *
        e;
    const double speed2 = v[i][0] * v[i][0] + v[i][1] * v[i][1] + v[i][2] * v[i][2];
    if (speed2 <= 1e-6 * drift * drift) local += 1.0;
  }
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
    case 6:
      return (double) last_clamped;
    case 7:
      return solver.nactive;
    case 8:
      return (double) solver.sweeps;
    case 9:
      return (double) substeps_last;
    default:
      return count_resting();
  }
}

double FixEPDIntegrate::memory_usage()
{
  double bytes = (double) atom->nmax * NPERATOM * sizeof(double);
  bytes += (double) nmax_scratch * (1 + 6 + 3 * 10) * sizeof(double);
  bytes += (double) steps.capacity() * sizeof(epd::ExponentialStep);
  bytes += (double) couplings.capacity() * sizeof(epd::Coupling);
  bytes += (double) contacts.capacity() * sizeof(epd::Contact);
  bytes += (double) near.capacity() * sizeof(NearPair);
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
    for (int k = 0; k < n; k++) buf[m++] = (double) status[list_[k]];
  } else if (comm_mode == COMM_VEC3) {
    for (int k = 0; k < n; k++) {
      const double *p = comm_vec[list_[k]];
      buf[m++] = p[0];
      buf[m++] = p[1];
      buf[m++] = p[2];
    }
  } else {
    for (int k = 0; k < n; k++) {
      const double *p = comm_flat + (size_t) comm_width * list_[k];
      for (int c = 0; c < comm_width; c++) buf[m++] = p[c];
    }
  }
  return m;
}

void FixEPDIntegrate::unpack_forward_comm(int n, int first, double *buf)
{
  int m = 0;
  const int last = first + n;
  if (comm_mode == COMM_STATUS) {
    for (int i = first; i < last; i++) status[i] = (unsigned char) buf[m++];
  } else if (comm_mode == COMM_VEC3) {
    for (int i = first; i < last; i++) {
      comm_vec[i][0] = buf[m++];
      comm_vec[i][1] = buf[m++];
      comm_vec[i][2] = buf[m++];
    }
  } else {
    for (int i = first; i < last; i++) {
      double *p = comm_flat + (size_t) comm_width * i;
      for (int c = 0; c < comm_width; c++) p[c] = buf[m++];
    }
  }
}

// Reverse communication (solver arrays only): ghosts' contributions added to their owners.
int FixEPDIntegrate::pack_reverse_comm(int n, int first, double *buf)
{
  int m = 0;
  for (int i = first; i < first + n; i++) {
    const double *p = comm_flat + (size_t) comm_width * i;
    for (int c = 0; c < comm_width; c++) buf[m++] = p[c];
  }
  return m;
}

void FixEPDIntegrate::unpack_reverse_comm(int n, int *list_, double *buf)
{
  int m = 0;
  for (int k = 0; k < n; k++) {
    double *p = comm_flat + (size_t) comm_width * list_[k];
    for (int c = 0; c < comm_width; c++) p[c] += buf[m++];
  }
}
