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
  rows_.resize(n);
  for (int i = 0; i < n; i++) rows_[i] = &data_[3 * (size_t) i];
}

void Integrator::bind(const SceneView &scene, const AtomRecords &records,
                      const ElectrodeField &electrodes, const Interactions &interactions,
                      Host &comm)
{
  s = scene;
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
  const int nall = s.nlocal + s.nghost;
  if (status.size() < (size_t) nall) status.resize(nall);
  resistance.resize(6 * (size_t) s.nlocal);
  for (Vec3Array *vec : {&fext, &fheld, &fstiff, &vterm, &vbound, &fcapture, &vnew, &vpred, &disp,
                         &half, &xmid, &fbrown})
    vec->resize(nall);
}

double Integrator::memory_usage() const
{
  double bytes = (double) status.capacity() + resistance.capacity() * sizeof(double);
  for (const Vec3Array *vec : {&fext, &fheld, &fstiff, &vterm, &vbound, &fcapture, &vnew, &vpred,
                               &disp, &half, &xmid, &fbrown})
    bytes += (double) vec->bytes();
  bytes += (double) steps.capacity() * sizeof(ExponentialStep);
  bytes += (double) (couplings.capacity() + lubricated.capacity()) * sizeof(Coupling);
  bytes += (double) contacts.capacity() * sizeof(Contact);
  bytes += (double) near.capacity() * sizeof(NearPair);
  return bytes;
}

/* ----------------------------------------------------------------------------------------------
   Whether free atom i can hold a contact with atom j: with deposit freeze a free atom meeting
   a deposited (frozen) one deposits instead; with deposit contact every partner holds.
------------------------------------------------------------------------------------------------- */

bool Integrator::contact_partner(int /*i*/, int j) const
{
  if (is_prescribed(status[j])) return true;
  if (!is_free(status[j])) return false;
  return !settings.freeze || !is_deposited(status[j]);
}

// Whether a touching pair (i, j) is held by its contact: a partner that can hold it, and with
// Brownian motion only one that adheres (a net surface attraction; a contact that does not adhere
// holds nothing against the noise: it stays a candidate, reflecting, and the pair keeps its
// lubrication).
bool Integrator::contact_holds(int i, int j, double gap) const
{
  if (!contact_partner(i, j)) return false;
  if (!(settings.temperature > 0.0)) return true;
  const double r = s.radius[i] + s.radius[j] + gap;
  return surface_fpair(i, j, gap, r, true, true) < 0.0;    // a net attraction
}

double Integrator::surface_fpair(int i, int j, double gap, double r, bool with_vdw,
                                 bool with_dl) const
{
  const TypePairLaws &law = laws->at(s.type[i], s.type[j]);
  const double ri = s.radius[i], rj = s.radius[j];
  double fpair = 0.0;
  if (with_vdw && laws->vdw_on && law.attracts && law.vdw.acts(ri, rj, gap))
    fpair += law.vdw.force_over_r(ri, rj, gap, r);
  if (with_dl && laws->dlayer_on && law.repels && law.dlayer.acts(ri, rj, gap))
    fpair += law.dlayer.force_over_r(ri, rj, gap, r);
  return fpair;
}

void Integrator::set_states()
{
  for (int i = 0; i < s.nlocal; i++) {
    unsigned char state = (s.mask[i] & s.groupbit) ? 0 : STATE_PRESCRIBED;
    if (state == 0 && rec.deposit_time[i] >= 0.0 && settings.freeze) state = STATE_FROZEN;
    if (rec.deposit_time[i] >= 0.0) state |= STATE_DEPOSITED;
    status[i] = state;
  }
  host->forward_flags(status.data());
}

