/* The member functions of epd_host::IntegrateFix (epd_integrate_fix.h) that bind the host's
   state to the core, run the core's steps, change the time step and give the outputs. */

#ifndef EPD_INTEGRATE_FIX_IMPL_H
#define EPD_INTEGRATE_FIX_IMPL_H

#include <algorithm>
#include <cmath>
#include <cstring>

namespace epd_host {

// The views of this step for the core: atoms and neighbour list (the host reallocates and
// resorts them), with the electrodes and laws of the run (bind_laws()).
template <class HostFix, class Api, class Styles> void IntegrateFix<HostFix, Api, Styles>::bind()
{
  auto *atom = this->atom;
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
  scene.groupbit = this->groupbit;
  if (list) {
    scene.neighbors.inum = list->inum;
    scene.neighbors.ilist = list->ilist;
    scene.neighbors.numneigh = list->numneigh;
    scene.neighbors.firstneigh = list->firstneigh;
    scene.neighbors.mask = NEIGHMASK;
  }
  scene.skin = this->neighbor->skin;
  auto *domain = this->domain;
  for (int d = 0; d < 3; d++) scene.period[d] = domain->periodicity[d] ? domain->prd[d] : 0.0;

  core.bind(scene, {deposit_time, touched, history, rest_steps}, electrodes, interactions, host);
}

// The electrodes and the laws per type pair, which stay the same over a run: once at its setup
// (a pair_coeff or fix change between runs is seen by the next one).
template <class HostFix, class Api, class Styles>
void IntegrateFix<HostFix, Api, Styles>::bind_laws()
{
  auto *atom = this->atom;
  electrodes.params = field->field_parameters();
  electrodes.wall = field->wall_lubrication();
  electrodes.wall_lubrication_on = field->wall_lubrication_enabled();
  electrodes.walls = field->wall_list();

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
}

template <class HostFix, class Api, class Styles>
void IntegrateFix<HostFix, Api, Styles>::setup(int)
{
  auto *update = this->update;
  // Default largest move: the neighbour cut-off (a move up to it is followed by the next
  // neighbour-list build and ghost exchange), and less than half of any periodic box length.
  // Set here, after Neighbor::init().
  double max_move = this->neighbor->cutneighmax;
  for (int d = 0; d < 3; d++)
    if (this->domain->periodicity[d]) max_move = std::min(max_move, 0.5 * this->domain->prd[d]);
  if (args.max_move_user > 0.0) max_move = args.max_move_user;
  if (!(max_move > 0.0)) max_move = HUGE_VAL;
  core.settings.max_move = max_move;

  // An atom whose centre lies behind an electrode cannot be placed back unambiguously.
  bind_laws();
  bind();
  epd::Electrode wall = epd::make_electrode(0, 1, 0.0);
  const epd::tag_t behind = core.behind_electrode(wall);
  double face[2] = {(double) wall.dim, (double) wall.side}, which[2];
  epd::tag_t tag;
  if (lowest_flagged_atom(this->world, behind, face, tag, which))
    Api::fail(this->lmp, __FILE__, __LINE__,
              text(kIntegrateStyle, ": atom ", tag, " starts inside the electrode ",
                   "xyz"[(int) which[0]], which[1] > 0 ? "lo" : "hi", " (centre behind the wall)"));
  core.assemble_start();

  // Atoms starting within hmin of an electrode are deposited at once.
  std::vector<epd::DepositionEvent> events;
  const double now = update->atime + (update->ntimestep - update->atimestep) * update->dt;
  core.deposit_touching(now, events);
  if (record_events(events) > 0) core.assemble_start();
  if (core.settings.adapt) apply_dt(core.choose_step(true));
}

template <class HostFix, class Api, class Styles>
void IntegrateFix<HostFix, Api, Styles>::initial_integrate(int)
{
  auto *update = this->update;
  const double dt = update->dt;
  const double t_start = update->atime + (update->ntimestep - 1 - update->atimestep) * dt;
  std::vector<epd::DepositionEvent> events;
  bind();
  core.advance(dt, t_start, (std::uint64_t) update->ntimestep, events);
  // A step retaken shorter (a failed contact solve): the clock ends this step at its real end.
  if (core.step_taken() != dt) {
    Api::retake_dt(this->lmp, t_start + core.step_taken(), core.step_taken());
    dt_next = core.step_taken();
  }
  record_events(events);
}

template <class HostFix, class Api, class Styles>
void IntegrateFix<HostFix, Api, Styles>::end_of_step()
{
  bind();
  core.update_sleep();
  core.assemble_start();
  if (core.settings.adapt) apply_dt(core.choose_step(false));
  core.remember_step();
}

/* ----------------------------------------------------------------------------------------------
   ghost communication of the core's arrays
------------------------------------------------------------------------------------------------- */

namespace detail {
  // The owners' rows of W doubles into the buffer: a fixed width unrolls the copy (the widths
  // the core exchanges are 3 and 6; several exchanges per solver iteration).
  template <int W> inline int pack_rows(int n, const int *sendlist, const double *rows, double *buf)
  {
    for (int k = 0; k < n; k++) {
      const double *p = rows + (size_t) W * sendlist[k];
      for (int c = 0; c < W; c++) buf[(size_t) W * k + c] = p[c];
    }
    return W * n;
  }
}    // namespace detail

template <class HostFix, class Api, class Styles>
int IntegrateFix<HostFix, Api, Styles>::pack_ghost_rows(int n, const int *sendlist,
                                                        double *buf) const
{
  if (comm_flags) {
    for (int k = 0; k < n; k++) buf[k] = (double) comm_flags[sendlist[k]];
    return n;
  }
  if (comm_width == 3) return detail::pack_rows<3>(n, sendlist, comm_flat, buf);
  if (comm_width == 6) return detail::pack_rows<6>(n, sendlist, comm_flat, buf);
  int m = 0;
  for (int k = 0; k < n; k++) {
    const double *p = comm_flat + (size_t) comm_width * sendlist[k];
    for (int c = 0; c < comm_width; c++) buf[m++] = p[c];
  }
  return m;
}

// The ghosts first .. first + n - 1 are consecutive rows: one block copy.
template <class HostFix, class Api, class Styles>
void IntegrateFix<HostFix, Api, Styles>::unpack_ghost_rows(int n, int first, const double *buf)
{
  if (comm_flags) {
    for (int k = 0; k < n; k++) comm_flags[first + k] = (unsigned char) buf[k];
    return;
  }
  std::memcpy(comm_flat + (size_t) comm_width * first, buf,
              (size_t) comm_width * n * sizeof(double));
}

/* ----------------------------------------------------------------------------------------------
   output: f_ID = number deposited; f_ID[1..13] (see docs/fix_epd_integrate.rst)
------------------------------------------------------------------------------------------------- */

template <class HostFix, class Api, class Styles>
double IntegrateFix<HostFix, Api, Styles>::compute_scalar()
{
  auto *atom = this->atom;
  double local = 0.0, global = 0.0;
  for (int i = 0; i < atom->nlocal; i++)
    if ((atom->mask[i] & this->groupbit) && deposit_time[i] >= 0.0) local += 1.0;
  MPI_Allreduce(&local, &global, 1, MPI_DOUBLE, MPI_SUM, this->world);
  return global;
}

// Deposited atoms of the group at rest: slower than epd::rest_speed (1e-3 of their field-driven
// speed, Eq 3/4; with deposit freeze, every deposited atom).
template <class HostFix, class Api, class Styles>
double IntegrateFix<HostFix, Api, Styles>::count_resting()
{
  auto *atom = this->atom;
  const epd::FieldParameters &fp = field->field_parameters();
  double **v = atom->v;
  double local = 0.0, global = 0.0;
  for (int i = 0; i < atom->nlocal; i++) {
    if (!(atom->mask[i] & this->groupbit) || deposit_time[i] < 0.0) continue;
    const double rest = epd::rest_speed(atom->radius[i], fp);
    const double speed2 = v[i][0] * v[i][0] + v[i][1] * v[i][1] + v[i][2] * v[i][2];
    if (speed2 <= rest * rest) local += 1.0;
  }
  MPI_Allreduce(&local, &global, 1, MPI_DOUBLE, MPI_SUM, this->world);
  return global;
}

// Atoms of the group asleep (deposit contact with sleep): fixed until disturbed.
template <class HostFix, class Api, class Styles>
double IntegrateFix<HostFix, Api, Styles>::count_asleep()
{
  auto *atom = this->atom;
  double local = 0.0, global = 0.0;
  for (int i = 0; i < atom->nlocal; i++)
    if ((atom->mask[i] & this->groupbit) && core.settings.asleep(deposit_time[i], rest_steps[i]))
      local += 1.0;
  MPI_Allreduce(&local, &global, 1, MPI_DOUBLE, MPI_SUM, this->world);
  return global;
}

template <class HostFix, class Api, class Styles>
double IntegrateFix<HostFix, Api, Styles>::compute_vector(int n)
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
    case 10:
      return count_resting();
    case 12:
      return count_asleep();
    default:
      return (double) core.retakes();
  }
}

}    // namespace epd_host

#endif
