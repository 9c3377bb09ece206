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
  // Adds fpair*del to atom i and its opposite to j (newton rules) and tallies energy and virial.
  void apply_pair_force(int i, int j, int nlocal, int newton_pair, const double del[3],
                        double fpair, double evdwl);
  // Gap of a pair, and whether it is inside the cut-off.
  bool gap_in_range(double ri, double rj, double rsq, double &r, double &gap) const;

  // Calls fn(i, j, del, rsq, r, gap) for each pair of the half list within the cut-off of its
  // gap, del = x_i - x_j.
  template <class PairFn> void for_each_pair_in_range(PairFn fn)
  {
    double **x = atom->x;
    const double *radius = atom->radius;
    for (int ii = 0; ii < list->inum; ii++) {
      const int i = list->ilist[ii];
      const int *jlist = list->firstneigh[i];
      const int jnum = list->numneigh[i];
      for (int jj = 0; jj < jnum; jj++) {
        const int j = jlist[jj] & NEIGHMASK;
        const double del[3] = {x[i][0] - x[j][0], x[i][1] - x[j][1], x[i][2] - x[j][2]};
        const double rsq = del[0] * del[0] + del[1] * del[1] + del[2] * del[2];
        double r, gap;
        if (gap_in_range(radius[i], radius[j], rsq, r, gap)) fn(i, j, del, rsq, r, gap);
      }
    }
  }

  // A conservative surface force of the core (PairVanDerWaals, PairDoubleLayer: force_over_r and
  // energy of radii and gap): the pair loop, single() and the tallied energy (shifted to zero at
  // the cut-off with pair_modify shift yes). law_of(itype, jtype) returns the evaluator of a type
  // pair.
  template <class LawOf> void compute_surface_force(int eflag, int vflag, LawOf law_of)
  {
    ev_init(eflag, vflag);
    const double *radius = atom->radius;
    const int *type = atom->type;
    const int nlocal = atom->nlocal;
    const int newton_pair = force->newton_pair;
    for_each_pair_in_range([&](int i, int j, const double *del, double, double r, double gap) {
      const auto law = law_of(type[i], type[j]);
      const double fpair = law.force_over_r(radius[i], radius[j], gap, r);
      const double evdwl = eflag ? surface_energy(law, radius[i], radius[j], gap) : 0.0;
      apply_pair_force(i, j, nlocal, newton_pair, del, fpair, evdwl);
    });
    if (vflag_fdotr) virial_fdotr_compute();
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
