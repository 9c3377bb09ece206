/* The per-step loops of the EPD force styles, shared by every host (LAMMPS, LIGGGHTS): the pair
   loop over a half neighbour list with the gap cut-off of Eq 20, and the per-atom terms of
   fix epd/field (Eq 5, 6/7, 13, 19, added mass).

   Both hosts store atoms as double** x, v, f and double* radius, rmass, and neighbour lists as
   inum/ilist/numneigh/firstneigh with special-bond bits above a host-specific mask; the adapters
   pass those arrays in and do the host's own parts (argument parsing, errors, energy and virial
   tallies, communication). No host header is included here. */

#ifndef EPD_HOST_LOOPS_H
#define EPD_HOST_LOOPS_H

#include "epd_checks.h"
#include "epd_physics.h"

#include <algorithm>
#include <cmath>
#include <cstring>
#include <vector>

namespace epd {

// Centre distance and surface gap of a pair, and whether it is inside the cut-off of its gap
// (factor * max(Ri, Rj)). Coincident centres have no line of centres: such a pair exerts no force.
inline bool pair_in_range(double ri, double rj, double rsq, double cutoff_factor, double &r,
                          double &gap)
{
  const double reach = ri + rj + pair_cutoff_gap(ri, rj, cutoff_factor);
  if (rsq > reach * reach || rsq == 0.0) return false;
  r = std::sqrt(rsq);
  gap = surface_gap(r, ri, rj);
  return true;
}

// A host's half neighbour list and the atom arrays the pair loop reads and writes.
struct HalfListView {
  int inum;
  const int *ilist;
  const int *numneigh;
  int *const *firstneigh;
  int neighmask;    // the host's NEIGHMASK (special-bond bits above it)
};

// The force of one pair on one of its atoms, for sums in the order of the partners.
struct PartnerForce {
  int atom;
  const double *partner_x;    // the partner's position, the key of the order
  double f[3];
};

struct PairAtomsView {
  double *const *x;
  double *const *f;
  const double *radius;
  int nlocal;
  bool newton_pair;
  // With partner_order (and newton off), each atom's force is summed in the order of its
  // partners' positions, not of the neighbour list, which depends on the decomposition: the
  // same bits on any number of ranks. `scratch` holds the pair forces meanwhile.
  bool partner_order = false;
  std::vector<PartnerForce> *scratch = nullptr;
};

// Adds the pair forces of `forces` to f, per atom in the order of its partners' positions (x,
// then y, then z).
inline void add_in_partner_order(std::vector<PartnerForce> &forces, double *const *f)
{
  std::sort(forces.begin(), forces.end(), [](const PartnerForce &a, const PartnerForce &b) {
    if (a.atom != b.atom) return a.atom < b.atom;
    return std::lexicographical_compare(a.partner_x, a.partner_x + 3, b.partner_x, b.partner_x + 3);
  });
  for (size_t k = 0; k < forces.size();) {
    const int atom = forces[k].atom;
    double sum[3] = {0.0, 0.0, 0.0};
    for (; k < forces.size() && forces[k].atom == atom; k++)
      for (int d = 0; d < 3; d++) sum[d] += forces[k].f[d];
    for (int d = 0; d < 3; d++) f[atom][d] += sum[d];
  }
}

// The pair loop of the EPD pair styles: for each pair of the half list within the cut-off of its
// gap, fpair = pair_force(i, j, del, rsq, r, gap, evdwl) with del = x_i - x_j (evdwl to be set
// when energies are wanted); adds fpair*del to atom i and its opposite to j (newton rules) and,
// with `tally`, calls tally_pair(i, j, evdwl, fpair, del). The force on i is summed over its
// neighbours first and added to f[i] once.
template <class PairForce, class TallyPair>
inline void compute_gap_pairs(const HalfListView &list, const PairAtomsView &atoms,
                              double cutoff_factor, bool tally, PairForce pair_force,
                              TallyPair tally_pair)
{
  double *const *x = atoms.x;
  double *const *f = atoms.f;
  const double *radius = atoms.radius;
  const bool partner_order = atoms.partner_order && atoms.scratch;
  if (partner_order) atoms.scratch->clear();
  for (int ii = 0; ii < list.inum; ii++) {
    const int i = list.ilist[ii];
    const double xi[3] = {x[i][0], x[i][1], x[i][2]};
    const double ri = radius[i];
    const int *jlist = list.firstneigh[i];
    const int jnum = list.numneigh[i];
    double fi[3] = {0.0, 0.0, 0.0};
    for (int jj = 0; jj < jnum; jj++) {
      const int j = jlist[jj] & list.neighmask;
      const double del[3] = {xi[0] - x[j][0], xi[1] - x[j][1], xi[2] - x[j][2]};
      const double rsq = del[0] * del[0] + del[1] * del[1] + del[2] * del[2];
      double r, gap;
      if (!pair_in_range(ri, radius[j], rsq, cutoff_factor, r, gap)) continue;
      double evdwl = 0.0;
      const double fpair = pair_force(i, j, del, rsq, r, gap, evdwl);
      if (tally) tally_pair(i, j, evdwl, fpair, del);
      const bool to_j = atoms.newton_pair || j < atoms.nlocal;
      if (partner_order) {
        atoms.scratch->push_back({i, x[j], {del[0] * fpair, del[1] * fpair, del[2] * fpair}});
        if (to_j)
          atoms.scratch->push_back(
              {j, x[i], {-(del[0] * fpair), -(del[1] * fpair), -(del[2] * fpair)}});
        continue;
      }
      for (int d = 0; d < 3; d++) fi[d] += del[d] * fpair;
      if (to_j)
        for (int d = 0; d < 3; d++) f[j][d] -= del[d] * fpair;
    }
    if (!partner_order)
      for (int d = 0; d < 3; d++) f[i][d] += fi[d];
  }
  if (partner_order) add_in_partner_order(*atoms.scratch, f);
}

// The energy of a conservative surface force (PairVanDerWaals, PairDoubleLayer), shifted to zero
// at the cut-off when `shift` (pair_modify shift yes).
template <class Law>
inline double shifted_surface_energy(const Law &law, double ri, double rj, double gap,
                                     double cutoff_factor, bool shift)
{
  double e = law.energy(ri, rj, gap);
  if (shift) e -= law.energy(ri, rj, pair_cutoff_gap(ri, rj, cutoff_factor));
  return e;
}

// The pair force of a conservative surface force for compute_gap_pairs; law_of(i, j) returns the
// evaluator of the pair of atoms i, j.
template <class LawOf> struct SurfaceForcePair {
  LawOf law_of;
  const double *radius;
  double cutoff_factor;
  bool energy, shift;

  double operator()(int i, int j, const double *, double, double r, double gap, double &evdwl) const
  {
    const auto law = law_of(i, j);
    if (energy)
      evdwl = shifted_surface_energy(law, radius[i], radius[j], gap, cutoff_factor, shift);
    return law.force_over_r(radius[i], radius[j], gap, r);
  }
};

template <class LawOf>
inline SurfaceForcePair<LawOf> surface_force_pair(LawOf law_of, const double *radius,
                                                  double cutoff_factor, bool energy, bool shift)
{
  return {law_of, radius, cutoff_factor, energy, shift};
}

// The lubrication force of a pair (Eq 17) for compute_gap_pairs: velocities of both atoms.
struct LubricationPair {
  PairLubrication lub;
  double *const *v;
  const double *radius;

