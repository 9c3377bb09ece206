/* Common adapter of the EPD pair styles: forces across the surface gap h = r - Ri - Rj of
   finite-size spheres, acting for h <= cutoff * max(Ri, Rj) (Eq 20) with a gap floor hmin.

   The neighbor list is an ordinary half list whose type cut-offs come from the per-type maximum
   radii (a size list would drop pairs beyond Ri + Rj + skin); each pair is then filtered on its
   own gap. Derived styles parse their own arguments and evaluate the force with the core. */

#ifndef LMP_PAIR_EPD_GAP_BASE_H
#define LMP_PAIR_EPD_GAP_BASE_H

#include "epd_physics.h"

#include "atom.h"
#include "force.h"
#include "neigh_list.h"
#include "pair.h"

#include <cmath>
#include <string>
#include <vector>

namespace LAMMPS_NS {

class PairEPDGapBase : public Pair {
 public:
  PairEPDGapBase(class LAMMPS *, const char *style_name);
  ~PairEPDGapBase() override;

  void init_style() override;
  double init_one(int, int) override;

  // Whether init_one() was called for this type pair (under pair hybrid: the pairs this
  // sub-style is assigned to), for fix epd/integrate.
  bool acts_on_types(int itype, int jtype) const { return active[itype][jtype] != 0; }
  void write_restart(FILE *) override;
  void read_restart(FILE *) override;
  void write_restart_settings(FILE *) override;
  void read_restart_settings(FILE *) override;

 protected:
  std::string style;                        // "Pair style epd/..." for messages
  double cutoff_factor;                     // interaction range in units of max(Ri, Rj)
  double gap_floor;                         // hmin
  std::vector<double> maxrad;               // per-type maximum radius, refreshed by init_style()
  std::vector<std::vector<char>> active;    // type pairs this style was initialised for

  virtual void allocate();
  // Parses `cutoff` and `hmin` at arg[iarg]; returns the number of words used, 0 if not one.
  int parse_gap_keyword(int narg, char **arg, int iarg);
  // Parses gap keywords from arg[iarg] to the end; any other word is an error.
  void parse_gap_keywords(int narg, char **arg, int iarg);
  // pair_coeff I J without values: marks the pairs set.
  void coeff_without_values(int narg, char **arg);
  // Pairs I,J (with J >= I) from the coeff arguments; marks them set and returns the count.
  int coeff_types(int narg, char **arg, int nextra, int &ilo, int &ihi, int &jlo, int &jhi);
  // Gap of a pair, and whether it is inside the cut-off (inline: it runs once per listed pair).
  bool gap_in_range(double ri, double rj, double rsq, double &r, double &gap) const
  {
    const double reach = ri + rj + epd::pair_cutoff_gap(ri, rj, cutoff_factor);
    // Coincident centres have no line of centres: such a pair exerts no force.
    if (rsq > reach * reach || rsq == 0.0) return false;
    r = sqrt(rsq);
    gap = epd::surface_gap(r, ri, rj);
    return true;
  }

  // The pair loop of the styles: for each pair of the half list within the cut-off of its gap,
  // fpair = fn(i, j, del, rsq, r, gap, evdwl) with del = x_i - x_j (evdwl to be set when eflag);
  // adds fpair*del to atom i and its opposite to j (newton rules) and tallies energy and virial.
  // The force on i is summed over its neighbours first and added to f[i] once.
  template <class PairFn> void compute_pairs(int eflag, int vflag, PairFn fn)
  {
    ev_init(eflag, vflag);
    double **x = atom->x;
    double **f = atom->f;
    const double *radius = atom->radius;
    const int nlocal = atom->nlocal;
    const int newton_pair = force->newton_pair;
    for (int ii = 0; ii < list->inum; ii++) {
      const int i = list->ilist[ii];
      const double xi[3] = {x[i][0], x[i][1], x[i][2]};
      const double ri = radius[i];
      const int *jlist = list->firstneigh[i];
      const int jnum = list->numneigh[i];
      double fi[3] = {0.0, 0.0, 0.0};
      for (int jj = 0; jj < jnum; jj++) {
        const int j = jlist[jj] & NEIGHMASK;
        const double del[3] = {xi[0] - x[j][0], xi[1] - x[j][1], xi[2] - x[j][2]};
        const double rsq = del[0] * del[0] + del[1] * del[1] + del[2] * del[2];
        double r, gap;
        if (!gap_in_range(ri, radius[j], rsq, r, gap)) continue;
        double evdwl = 0.0;
        const double fpair = fn(i, j, del, rsq, r, gap, evdwl);
        for (int d = 0; d < 3; d++) fi[d] += del[d] * fpair;
        if (newton_pair || j < nlocal)
          for (int d = 0; d < 3; d++) f[j][d] -= del[d] * fpair;
        if (evflag) ev_tally(i, j, nlocal, newton_pair, evdwl, 0.0, fpair, del[0], del[1], del[2]);
      }
      for (int d = 0; d < 3; d++) f[i][d] += fi[d];
    }
    if (vflag_fdotr) virial_fdotr_compute();
  }

  // A conservative surface force of the core (PairVanDerWaals, PairDoubleLayer: force_over_r and
  // energy of radii and gap): the pair loop, single() and the tallied energy (shifted to zero at
  // the cut-off with pair_modify shift yes). law_of(itype, jtype) returns the evaluator of a type
  // pair.
  template <class LawOf> void compute_surface_force(int eflag, int vflag, LawOf law_of)
  {
    const double *radius = atom->radius;
    const int *type = atom->type;
    compute_pairs(eflag, vflag,
                  [&](int i, int j, const double *, double, double r, double gap, double &evdwl) {
                    const auto law = law_of(type[i], type[j]);
                    if (eflag) evdwl = surface_energy(law, radius[i], radius[j], gap);
                    return law.force_over_r(radius[i], radius[j], gap, r);
                  });
  }

  template <class Law>
  double single_surface_force(int i, int j, double rsq, const Law &law, double &fforce) const
  {
    fforce = 0.0;
    const double *radius = atom->radius;
    double r, gap;
    if (!gap_in_range(radius[i], radius[j], rsq, r, gap)) return 0.0;
    fforce = law.force_over_r(radius[i], radius[j], gap, r);
    return surface_energy(law, radius[i], radius[j], gap);
  }

  template <class Law> double surface_energy(const Law &law, double ri, double rj, double gap) const
  {
    double e = law.energy(ri, rj, gap);
    if (offset_flag) e -= law.energy(ri, rj, epd::pair_cutoff_gap(ri, rj, cutoff_factor));
    return e;
  }

  // Per-pair parameters in restart files (after setflag), to be written by derived styles.
  virtual void write_pair_restart(FILE *, int, int) {}
  virtual void read_pair_restart(FILE *, int, int) {}
  virtual void write_style_settings(FILE *) {}
  virtual void read_style_settings(FILE *) {}
};

}    // namespace LAMMPS_NS

#endif
