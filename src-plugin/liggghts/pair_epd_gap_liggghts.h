/* LIGGGHTS 3.8 adapter base of the EPD pair styles: forces across the surface gap
   h = r - Ri - Rj, acting for h <= cutoff * max(Ri, Rj) (Eq 20) with a gap floor hmin.

   As on LAMMPS (src-plugin/lammps/pair_epd_gap_base.h): an ordinary half list whose type
   cut-offs come from the per-type maximum radii, each pair filtered on its own gap by the core's
   pair loop (epd::compute_gap_pairs). Derived styles parse their own arguments and give the
   core evaluator of a pair. */

#ifndef LIG_PAIR_EPD_GAP_LIGGGHTS_H
#define LIG_PAIR_EPD_GAP_LIGGGHTS_H

#include "epd_host_loops.h"
#include "epd_physics.h"

#include "atom.h"
#include "force.h"
#include "lmptype.h"
#include "neigh_list.h"
#include "pair.h"

#include <cstdio>
#include <string>
#include <vector>

namespace LAMMPS_NS {
namespace LigEPD {

  class PairGapBase : public Pair {
   public:
    PairGapBase(class LAMMPS *, const char *style_name);
    ~PairGapBase() override;

    void init_style() override;
    double init_one(int, int) override;
    void write_restart(FILE *) override;
    void read_restart(FILE *, const int major, const int minor) override;
    void write_restart_settings(FILE *) override;
    void read_restart_settings(FILE *, const int major, const int minor) override;

   protected:
    std::string name;              // "epd/vdw"
    std::string style;             // "Pair style epd/vdw" for messages
    double cutoff_factor;          // interaction range in units of max(Ri, Rj)
    double gap_floor;              // hmin
    std::vector<double> maxrad;    // per-type maximum radius, refreshed by init_style()

    virtual void allocate();
    // Parses `cutoff` and `hmin` from arg[iarg] to the end; any other word is an error.
    void parse_gap_keywords(int narg, char **arg, int iarg);
    // Type ranges I,J of pair_coeff with nextra values after them; allocates on first use.
    void coeff_types(int narg, char **arg, int nextra, int &ilo, int &ihi, int &jlo, int &jhi);
    // pair_coeff I J without values: marks the pairs set.
    void coeff_without_values(int narg, char **arg);

    // The core's pair loop on this style's half list, tallying energy and virial.
    template <class PairFn> void compute_pairs(int eflag, int vflag, PairFn fn)
    {
      if (eflag || vflag)
        ev_setup(eflag, vflag);
      else
        evflag = vflag_fdotr = 0;
      const int nlocal = atom->nlocal;
      const int newton_pair = force->newton_pair;
      const epd::HalfListView half{list->inum, list->ilist, list->numneigh, list->firstneigh,
                                   NEIGHMASK};
      const epd::PairAtomsView atoms{atom->x, atom->f, atom->radius, nlocal, newton_pair != 0};
      epd::compute_gap_pairs(half, atoms, cutoff_factor, evflag != 0, fn,
                             [&](int i, int j, double evdwl, double fpair, const double *del) {
                               ev_tally(i, j, nlocal, newton_pair, evdwl, 0.0, fpair, del[0],
                                        del[1], del[2]);
                             });
      if (vflag_fdotr) virial_fdotr_compute();
    }

    // A conservative surface force of the core; law_of(itype, jtype) gives its evaluator.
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
      if (!epd::pair_in_range(radius[i], radius[j], rsq, cutoff_factor, r, gap)) return 0.0;
      fforce = law.force_over_r(radius[i], radius[j], gap, r);
      return epd::shifted_surface_energy(law, radius[i], radius[j], gap, cutoff_factor,
                                         offset_flag != 0);
    }

    // Writes a value to a restart file (rank 0), or reads it there and sends it to all ranks.
    template <class T> void restart_write(FILE *fp, const T &value) const
    {
      fwrite(&value, sizeof(T), 1, fp);
    }
    template <class T> void restart_read(FILE *fp, T &value)
    {
      read_restart_bytes(fp, &value, sizeof(T));
    }
    void read_restart_bytes(FILE *fp, void *value, int bytes);

    // Per-pair parameters and style settings in restart files, for derived styles.
    virtual void write_pair_restart(FILE *, int, int) {}
    virtual void read_pair_restart(FILE *, int, int) {}
    virtual void write_style_settings(FILE *) {}
    virtual void read_style_settings(FILE *) {}
  };

}    // namespace LigEPD
}    // namespace LAMMPS_NS

#endif
