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
#include <type_traits>

using namespace LAMMPS_NS;
using namespace FixConst;

static_assert(std::is_same<tagint, epd::tag_t>::value,
              "epd::tag_t must be LAMMPS' tagint: build the core with EPD_TAG_INT64 for BIGBIG");

static const char *const STYLE = "Fix epd/integrate";
// Per atom: deposition time, what it touched, and its step history (epd::StepHistory).
static constexpr int NPREV = epd::StepHistory::size;
static constexpr int NPERATOM = 2 + NPREV;

FixEPDIntegrate::FixEPDIntegrate(LAMMPS *lmp, int narg, char **arg) :
    Fix(lmp, narg, arg), max_move_user(0.0), log_fp(nullptr), field(nullptr), lubricate(nullptr),
    vdw(nullptr), dlayer(nullptr), list(nullptr), deposit_time(nullptr), touched(nullptr),
    history(nullptr), host(this), comm_width(3), comm_flat(nullptr), comm_flags(nullptr),
    dt_next(0.0)
{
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

  epd::IntegrateSettings &set = core.settings;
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
      set.xfrac = number("adapt xfrac", iarg + 1);
      set.dtmin = number("adapt dtmin", iarg + 2);
      set.dtmax = number("adapt dtmax", iarg + 3);
      if (!(set.xfrac > 0.0 && set.xfrac < 1.0))
        error->all(FLERR, "{} adapt xfrac must be in (0, 1), got {}", STYLE, arg[iarg + 1]);
      if (!(set.dtmin > 0.0))
        error->all(FLERR, "{} adapt dtmin must be > 0, got {}", STYLE, arg[iarg + 2]);
      if (!(set.dtmax >= set.dtmin))
        error->all(FLERR, "{} adapt dtmax must be >= dtmin, got {}", STYLE, arg[iarg + 3]);
      set.adapt = true;
      iarg += 4;
    } else if (strcmp(key, "deposit") == 0) {
      set.freeze = either(key, iarg + 1, "freeze", "contact");
      iarg += 2;
    } else if (strcmp(key, "hmin") == 0) {
      set.deposit_gap = positive(key, iarg + 1);
      iarg += 2;
    } else if (strcmp(key, "range") == 0) {
      set.range_factor = positive(key, iarg + 1);
      iarg += 2;
    } else if (strcmp(key, "temperature") == 0) {
      set.temperature = positive(key, iarg + 1, true);
      iarg += 2;
    } else if (strcmp(key, "seed") == 0) {
      const double s = number(key, iarg + 1);
      if (!(s > 0.0) || s != std::floor(s))
        error->all(FLERR, "{} seed must be a positive integer, got {}", STYLE, arg[iarg + 1]);
      set.seed = (std::uint64_t) s;
      have_seed = true;
      iarg += 2;
    } else if (strcmp(key, "log") == 0) {
      if (iarg + 1 >= narg) error->all(FLERR, "Illegal {} command: log expects a file name", cmd);
      log_name = arg[iarg + 1];
      iarg += 2;
    } else if (strcmp(key, "inertia") == 0) {
      set.inertia = yes_no(key, iarg + 1);
      iarg += 2;
    } else if (strcmp(key, "max_move") == 0) {
      max_move_user = positive(key, iarg + 1);
      iarg += 2;
    } else if (strcmp(key, "substep") == 0) {
      set.substep = yes_no(key, iarg + 1);
      iarg += 2;
    } else if (strcmp(key, "capture") == 0) {
      set.catch_captures = either(key, iarg + 1, "catch", "resolve");
      iarg += 2;
    } else if (strcmp(key, "cg_tol") == 0) {
      set.cg_tol = positive(key, iarg + 1);
      iarg += 2;
    } else {
      error->all(FLERR, "Unknown fix epd/integrate keyword: {}", key);
    }
  }
  if (set.temperature > 0.0 && !have_seed)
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
  memory->destroy(history);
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
  core.settings.kT = force->boltz * core.settings.temperature;
  dt_next = update->dt;
}

