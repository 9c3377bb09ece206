/* Common adapter of the EPD pair styles: forces across the surface gap h = r - Ri - Rj of
   finite-size spheres, acting for h <= cutoff * max(Ri, Rj) (Eq 20) with a gap floor hmin.

   The neighbor list is an ordinary half list whose type cut-offs come from the per-type maximum
   radii (a size list would drop pairs beyond Ri + Rj + skin); each pair is then filtered on its
   own gap. Derived styles parse their own arguments and evaluate the force with the core. */

#ifndef LMP_PAIR_EPD_GAP_BASE_H
#define LMP_PAIR_EPD_GAP_BASE_H

#include "epd_host_loops.h"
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
    return epd::pair_in_range(ri, rj, rsq, cutoff_factor, r, gap);
  }

  // The pair loop of the styles (epd::compute_gap_pairs, shared with the LIGGGHTS adapters) on
  // this style's half list, tallying energy and virial: fpair = fn(i, j, del, rsq, r, gap, evdwl).
  template <class PairFn> void compute_pairs(int eflag, int vflag, PairFn fn)
  {
    ev_init(eflag, vflag);
    const int nlocal = atom->nlocal;
    const int newton_pair = force->newton_pair;
    const epd::HalfListView half{list->inum, list->ilist, list->numneigh, list->firstneigh,
                                 NEIGHMASK};
    const epd::PairAtomsView atoms{atom->x, atom->f, atom->radius, nlocal, newton_pair != 0};
    epd::compute_gap_pairs(half, atoms, cutoff_factor, evflag != 0, fn,
                           [&](int i, int j, double evdwl, double fpair, const double *del) {
                             ev_tally(i, j, nlocal, newton_pair, evdwl, 0.0, fpair, del[0], del[1],
                                      del[2]);
                           });
    if (vflag_fdotr) virial_fdotr_compute();
  }

  // A conservative surface force of the core (PairVanDerWaals, PairDoubleLayer: force_over_r and
  // energy of radii and gap): the pair loop, single() and the tallied energy (shifted to zero at
  // the cut-off with pair_modify shift yes). law_of(itype, jtype) returns the evaluator of a type
  // pair.
  template <class LawOf> void compute_surface_force(int eflag, int vflag, LawOf law_of)
  {
    const int *type = atom->type;
    auto law_of_atoms = [&](int i, int j) { return law_of(type[i], type[j]); };
    compute_pairs(eflag, vflag,
                  epd::surface_force_pair(law_of_atoms, atom->radius, cutoff_factor, eflag != 0,
                                          offset_flag != 0));
  }

  template <class Law>
  double single_surface_force(int i, int j, double rsq, const Law &law, double &fforce) const
  {
    fforce = 0.0;
    const double *radius = atom->radius;
    double r, gap;
    if (!gap_in_range(radius[i], radius[j], rsq, r, gap)) return 0.0;
    fforce = law.force_over_r(radius[i], radius[j], gap, r);
    return epd::shifted_surface_energy(law, radius[i], radius[j], gap, cutoff_factor,
                                       offset_flag != 0);
  }

  // Per-pair parameters in restart files (after setflag), to be written by derived styles.
  virtual void write_pair_restart(FILE *, int, int) {}
  virtual void read_pair_restart(FILE *, int, int) {}
  virtual void write_style_settings(FILE *) {}
  virtual void read_style_settings(FILE *) {}
};

}    // namespace LAMMPS_NS

#endif