// Pairs (free i, any j) within reach of an interaction or a contact at the start of the step,
// with a margin of the neighbour skin for the midpoint pass.
void Integrator::find_near_pairs()
{
  near.clear();
  near_first.assign(s.nlocal, 0);
  near_count.assign(s.nlocal, 0);
  const NeighborView &list = s.neighbors;
  if (!list.ilist) return;
  double **x = s.x;
  const double *radius = s.radius;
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
      const double reach = gap - s.skin;
      const double ri = radius[i], rj = radius[j];
      const TypePairLaws &law = laws->at(s.type[i], s.type[j]);
      bool within = reach <= settings.range_factor * std::max(ri, rj);
      if (laws->lubrication_on && law.lubricated)
        within = within || laws->lubrication.acts(ri, rj, reach);
      if (laws->vdw_on && law.attracts) within = within || law.vdw.acts(ri, rj, reach);
      if (laws->dlayer_on && law.repels) within = within || law.dlayer.acts(ri, rj, reach);
      if (!within) continue;
      near.push_back({i, j, gap <= 1.5 * settings.deposit_gap && contact_holds(i, j, gap)});
    }
    near_count[i] = (int) near.size() - near_first[i];
  }
}

// Atoms whose only neighbours within reach are deposited (frozen) atoms: nothing they do
// changes the motion of another free atom over a step, so their approach to the deposit or the
// electrode is integrated alone with sub-steps (epd_lone_approach.h), not by the global step.
void Integrator::find_lone()
{
  lone.assign(s.nlocal, 0);
  if (!settings.substep || !settings.adapt || !settings.freeze) return;
  for (int i = 0; i < s.nlocal; i++) {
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
  held.assign(s.nlocal, 0);
  on_deposit.assign(s.nlocal, 0);
  for (const NearPair &p : near) {
    if (!p.touching) continue;
    held[p.i] = 1;
    if (is_deposited(status[p.j])) on_deposit[p.i] = 1;
  }
  if (settings.freeze || settings.temperature > 0.0) return;    // walls do not adhere
  for (int i = 0; i < s.nlocal; i++) {
    if (!is_free(status[i])) continue;
    for (const Electrode &w : field->walls)
      if (electrode_gap(w, s.x[i], s.radius[i]) <= 1.5 * settings.deposit_gap)
        held[i] = on_deposit[i] = 1;
  }
}

void Integrator::assemble_start()
{
  grow_scratch();
  set_states();
  find_near_pairs();
  find_held();
  find_lone();
  assemble(s.x, false);
}

/* ----------------------------------------------------------------------------------------------
   The linear system of a step, at positions x (the start of the step, or its midpoint):
   self-resistances, explicit forces (plus lubrication with atoms of known velocity), the
   lubricated pairs of two free atoms, the contacts, and terminal velocities for the step
   control. The lubrication of a touching pair is replaced by its contact constraint.
------------------------------------------------------------------------------------------------- */

void Integrator::assemble(double **x, bool midpoint)
{
  const int nlocal = s.nlocal;
  free_flag.assign(nlocal, 0);
  add_self_resistances(x);
  if (midpoint && (laws->vdw_on || laws->dlayer_on)) add_midpoint_surface_forces(x);
  for (int i = 0; i < nlocal; i++)
    for (int d = 0; d < 3; d++) fheld[i][d] = fstiff[i][d] = fext[i][d];
  add_pair_resistances(x, midpoint);
  add_contacts(x);

  steps.resize(nlocal);
  for (int i = 0; i < nlocal; i++) {
    if (!is_free(status[i])) {
      const double scale = is_frozen(status[i]) ? 0.0 : 1.0;
      for (int d = 0; d < 3; d++) vterm[i][d] = scale * s.v[i][d];
      continue;
    }
    const double *a = &resistance[6 * (size_t) i];
    const double a3[3][3] = {{a[0], a[3], a[4]}, {a[3], a[1], a[5]}, {a[4], a[5], a[2]}};
    const double mass =
        settings.inertia ? s.rmass[i] + added_mass(s.radius[i], field->params.fluid_density) : 0.0;
    steps[i] = ExponentialStep(a3, mass);
    steps[i].terminal(fheld[i], vterm[i]);
  }
}

// Stokes drag and electrode lubrication of each free atom; its explicit force.
void Integrator::add_self_resistances(double **x)
{
  for (int i = 0; i < s.nlocal; i++) {
    double *a = &resistance[6 * (size_t) i];
    for (int k = 0; k < 6; k++) a[k] = 0.0;
    for (int d = 0; d < 3; d++) fext[i][d] = 0.0;
    if (!is_free(status[i])) continue;
    free_flag[i] = lone[i] ? 0 : 1;
    const double gamma = stokes_resistance(field->params.viscosity, s.radius[i]);
    for (int d = 0; d < 3; d++) {
      a[d] = gamma;
      fext[i][d] = s.f[i][d];
    }
    for (const Electrode &w : field->walls) {
      const double gap = electrode_gap(w, x[i], s.radius[i]);
      if (field->wall_lubrication_on && field->wall.acts(s.radius[i], gap))
        a[w.dim] += field->wall.resistance(s.radius[i], gap);
    }
  }
}

// At the midpoint, the van der Waals attraction (explicit, steep near contact) and the double
// layer are taken at the midpoint too, which makes a capture second order like the lubrication:
// the force array holds them at the start, replaced here by their midpoint values.
void Integrator::add_midpoint_surface_forces(double **x)
{
  double **x0 = s.x;
  for (const NearPair &p : near) {
    const int i = p.i, j = p.j;
    for (int k = 0; k < 2; k++) {
      double **pos = (k == 0) ? x : x0;
      const double sign = (k == 0) ? 1.0 : -1.0;
      const PairGeometry g = pair_geometry(pos[i], pos[j], s.radius[i], s.radius[j]);
      if (g.r == 0.0) continue;
      const double fpair = surface_fpair(i, j, g.gap, g.r, true, true);
      for (int d = 0; d < 3; d++) fext[i][d] += sign * fpair * g.del[d];
    }
  }
}

// Pair lubrication: resistances, couplings of two free atoms, the drag of partners of known
// velocity; the adhesion of touching pairs cancelled in fheld, van der Waals left out of fstiff.
void Integrator::add_pair_resistances(double **x, bool midpoint)
{
  const double *radius = s.radius;
  couplings.clear();
  // The pairs of the Brownian forces, at the step's start (with Brownian motion only).
  const bool keep_lubricated = !midpoint && settings.temperature > 0.0;
  lubricated.clear();
  const PairLubrication &lub = laws->lubrication;
  for (const NearPair &p : near) {
    const int i = p.i, j = p.j;
    const PairGeometry g = pair_geometry(x[i], x[j], radius[i], radius[j]);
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
    if (!laws->lubrication_on || !laws->at(s.type[i], s.type[j]).lubricated) continue;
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
    if (is_free(status[j])) {
      couplings.push_back({i, j, beta, {n[0], n[1], n[2]}});
    } else {
      // A neighbour of known velocity (deposited, or outside the group) drags along.
      const double *vj = s.v[j];
      const double vn = n[0] * vj[0] + n[1] * vj[1] + n[2] * vj[2];
      for (int d = 0; d < 3; d++) {
        fext[i][d] += beta * vn * n[d];
        fheld[i][d] += beta * vn * n[d];
        fstiff[i][d] += beta * vn * n[d];
      }
    }
  }
  ncoupled_global = (double) couplings.size();
  host->sum(&ncoupled_global, 1);
  ncoupled_global = std::floor(ncoupled_global / 2);    // both sides hold each pair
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

void Integrator::add_contacts(double **x)
{
  contacts.clear();
  double **x0 = s.x;
  const double *radius = s.radius;
  const double hmin = settings.deposit_gap;
  // With deposit freeze, a free atom deposits where it meets a deposited atom or an electrode;
  // an atom held in a cluster meets them as contacts (if_held), so that the cluster stops there.
  const bool freeze = settings.freeze;
  // Brownian particles reflect off contacts that do not adhere (see epd::Contact).
  const bool brownian = settings.temperature > 0.0;
  for (const NearPair &p : near) {
    const int i = p.i, j = p.j;
    const bool deposit = freeze && is_frozen(status[j]) && is_deposited(status[j]);
    if (!contact_partner(i, j) && !deposit) continue;
    const bool pair = is_free(status[j]);
    if (pair && s.tag[i] >= s.tag[j]) continue;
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
    Contact c;
    c.i = i;
    c.j = j;
    c.kind = pair ? ContactKind::Pair : ContactKind::Fixed;
    for (int d = 0; d < 3; d++) {
      c.n[d] = end[d] / rend;
      c.na[d] = del[d] / r;
    }
    // A pair that starts closer than hmin (overlapping) is kept from closing, not pushed apart.
    const double gap0 = surface_gap(sqrt(del0[0] * del0[0] + del0[1] * del0[1] + del0[2] * del0[2]),
                                    radius[i], radius[j]);
    const double hold = radius[i] + radius[j] + std::min(gap0, hmin);
    c.closing = hold - (c.n[0] * del0[0] + c.n[1] * del0[1] + c.n[2] * del0[2]);
    if (!pair) c.partner_vn = c.n[0] * s.v[j][0] + c.n[1] * s.v[j][1] + c.n[2] * s.v[j][2];
    c.touching = p.touching;
    c.if_held = deposit;
    const double gap = surface_gap(r, radius[i], radius[j]);
    // the net attraction (negative: a double-layer repulsion that the contact must overcome)
    c.adhesion = -surface_fpair(i, j, gap, r, true, true) * r;
    c.restitution = (brownian && !(c.adhesion > 0.0) && !c.if_held) ? 1.0 : 0.0;
    contacts.push_back(c);
  }
  for (int i = 0; i < s.nlocal; i++) {
    if (!is_free(status[i])) continue;
    for (const Electrode &w : field->walls) {
      // An electrode is a candidate of every atom that a step can bring to it: no displacement
      // exceeds max_move (a longer one is shortened along itself).
      const double gap0 = electrode_gap(w, x0[i], radius[i]);
      if (gap0 > hmin + settings.max_move) continue;
      Contact c;
      c.i = i;
      c.kind = ContactKind::Wall;
      c.n[w.dim] = c.na[w.dim] = w.side;
      c.closing = std::min(gap0, hmin) - gap0;
      c.touching = !freeze && !brownian && gap0 <= 1.5 * hmin;
      c.if_held = freeze;
      c.restitution = (brownian && !freeze) ? 1.0 : 0.0;
      contacts.push_back(c);
    }
  }
}

// Whether the pair (i, j), closing at `closing`, is captured by the van der Waals attraction:
// two atoms that can hold a contact, whose closing speed under their attraction alone (against
// the lubrication and the Stokes drag of the pair) is at least half of the closing speed.
// Such an approach accelerates (the attraction grows like 1/h^2, the lubrication like 1/h).
bool Integrator::capturing(int i, int j, double gap, double closing) const
{
  if (!settings.catch_captures || !(closing > 0.0) || !laws->vdw_on ||
      gap <= settings.deposit_gap || !contact_partner(i, j))
    return false;
  const TypePairLaws &law = laws->at(s.type[i], s.type[j]);
  if (!law.attracts) return false;
  const double ri = s.radius[i], rj = s.radius[j];
  if (!law.vdw.acts(ri, rj, gap)) return false;
  const double mu = field->params.viscosity;
  const double gi = stokes_resistance(mu, ri), gj = stokes_resistance(mu, rj);
  double resist = gi * gj / (gi + gj);
  if (laws->lubrication_on && law.lubricated && laws->lubrication.acts(ri, rj, gap))
    resist += laws->lubrication.resistance(ri, rj, gap);
  double pull = law.vdw.attraction(ri, rj, gap);    // net of the double layer
  if (laws->dlayer_on && law.repels && law.dlayer.acts(ri, rj, gap))
    pull += law.dlayer.attraction(ri, rj, gap);
  return pull / resist >= 0.5 * closing;
}

}    // namespace epd