void FixEPDIntegrate::init_list(int, NeighList *ptr)
{
  list = ptr;
}

// The views of this step for the core: atoms, neighbour list, electrodes, laws per type pair.
void FixEPDIntegrate::bind()
{
  epd::SceneView scene;
  scene.nlocal = atom->nlocal;
  scene.nghost = atom->nghost;
  scene.x = atom->x;
  scene.v = atom->v;
  scene.f = atom->f;
  scene.omega = atom->omega;
  scene.torque = atom->torque;
  scene.radius = atom->radius;
  scene.rmass = atom->rmass;
  scene.type = atom->type;
  scene.mask = atom->mask;
  scene.tag = atom->tag;
  scene.groupbit = groupbit;
  if (list) {
    scene.neighbors.inum = list->inum;
    scene.neighbors.ilist = list->ilist;
    scene.neighbors.numneigh = list->numneigh;
    scene.neighbors.firstneigh = list->firstneigh;
    scene.neighbors.mask = NEIGHMASK;
  }
  scene.skin = neighbor->skin;
  for (int d = 0; d < 3; d++) scene.period[d] = domain->periodicity[d] ? domain->prd[d] : 0.0;

  electrodes.params = field->field_parameters();
  electrodes.wall = field->wall_lubrication();
  electrodes.wall_lubrication_on = field->wall_lubrication_enabled();
  electrodes.walls.clear();
  for (const FixEPDField::Wall &w : field->wall_list())
    electrodes.walls.push_back(epd::make_electrode(w.dim, w.side, w.coord));

  const int ntypes = atom->ntypes;
  interactions.resize(ntypes);
  interactions.lubrication_on = lubricate != nullptr;
  interactions.vdw_on = vdw != nullptr;
  interactions.dlayer_on = dlayer != nullptr;
  interactions.lubrication = lubricate ? lubricate->lubrication() : epd::PairLubrication();
  for (int it = 1; it <= ntypes; it++)
    for (int jt = 1; jt <= ntypes; jt++) {
      epd::TypePairLaws &law = interactions.at(it, jt);
      law.lubricated = lubricate && lubricate->acts_on_types(it, jt);
      law.attracts = vdw && vdw->acts_on_types(it, jt);
      if (law.attracts) law.vdw = vdw->evaluator(it, jt);
      law.repels = dlayer && dlayer->acts_on_types(it, jt);
      if (law.repels) law.dlayer = dlayer->evaluator(it, jt);
    }
  core.bind(scene, {deposit_time, touched, history}, electrodes, interactions, host);
}

/* ----------------------------------------------------------------------------------------------
   run start, step, end of step; the time step change protocol (as fix dt/reset)
------------------------------------------------------------------------------------------------- */

