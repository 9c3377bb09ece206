/* Common adapter of the EPD pair styles: forces across the surface gap h = r - Ri - Rj of
   finite-size spheres, acting for h <= cutoff * max(Ri, Rj) (Eq 20) with a gap floor hmin.

   The neighbor list is an ordinary half list whose type cut-offs come from the per-type maximum
   radii (a size list would drop pairs beyond Ri + Rj + skin); each pair is then filtered on its
   own gap. Derived styles parse their own arguments and evaluate the force with the core. */

#ifndef LMP_PAIR_EPD_GAP_BASE_H
#define LMP_PAIR_EPD_GAP_BASE_H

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
  // Pairs I,J (with J >= I) from the coeff arguments; marks them set and returns the count.
  int coeff_types(int narg, char **arg, int nextra, int &ilo, int &ihi, int &jlo, int &jhi);
  // Adds fpair*del to atom i and its opposite to j (newton rules) and tallies energy and virial.
  void apply_pair_force(int i, int j, int nlocal, int newton_pair, const double del[3],
                        double fpair, double evdwl);
  // Gap of a pair, and whether it is inside the cut-off.
  bool gap_in_range(double ri, double rj, double rsq, double &r, double &gap) const;

  // Per-pair parameters in restart files (after setflag), to be written by derived styles.
  virtual void write_pair_restart(FILE *, int, int) {}
  virtual void read_pair_restart(FILE *, int, int) {}
  virtual void write_style_settings(FILE *) {}
  virtual void read_style_settings(FILE *) {}
};

}    // namespace LAMMPS_NS

#endif
