// The linear system of a step of epd::Integrator: atom states, near pairs, held and lone atoms,
// self- and pair resistances, explicit forces, contacts and terminal velocities.

#include "epd_integrate.h"

#include <algorithm>
#include <cmath>

namespace epd {

void Vec3Array::resize(int n)
{
  if ((size_t) n * 3 <= data_.size()) return;
  data_.resize((size_t) n * 3);
  rows_.clear();    // made again by rows()
}

double **Vec3Array::rows()
{
  const size_t n = data_.size() / 3;
  if (rows_.size() != n) {
    rows_.resize(n);
    for (size_t i = 0; i < n; i++) rows_[i] = &data_[3 * i];
  }
  return rows_.data();
}

void Integrator::bind(const SceneView &view, const AtomRecords &records,
                      const ElectrodeField &electrodes, const Interactions &interactions,
                      Host &comm)
{
  scene = view;
  rec = records;
  field = &electrodes;
  laws = &interactions;
  host = &comm;
}

bool Integrator::resistance_varies() const
{
  return (!field->walls.empty() && field->wall_lubrication_on) || laws->lubrication_on ||
         laws->vdw_on || laws->dlayer_on;
}

void Integrator::grow_scratch()
{
  // Each array over the atoms that read it (ghosts only for those exchanged), and only when
  // the run needs it: the step control's with adapt, the midpoint's with a varying resistance,
  // the random force with Brownian motion.
  const int nlocal = scene.nlocal, nall = nlocal + scene.nghost;
  if (status.size() < (size_t) nall) status.resize(nall);
  resistance.resize(6 * (size_t) nlocal);
  for (Vec3Array *vec : {&fext, &fstiff, &vnew}) vec->resize(nlocal);
  disp.resize(nall);
  if (periodic()) xowner.resize(nall);
  if (settings.adapt) {
    fheld.resize(nlocal);
    vterm.resize(nall);
    vbound.resize(nall);
    fcapture.resize(nlocal);
  }
  if (resistance_varies()) {
    half.resize(nall);
    xmid.resize(nall);
  }
  if (settings.temperature > 0.0) fbrown.resize(nlocal);
}

double Integrator::memory_usage() const
{
  double bytes = (double) status.capacity() + resistance.capacity() * sizeof(double);
  for (const Vec3Array *vec : {&fext, &fheld, &fstiff, &vterm, &vbound, &fcapture, &vnew, &disp,
                               &half, &xmid, &xowner, &fbrown})
    bytes += (double) vec->bytes();
  bytes += (double) steps.capacity() * sizeof(ExponentialStep);
  bytes += (double) (couplings.capacity() + lubricated.capacity()) * sizeof(Coupling);
  bytes += (double) contacts.capacity() * sizeof(Contact) +
           (double) predicted.capacity() * sizeof(PredictedContact);
  bytes += (double) near.capacity() * sizeof(NearPair);
  bytes += (double) capture_rates.capacity() * sizeof(CaptureRates);
  bytes += (double) held_shift.capacity() * sizeof(double);
  bytes += (double) (free_flag.capacity() + constrained.capacity() + held.capacity() +
                     on_deposit.capacity() + lone.capacity());
  bytes += (double) (near_first.capacity() + near_count.capacity()) * sizeof(int);
  return bytes + solver.memory_usage();
}

double Integrator::surface_fpair_of(int i, int j, double gap, double r, bool with_vdw,
                                    bool with_dl) const
{
  const TypePairLaws &law = laws->at(scene.type[i], scene.type[j]);
  const double ri = scene.radius[i], rj = scene.radius[j];
  double fpair = 0.0;
  if (with_vdw && law.attracts && law.vdw.acts(ri, rj, gap))
    fpair += law.vdw.force_over_r(ri, rj, gap, r);
  if (with_dl && law.repels && law.dlayer.acts(ri, rj, gap))
    fpair += law.dlayer.force_over_r(ri, rj, gap, r);
  return fpair;
}

void Integrator::set_states()
{
  for (int i = 0; i < scene.nlocal; i++) {
    unsigned char state = (scene.mask[i] & scene.groupbit) ? 0 : STATE_PRESCRIBED;
    if (state == 0 && rec.deposit_time[i] >= 0.0 && settings.freeze) state = STATE_FROZEN;
    if (state == 0 && settings.sleeping() &&
        settings.asleep(rec.deposit_time[i], rec.rest_steps[i]))
      state = STATE_FROZEN | STATE_ASLEEP;
    if (rec.deposit_time[i] >= 0.0) state |= STATE_DEPOSITED;
    status[i] = state;
  }
  host->forward_flags(status.data());
  // An atom asleep is at rest: its ghosts too, also in the step it falls asleep (their velocities
  // came before), as the contacts and the drag of their partners read them.
  if (!settings.sleeping()) return;
  for (int i = scene.nlocal; i < scene.nlocal + scene.nghost; i++)
    if (is_asleep(status[i]))
      for (int d = 0; d < 3; d++) scene.v[i][d] = 0.0;
}

// Whether a pair at the gap `reach` is within reach of an interaction or of the step control.
bool Integrator::within_reach(int i, int j, double reach) const
{
  const double ri = scene.radius[i], rj = scene.radius[j];
  const TypePairLaws &law = laws->at(scene.type[i], scene.type[j]);
  bool within = reach <= settings.range_factor * std::max(ri, rj);
  if (laws->lubrication_on && law.lubricated)
    within = within || laws->lubrication.acts(ri, rj, reach);
  if (laws->vdw_on && law.attracts) within = within || law.vdw.acts(ri, rj, reach);
  if (laws->dlayer_on && law.repels) within = within || law.dlayer.acts(ri, rj, reach);
  return within;
}

// Pairs (free i, any j) within reach of an interaction or a contact at the start of the step,
// with a margin of the neighbour skin for the midpoint pass.
void Integrator::find_near_pairs()
{
  near.clear();
  near_first.assign(scene.nlocal, 0);
  near_count.assign(scene.nlocal, 0);
  const NeighborView &list = scene.neighbors;
  if (!list.ilist) return;
  double **x = scene.x;
  const double *radius = scene.radius;
  for (int ii = 0; ii < list.inum; ii++) {
    const int i = list.ilist[ii];
    if (!is_free(status[i])) continue;
    near_first[i] = (int) near.size();
    const int *jlist = list.firstneigh[i];
    for (int jj = 0; jj < list.numneigh[i]; jj++) {
      const int j = jlist[jj] & list.mask;
      const PairGeometry g = pair_geometry(x[i], x[j], radius[i], radius[j]);
      if (g.r == 0.0) continue;
      const double gap = g.gap;
      if (!within_reach(i, j, gap - scene.skin)) continue;
      near.push_back({i, j, gap <= 1.5 * settings.deposit_gap && contact_holds(i, j, gap)});
    }
    near_count[i] = (int) near.size() - near_first[i];
    // In the order of the partners' positions (x, then y, then z), not of the host's neighbour
    // list, which depends on the decomposition (and the IDs too, as create_atoms numbers them
    // by rank): every per-atom sum over near pairs is then made in the same order on any number
    // of ranks.
    std::sort(near.begin() + near_first[i], near.end(), [&](const NearPair &a, const NearPair &b) {
      return std::lexicographical_compare(x[a.j], x[a.j] + 3, x[b.j], x[b.j] + 3);
    });
  }
}

// Atoms whose only neighbours within reach are deposited (frozen) atoms: nothing they do
// changes the motion of another free atom over a step, so their approach to the deposit or the
// electrode is integrated alone with sub-steps (epd_lone_approach.h), not by the global step.
// (Not with deposit contact, even next to a sleeping deposit: a sub-stepped approach there ends
// at the contact at rest for the rest of the step, which with friction shifted deposition times
// of the paper scene by up to 2 %.)
void Integrator::find_lone()
{
  lone.assign(scene.nlocal, 0);
  if (!settings.substep || !settings.adapt || !settings.freeze) return;
  for (int i = 0; i < scene.nlocal; i++) {
    if (!is_free(status[i]) || held[i]) continue;
    bool alone = true;
    for (int k = near_first[i]; k < near_first[i] + near_count[i] && alone; k++)
      alone = is_frozen(status[near[k].j]) && is_deposited(status[near[k].j]);
    lone[i] = alone ? 1 : 0;
  }
}

// Atoms held by a touching contact at the start of the step (pairs, and electrodes with
// deposit contact): their stiff internal forces are balanced by the constraints.
void Integrator::find_held()
{
  held.assign(scene.nlocal, 0);
  on_deposit.assign(scene.nlocal, 0);
  for (const NearPair &p : near) {
    if (!p.touching) continue;
    held[p.i] = 1;
    if (is_deposited(status[p.j])) on_deposit[p.i] = 1;
  }
  if (settings.freeze || settings.temperature > 0.0) return;    // walls do not adhere
  for (int i = 0; i < scene.nlocal; i++) {
    if (!is_free(status[i])) continue;
    for (const Electrode &w : field->walls)
      if (electrode_gap(w, scene.x[i], scene.radius[i]) <= 1.5 * settings.deposit_gap)
        held[i] = on_deposit[i] = 1;
  }
}

void Integrator::assemble_start()
{
  grow_scratch();
  set_states();
  // The owners' positions on the ghosts too, for the periodic images of contact_lines() (read
  // only along a periodic dimension).
  if (periodic()) {
    for (int i = 0; i < scene.nlocal; i++)
      for (int d = 0; d < 3; d++) xowner[i][d] = scene.x[i][d];
    host->forward(xowner.flat(), 3);
  }
  find_near_pairs();
  find_held();
  find_lone();
  find_groups();
  assemble(scene.x, false);
}

/* ----------------------------------------------------------------------------------------------
   The linear system of a step, at positions x (the start of the step, or its midpoint):
   self-resistances, explicit forces (plus lubrication with atoms of known velocity), the
   lubricated pairs of two free atoms, the contacts, and terminal velocities for the step
   control. The lubrication of a touching pair is replaced by its contact constraint.
------------------------------------------------------------------------------------------------- */

void Integrator::assemble(double **x, bool midpoint)
{
  const int nlocal = scene.nlocal;
  free_flag.assign(nlocal, 0);
  add_self_resistances(x);
  if (midpoint && (laws->vdw_on || laws->dlayer_on)) add_midpoint_surface_forces(x);
  for (int i = 0; i < nlocal; i++)
    for (int d = 0; d < 3; d++) fstiff[i][d] = fext[i][d];
  if (settings.adapt)    // fheld: the force of the terminal velocities (step control)
    for (int i = 0; i < nlocal; i++)
      for (int d = 0; d < 3; d++) fheld[i][d] = fext[i][d];
  add_pair_terms(x, midpoint);
  add_wall_contacts();

  steps.resize(nlocal);
  const bool terminal = settings.adapt;    // terminal velocities serve the step control only
  for (int i = 0; i < nlocal; i++) {
    if (!is_free(status[i])) {
      const double scale = is_frozen(status[i]) ? 0.0 : 1.0;
      if (terminal)
        for (int d = 0; d < 3; d++) vterm[i][d] = scale * scene.v[i][d];
      continue;
    }
    const double *a = &resistance[6 * (size_t) i];
    const double a3[3][3] = {{a[0], a[3], a[4]}, {a[3], a[1], a[5]}, {a[4], a[5], a[2]}};
    const double mass =
        settings.inertia ? scene.rmass[i] + added_mass(scene.radius[i], field->params.fluid_density)
                         : 0.0;
    steps[i] = ExponentialStep(a3, mass);
    if (terminal) steps[i].terminal(fheld[i], vterm[i]);
  }
}

// Stokes drag and electrode lubrication of each free atom; its explicit force.
void Integrator::add_self_resistances(double **x)
{
  for (int i = 0; i < scene.nlocal; i++) {
    double *a = &resistance[6 * (size_t) i];
    for (int k = 0; k < 6; k++) a[k] = 0.0;
    for (int d = 0; d < 3; d++) fext[i][d] = 0.0;
    if (!is_free(status[i])) continue;
    free_flag[i] = lone[i] ? 0 : 1;
    const double gamma = stokes_resistance(field->params.viscosity, scene.radius[i]);
    for (int d = 0; d < 3; d++) {
      a[d] = gamma;
      fext[i][d] = scene.f[i][d];
    }
    for (const Electrode &w : field->walls) {
      const double gap = electrode_gap(w, x[i], scene.radius[i]);
      if (field->wall_lubrication_on && field->wall.acts(scene.radius[i], gap))
        a[w.dim] += field->wall.resistance(scene.radius[i], gap);
    }
  }
}

// At the midpoint, the van der Waals attraction (explicit, steep near contact) and the double
// layer are taken at the midpoint too, which makes a capture second order like the lubrication:
// the force array holds them at the start, replaced here by their midpoint values.
void Integrator::add_midpoint_surface_forces(double **x)
{
  double **x0 = scene.x;
  for (const NearPair &p : near) {
    const int i = p.i, j = p.j;
    for (int k = 0; k < 2; k++) {
      double **pos = (k == 0) ? x : x0;
      const double sign = (k == 0) ? 1.0 : -1.0;
      const PairGeometry g = pair_geometry(pos[i], pos[j], scene.radius[i], scene.radius[j]);
      if (g.r == 0.0) continue;
      const double fpair = surface_fpair(i, j, g.gap, g.r, true, true);
      for (int d = 0; d < 3; d++) fext[i][d] += sign * fpair * g.del[d];
    }
  }
}

// One pass over the near pairs: pair lubrication (resistances, couplings of two free atoms, the
// drag of partners of known velocity; the adhesion of touching pairs cancelled in fheld, van der
// Waals left out of fstiff) and the pair contacts (epd_contacts.cpp).
void Integrator::add_pair_terms(double **x, bool midpoint)
{
  const double *radius = scene.radius;
  couplings.clear();
  contacts.clear();
  // The pairs of the Brownian forces, at the step's start (with Brownian motion only).
  const bool keep_lubricated = !midpoint && settings.temperature > 0.0;
  lubricated.clear();
  const PairLubrication &lub = laws->lubrication;
  const bool terminal = settings.adapt;    // fheld serves the step control only
  // Without lubrication and surface forces a pair adds only its contact: add_pair_contacts().
  const bool any_pair_term = laws->lubrication_on || laws->vdw_on || laws->dlayer_on;
  if (!any_pair_term) add_pair_contacts(x);
  for (size_t k = 0; k < (any_pair_term ? near.size() : 0); k++) {
    const NearPair &p = near[k];
    const int i = p.i, j = p.j;
    const PairGeometry g = pair_geometry(x[i], x[j], radius[i], radius[j]);
    if (g.r == 0.0) continue;
    const double *del = g.del, *n = g.n, r = g.r, gap = g.gap;
    // The adhesion that holds a touching pair (the net surface force: van der Waals + double
    // layer) is internal to it: cancelled while the contact holds. The van der Waals force is
    // taken at the midpoint and its capture resolved by the gap bound, so it is left out of the
    // stiffness estimate; the double layer (an opening pair has no gap bound) stays in it.
    const double fvdw = surface_fpair(i, j, gap, r, true, false);
    const double fnet = fvdw + surface_fpair(i, j, gap, r, false, true);
    add_pair_contact(p, x, r, fnet);
    for (int d = 0; d < 3; d++) fstiff[i][d] -= fvdw * del[d];
    if (terminal) {
      const double fsurf = p.touching ? fnet : 0.0;
      for (int d = 0; d < 3; d++) fheld[i][d] -= fsurf * del[d];
    }
    if (p.touching) continue;
    if (!laws->lubrication_on || !laws->at(scene.type[i], scene.type[j]).lubricated) continue;
    if (!lub.acts(radius[i], radius[j], gap)) continue;
    const double beta = lub.resistance(radius[i], radius[j], gap);
    if (keep_lubricated) lubricated.push_back({i, j, beta, {n[0], n[1], n[2]}});
    double *a = &resistance[6 * (size_t) i];
    a[0] += beta * n[0] * n[0];
    a[1] += beta * n[1] * n[1];
    a[2] += beta * n[2] * n[2];
    a[3] += beta * n[0] * n[1];
    a[4] += beta * n[0] * n[2];
    a[5] += beta * n[1] * n[2];
    if (lone[i] == 2) continue;    // a group's internal pairs: its own sub-steps
    if (is_free(status[j])) {
      couplings.push_back({i, j, beta, {n[0], n[1], n[2]}});
    } else {
      // A neighbour of known velocity (deposited, or outside the group) drags along.
      const double *vj = scene.v[j];
      const double vn = n[0] * vj[0] + n[1] * vj[1] + n[2] * vj[2];
      for (int d = 0; d < 3; d++) {
        fext[i][d] += beta * vn * n[d];
        if (terminal) fheld[i][d] += beta * vn * n[d];
        fstiff[i][d] += beta * vn * n[d];
      }
    }
  }
  ncoupled_global = (double) couplings.size();
  host->sum(&ncoupled_global, 1);
  ncoupled_global = std::floor(ncoupled_global / 2);    // both sides hold each pair
}

}    // namespace epd