void FixEPDIntegrate::apply_dt(double dt)
{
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

void FixEPDIntegrate::setup(int /*vflag*/)
{
  // Default largest move: the neighbour cut-off (a move up to it is followed by the next
  // neighbour-list build and ghost exchange), and less than half of any periodic box length.
  // Set here, after Neighbor::init().
  double max_move = neighbor->cutneighmax;
  for (int d = 0; d < 3; d++)
    if (domain->periodicity[d]) max_move = std::min(max_move, 0.5 * domain->prd[d]);
  if (max_move_user > 0.0) max_move = max_move_user;
  if (!(max_move > 0.0)) max_move = HUGE_VAL;
  core.settings.max_move = max_move;

  // An atom whose centre lies behind an electrode cannot be placed back unambiguously.
  bind();
  epd::Electrode wall = epd::make_electrode(0, 1, 0.0);
  const tagint behind = core.behind_electrode(wall);
  double face[2] = {(double) wall.dim, (double) wall.side}, which[2];
  tagint tag;
  if (EPD::lowest_flagged_atom(lmp, behind, face, tag, which))
    error->all(FLERR, "{}: atom {} starts inside the electrode {}{} (centre behind the wall)",
               STYLE, tag, "xyz"[(int) which[0]], which[1] > 0 ? "lo" : "hi");
  core.assemble_start();

  // Atoms starting within hmin of an electrode are deposited at once.
  std::vector<epd::DepositionEvent> events;
  const double now = update->atime + (update->ntimestep - update->atimestep) * update->dt;
  core.deposit_touching(now, events);
  if (record_events(events) > 0) core.assemble_start();
  if (core.settings.adapt) apply_dt(core.choose_step(true));
}

void FixEPDIntegrate::initial_integrate(int /*vflag*/)
{
  const double dt = update->dt;
  const double t_start = update->atime + (update->ntimestep - 1 - update->atimestep) * dt;
  std::vector<epd::DepositionEvent> events;
  bind();
  core.advance(dt, t_start, (std::uint64_t) update->ntimestep, events);
  record_events(events);
}

void FixEPDIntegrate::end_of_step()
{
  bind();
  core.assemble_start();
  if (core.settings.adapt) apply_dt(core.choose_step(false));
  core.remember_step();
}

/* ----------------------------------------------------------------------------------------------
   the core's host: ghost exchange of flat per-atom arrays and atom states, reductions
------------------------------------------------------------------------------------------------- */

void FixEPDIntegrate::Host::forward(double *values, int width)
{
  fix->comm_flags = nullptr;
  fix->comm_flat = values;
  fix->comm_width = width;
  fix->comm->forward_comm(fix, width);
}

void FixEPDIntegrate::Host::forward_flags(unsigned char *flags)
{
  fix->comm_flags = flags;
  fix->comm->forward_comm(fix, 1);
  fix->comm_flags = nullptr;
}

void FixEPDIntegrate::Host::reverse_sum(double *values, int width)
{
  fix->comm_flags = nullptr;
  fix->comm_flat = values;
  fix->comm_width = width;
  fix->comm->reverse_comm(fix, width);
}

void FixEPDIntegrate::Host::sum(double *values, int count)
{
  MPI_Allreduce(MPI_IN_PLACE, values, count, MPI_DOUBLE, MPI_SUM, fix->world);
}

void FixEPDIntegrate::Host::min(double *values, int count)
{
  MPI_Allreduce(MPI_IN_PLACE, values, count, MPI_DOUBLE, MPI_MIN, fix->world);
}

void FixEPDIntegrate::Host::max(double *values, int count)
{
  MPI_Allreduce(MPI_IN_PLACE, values, count, MPI_DOUBLE, MPI_MAX, fix->world);
}

void FixEPDIntegrate::Host::stop_at_lowest(epd::tag_t mine, const std::string &message)
{
  EPD::stop_at_lowest(fix->lmp, mine, message);
}

int FixEPDIntegrate::pack_forward_comm(int n, int *list_, double *buf, int, int *)
{
  int m = 0;
  if (comm_flags) {
    for (int k = 0; k < n; k++) buf[m++] = (double) comm_flags[list_[k]];
    return m;
  }
  for (int k = 0; k < n; k++) {
    const double *p = comm_flat + (size_t) comm_width * list_[k];
    for (int c = 0; c < comm_width; c++) buf[m++] = p[c];
  }
  return m;
}

void FixEPDIntegrate::unpack_forward_comm(int n, int first, double *buf)
{
  int m = 0;
  const int last = first + n;
  if (comm_flags) {
    for (int i = first; i < last; i++) comm_flags[i] = (unsigned char) buf[m++];
    return;
  }
  for (int i = first; i < last; i++) {
    double *p = comm_flat + (size_t) comm_width * i;
    for (int c = 0; c < comm_width; c++) p[c] = buf[m++];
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

/* ----------------------------------------------------------------------------------------------
   deposition log: events gathered on rank 0, sorted by time then id, written and flushed
------------------------------------------------------------------------------------------------- */

int FixEPDIntegrate::record_events(const std::vector<epd::DepositionEvent> &events)
{
  const int width = epd::DepositionEvent::size;
  int nmine = (int) events.size() * width;
  int ntotal = 0;
  MPI_Allreduce(&nmine, &ntotal, 1, MPI_INT, MPI_SUM, world);
  if (ntotal == 0) return 0;
  std::vector<double> packed(nmine);
  for (size_t k = 0; k < events.size(); k++) events[k].pack(&packed[width * k]);
  std::vector<int> counts(comm->nprocs), displs(comm->nprocs, 0);
  MPI_Gather(&nmine, 1, MPI_INT, counts.data(), 1, MPI_INT, 0, world);
  std::vector<double> gathered(comm->me == 0 ? ntotal : 0);
  if (comm->me == 0)
    for (int p = 1; p < comm->nprocs; p++) displs[p] = displs[p - 1] + counts[p - 1];
  MPI_Gatherv(packed.data(), nmine, MPI_DOUBLE, gathered.data(), counts.data(), displs.data(),
              MPI_DOUBLE, 0, world);
  const int nevents = ntotal / width;
  if (comm->me != 0 || !log_fp) return nevents;
  std::vector<epd::DepositionEvent> all;
  for (int k = 0; k < nevents; k++)
    all.push_back(epd::DepositionEvent::unpack(&gathered[width * k]));
  std::sort(all.begin(), all.end(),
            [](const epd::DepositionEvent &a, const epd::DepositionEvent &b) {
              return a.time != b.time ? a.time < b.time : a.id < b.id;
            });
  for (const epd::DepositionEvent &e : all)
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
      return core.cg_iterations();
    case 2:
      return core.cg_residual();
    case 3:
      return core.coupled_pairs();
    case 4:
      return (double) core.limiting_atom();
    case 5:
      return (double) core.limiting_kind();
    case 6:
      return core.clamped();
    case 7:
      return core.active_contacts();
    case 8:
      return (double) core.solver_sweeps();
    case 9:
      return core.substeps();
    default:
      return count_resting();
  }
}

double FixEPDIntegrate::memory_usage()
{
  return (double) atom->nmax * NPERATOM * sizeof(double) + core.memory_usage();
}

/* ----------------------------------------------------------------------------------------------
   per-atom state that travels with atoms and into restart files
------------------------------------------------------------------------------------------------- */

void FixEPDIntegrate::grow_arrays(int nmax)
{
  memory->grow(deposit_time, nmax, "epd/integrate:deposit_time");
  memory->grow(touched, nmax, "epd/integrate:touched");
  memory->grow(history, nmax, NPREV, "epd/integrate:history");
  vector_atom = deposit_time;
}

void FixEPDIntegrate::copy_arrays(int i, int j, int /*delflag*/)
{
  deposit_time[j] = deposit_time[i];
  touched[j] = touched[i];
  for (int k = 0; k < NPREV; k++) history[j][k] = history[i][k];
}

void FixEPDIntegrate::set_arrays(int i)
{
  deposit_time[i] = -1.0;
  touched[i] = 0.0;
  epd::StepHistory().pack(history[i]);
}

int FixEPDIntegrate::pack_exchange(int i, double *buf)
{
  buf[0] = deposit_time[i];
  buf[1] = touched[i];
  for (int k = 0; k < NPREV; k++) buf[2 + k] = history[i][k];
  return NPERATOM;
}

int FixEPDIntegrate::unpack_exchange(int nlocal, double *buf)
{
  deposit_time[nlocal] = buf[0];
  touched[nlocal] = buf[1];
  for (int k = 0; k < NPREV; k++) history[nlocal][k] = buf[2 + k];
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
