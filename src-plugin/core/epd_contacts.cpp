// Contacts of epd::Integrator: which partners hold a contact, the contact constraints of a step
// (pairs and electrodes) and the van der Waals captures that a contact catches within a step.

#include "epd_integrate.h"

#include <algorithm>
#include <cmath>

namespace epd {

/* ----------------------------------------------------------------------------------------------
   Whether free atom i can hold a contact with atom j: with deposit freeze a free atom meeting
   a deposited (frozen) one deposits instead; with deposit contact every partner holds, an
   asleep one as a fixed partner.
------------------------------------------------------------------------------------------------- */

bool Integrator::contact_partner(int /*i*/, int j) const
{
  if (is_prescribed(status[j]) || is_asleep(status[j])) return true;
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
   Contacts of the step: pairs (free-free, held by both atoms, the copy of the higher ID being
   the mirror; free with an atom of known velocity) and, with deposit contact, the electrode
   planes. A contact touching at the start of the step (gap <= 1.5 hmin) starts active; the others
   within reach are candidates that become active if the step would close them below hmin. An
   active contact ends the step at the gap hmin (an overlap is kept, not pushed out) along the line
   of centres predicted for the end of the step, e: e . (r0 + dx_i - dx_j) = Ri + Rj + hmin. Then
   |r0 + d| >= e . (r0 + d): a held pair never overlaps, and its gap errs by |d - d_predicted|^2 /
(2r) only.
------------------------------------------------------------------------------------------------- */

/* ----------------------------------------------------------------------------------------------
   The lines of centres x_i - x_j of a pair contact at the step's start (del0) and at the assembly
   positions x (del; x = the start, or the midpoint x0 + half), as the copy of the pair's first
   atom (by owner position) computes them, negated on the other. The two copies of a contact are
   then the same bits, which the solve needs (their multipliers must stay equal), also for a pair
   across a periodic boundary, whose ghost image is its owner's position plus the box length,
   rounded: x_i - (x_j + L) and x_j - (x_i - L) differ in the last bit. True when the lines are
   those of the partner's copy (then they differ from x_i - x_j in the last bits).
------------------------------------------------------------------------------------------------- */

bool Integrator::contact_lines(int i, int j, double **x, double del0[3], double del[3])
{
  double **x0 = scene.x;
  double **own = xowner.rows();
  bool image = false;
  double shift[3] = {0.0, 0.0, 0.0};    // x0_j = owner position of j + shift (rounded)
  for (int d = 0; d < 3; d++) {
    del0[d] = x0[i][d] - x0[j][d];
    del[d] = x[i][d] - x[j][d];
    if (scene.period[d] > 0.0 && x0[j][d] != own[j][d]) {
      shift[d] = std::round((x0[j][d] - own[j][d]) / scene.period[d]) * scene.period[d];
      image = image || shift[d] != 0.0;
    }
  }
  if (!image || std::lexicographical_compare(x0[i], x0[i] + 3, own[j], own[j] + 3)) return false;
  // j comes first: its owner sees it at own_j and i at its image x0_i - shift, both moved by
  // their half steps at the midpoint.
  const bool midpoint = x != x0;
  for (int d = 0; d < 3; d++) {
    const double image_i = x0[i][d] - shift[d];
    del0[d] = -(own[j][d] - image_i);
    del[d] = midpoint ? -((own[j][d] + half[j][d]) - (image_i + half[i][d])) : del0[d];
  }
  return true;
}

// The contact of near pair p at the assembly positions x (r: its centre distance there, fnet the
// net surface force fpair there), if its partner can hold one; a pair of two free atoms on both
// atoms (the copy of the higher ID is the mirror).
void Integrator::add_pair_contact(const NearPair &p, double **x, double r, double fnet)
{
  const double *radius = scene.radius;
  const double hmin = settings.deposit_gap;
  // With deposit freeze, a free atom deposits where it meets a deposited atom or an electrode;
  // an atom held in a cluster meets them as contacts (if_held), so that the cluster stops there.
  const bool freeze = settings.freeze;
  // Brownian particles reflect off contacts that do not adhere (see epd::Contact).
  const bool brownian = settings.temperature > 0.0;
  const int i = p.i, j = p.j;
  if (lone[i] == 2) return;    // a group's contacts: its own sub-steps
  const bool deposit = freeze && is_frozen(status[j]) && is_deposited(status[j]);
  if (!contact_partner(i, j) && !deposit) return;
  const bool pair = is_free(status[j]);
  if (pair && scene.tag[i] == scene.tag[j]) return;    // an atom and its periodic image
  // Line of centres now (r0), at the assembly positions (r: start or midpoint) and as
  // predicted for the end of the step (2 r - r0).
  double del0[3], del[3], end[3];
  if (contact_lines(i, j, x, del0, del)) {    // the partner's bits: its r and net force too
    r = std::sqrt(del[0] * del[0] + del[1] * del[1] + del[2] * del[2]);
    fnet = r > 0.0 ? surface_fpair(i, j, surface_gap(r, radius[i], radius[j]), r, true, true) : 0.0;
  }
  for (int d = 0; d < 3; d++) end[d] = 2.0 * del[d] - del0[d];
  const double rend = sqrt(end[0] * end[0] + end[1] * end[1] + end[2] * end[2]);
  if (r == 0.0 || rend == 0.0) return;
  Contact c;
  c.i = i;
  c.j = j;
  c.kind = pair ? ContactKind::Pair : ContactKind::Fixed;
  c.mirror = pair && scene.tag[i] > scene.tag[j];
  for (int d = 0; d < 3; d++) {
    c.n[d] = end[d] / rend;
    c.na[d] = del[d] / r;
  }
  // A pair that starts closer than hmin (overlapping) is kept from closing, not pushed apart.
  const double gap0 = surface_gap(sqrt(del0[0] * del0[0] + del0[1] * del0[1] + del0[2] * del0[2]),
                                  radius[i], radius[j]);
  const double hold = radius[i] + radius[j] + std::min(gap0, hmin);
  c.closing = hold - (c.n[0] * del0[0] + c.n[1] * del0[1] + c.n[2] * del0[2]);
  if (!pair) {
    c.partner_vn = c.n[0] * scene.v[j][0] + c.n[1] * scene.v[j][1] + c.n[2] * scene.v[j][2];
    for (int d = 0; d < 3; d++) c.partner_v[d] = scene.v[j][d];
  }
  // (both copies of a pair decide it on the same bits)
  c.touching = pair ? gap0 <= 1.5 * hmin && contact_holds(i, j, gap0) : p.touching;
  c.if_held = deposit;
  if (!c.touching && !deposit && !brownian && settings.catch_captures && gap0 > hmin) {
    const double speed = attraction_speed(i, j, gap0);
    if (speed > 0.0) c.closing_time = (gap0 - hmin) / speed;
  } else if (c.touching && !brownian && gap0 > hmin) {
    // (the same on both copies: speeds of both atoms)
    const double driven =
        std::max(field_speed(radius[i], field->params), field_speed(radius[j], field->params));
    const double *vi = scene.v[i], *vj = scene.v[j];
    const double speed = std::max({driven, std::sqrt(vi[0] * vi[0] + vi[1] * vi[1] + vi[2] * vi[2]),
                                   std::sqrt(vj[0] * vj[0] + vj[1] * vj[1] + vj[2] * vj[2])});
    c.settle = gap0 - hmin;
    c.closing_time = speed > 0.0 ? c.settle / speed : HUGE_VAL;
  }
  // the net attraction (negative: a double-layer repulsion that the contact must overcome)
  c.adhesion = -fnet * r;
  c.restitution = (brownian && !(c.adhesion > 0.0) && !c.if_held) ? 1.0 : 0.0;
  contacts.push_back(c);
}

// The pair contacts alone, at the assembly positions x (no lubrication and no surface force: the
// other pair terms of add_pair_terms() are absent).
void Integrator::add_pair_contacts(double **x)
{
  for (const NearPair &p : near) {
    const int i = p.i, j = p.j;
    const double del[3] = {x[i][0] - x[j][0], x[i][1] - x[j][1], x[i][2] - x[j][2]};
    const double r = std::sqrt(del[0] * del[0] + del[1] * del[1] + del[2] * del[2]);
    if (r > 0.0) add_pair_contact(p, x, r, 0.0);
  }
}

// The electrode contacts of the step (deposit contact), after those of the pairs.
void Integrator::add_wall_contacts()
{
  double **x0 = scene.x;
  const double *radius = scene.radius;
  const double hmin = settings.deposit_gap;
  const bool freeze = settings.freeze;
  const bool brownian = settings.temperature > 0.0;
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
      c.lifted = c.touching && !gap_held(gap0, hmin);
      c.if_held = freeze;
      c.restitution = (brownian && !freeze) ? 1.0 : 0.0;
      contacts.push_back(c);
    }
  }
}