  double operator()(int i, int j, const double *del, double rsq, double, double gap, double &) const
  {
    const double dv[3] = {v[i][0] - v[j][0], v[i][1] - v[j][1], v[i][2] - v[j][2]};
    return lub.force_over_r_vector(radius[i], radius[j], gap, del, dv, rsq);
  }
};

// ---------------------------------------------------------------------------------------------
// fix epd/field, per atom
// ---------------------------------------------------------------------------------------------

// The face names of the `wall` keyword; the index of `face` (0..5: xlo xhi ylo yhi zlo zhi) or -1.
inline int wall_face_index(const char *face)
{
  static const char *const faces[6] = {"xlo", "xhi", "ylo", "yhi", "zlo", "zhi"};
  for (int k = 0; k < 6; k++)
    if (std::strcmp(face, faces[k]) == 0) return k;
  return -1;
}

// The settings of fix epd/field that the per-atom terms need (references to the fix's own).
struct FieldTerms {
  const FieldParameters &params;
  const WallLubrication &wall_lub;
  const std::vector<Electrode> &walls;
  bool wall_lubrication_on;
  // With fix epd/integrate the resistances and the inertia are integrated there: only the field
  // and gravity forces are added (drag and wall forces of the current v are still reported).
  bool resistances_elsewhere;
};

// Global sums of fix epd/field: field, drag, gravity, wall forces (3 each), atoms near a wall.
constexpr int kFieldSums = 13;

// The outcome for one atom: a defect that stopped it, or the name of a term that is not finite
// (nullptr if all are).
struct FieldAtomResult {
  ParticleDefect defect = ParticleDefect::None;
  const char *non_finite = nullptr;
  bool bad_velocity() const { return non_finite && std::strcmp(non_finite, "velocity") == 0; }
};

// Adds the field terms to the force f of one atom (rescaled to the inertia m_p + m_a unless the
// resistances are integrated elsewhere) and its contributions to sums.
inline FieldAtomResult apply_field_terms(const FieldTerms &s, const double x[3], const double v[3],
                                         double f[3], double radius, double mass,
                                         double sums[kFieldSums])
{
  FieldAtomResult out;
  out.defect = particle_defect(radius, mass);
  if (out.defect != ParticleDefect::None) return out;
  const FieldForces ff = field_forces(s.params, radius, mass, v);
  double wall_force[3] = {0.0, 0.0, 0.0};
  bool near_wall = false;
  for (const Electrode &w : s.walls) {
    const double gap = wall_gap(x[w.dim], w.coord, w.side, radius);
    if (!s.wall_lubrication_on || !s.wall_lub.acts(radius, gap)) continue;
    near_wall = true;
    wall_force[w.dim] -= s.wall_lub.resistance(radius, gap) * v[w.dim];
  }
  for (int d = 0; d < 3; d++) {
    if (s.resistances_elsewhere)
      f[d] += ff.field[d] + ff.gravity[d];
    else
      f[d] = (f[d] + ff.field[d] + ff.drag[d] + ff.gravity[d] + wall_force[d]) * ff.inertia_ratio;
    sums[d] += ff.field[d];
    sums[3 + d] += ff.drag[d];
    sums[6 + d] += ff.gravity[d];
    sums[9 + d] += wall_force[d];
  }
  if (near_wall) sums[12] += 1.0;
  if (all_finite(v, 3) && all_finite(f, 3)) return out;
  out.non_finite = !all_finite(v, 3)            ? "velocity"
                   : !all_finite(ff.field, 3)   ? "field force"
                   : !all_finite(ff.drag, 3)    ? "Stokes drag"
                   : !all_finite(ff.gravity, 3) ? "gravity + buoyancy"
                   : !all_finite(wall_force, 3) ? "wall lubrication force"
                                                : "total force (pair styles and fixes)";
  return out;
}

}    // namespace epd

#endif
