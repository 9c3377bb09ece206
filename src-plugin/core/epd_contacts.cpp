// Contacts of epd::Integrator: which partners hold a contact, the contact constraints of a step
// (pairs and electrodes) and the van der Waals captures that a contact catches within a step.

#include "epd_integrate.h"

#include <algorithm>
#include <cmath>

namespace epd {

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
  const double r = scene.radius[i] + scene.radius[j] + gap;
  return surface_fpair(i, j, gap, r, true, true) < 0.0;    // a net attraction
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
  double **x0 = scene.x;
  const double *radius = scene.radius;
  const double hmin = settings.deposit_gap;
  // With deposit freeze, a free atom deposits where it meets a deposited atom or an electrode;
  // an atom held in a cluster meets them as contacts (if_held), so that the cluster stops there.
  const bool freeze = settings.freeze;
  // Brownian particles reflect off contacts that do not adhere (see epd::Contact).
  const bool brownian = settings.temperature > 0.0;
  for (const NearPair &p : near) {
    const int i = p.i, j = p.j;
    if (lone[i] == 2) continue;    // a group's contacts: its own sub-steps
    const bool deposit = freeze && is_frozen(status[j]) && is_deposited(status[j]);
    if (!contact_partner(i, j) && !deposit) continue;
    const bool pair = is_free(status[j]);
    if (pair && scene.tag[i] >= scene.tag[j]) continue;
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
    if (!pair)
      c.partner_vn = c.n[0] * scene.v[j][0] + c.n[1] * scene.v[j][1] + c.n[2] * scene.v[j][2];
    c.touching = p.touching;
    c.if_held = deposit;
    const double gap = surface_gap(r, radius[i], radius[j]);
    // the net attraction (negative: a double-layer repulsion that the contact must overcome)
    c.adhesion = -surface_fpair(i, j, gap, r, true, true) * r;
    c.restitution = (brownian && !(c.adhesion > 0.0) && !c.if_held) ? 1.0 : 0.0;
    contacts.push_back(c);
  }
  for (int i = 0; i < scene.nlocal; i++) {
    if (!is_free(status[i]) || lone[i] == 2) continue;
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
  const TypePairLaws &law = laws->at(scene.type[i], scene.type[j]);
  if (!law.attracts) return false;
  const double ri = scene.radius[i], rj = scene.radius[j];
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