// The closing speed of the pair (i, j) at `gap` under its attraction alone, against the lubrication
// and the Stokes drag of the pair; 0 where it does not attract (the attraction grows like 1/h^2,
// the lubrication like 1/h: such an approach accelerates).
double Integrator::attraction_speed(int i, int j, double gap) const
{
  if (!laws->vdw_on || !contact_partner(i, j)) return 0.0;
  const TypePairLaws &law = laws->at(scene.type[i], scene.type[j]);
  if (!law.attracts) return 0.0;
  const double ri = scene.radius[i], rj = scene.radius[j];
  if (!law.vdw.acts(ri, rj, gap)) return 0.0;
  const double mu = field->params.viscosity;
  const double gi = stokes_resistance(mu, ri), gj = stokes_resistance(mu, rj);
  double resist = gi * gj / (gi + gj);
  if (laws->lubrication_on && law.lubricated && laws->lubrication.acts(ri, rj, gap))
    resist += laws->lubrication.resistance(ri, rj, gap);
  double pull = law.vdw.attraction(ri, rj, gap);    // net of the double layer
  if (laws->dlayer_on && law.repels && law.dlayer.acts(ri, rj, gap))
    pull += law.dlayer.attraction(ri, rj, gap);
  return std::max(0.0, pull / resist);
}

// Whether the pair (i, j), closing at `closing`, is captured by the van der Waals attraction:
// two atoms that can hold a contact, whose closing speed under their attraction alone is at least
// half of the closing speed. Returns that speed, 0 if not a capture.
double Integrator::capture_speed(int i, int j, double gap, double closing) const
{
  if (!settings.catch_captures || !(closing > 0.0) || gap <= settings.deposit_gap) return 0.0;
  const double speed = attraction_speed(i, j, gap);
  return speed >= 0.5 * closing ? speed : 0.0;
}

}    // namespace epd
