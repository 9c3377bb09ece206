/* LIGGGHTS 3.8 adapters of pair styles epd/lubricate (Eq 17, 18, 20), epd/vdw (Eq 16) and
   epd/yukawa (Eqs 11-12 with the charges of fix epd/field): the same arguments as on LAMMPS,
   the core's evaluators in the core's pair loop. */

#ifndef LIG_PAIR_EPD_STYLES_LIGGGHTS_H
#define LIG_PAIR_EPD_STYLES_LIGGGHTS_H

#include "pair_epd_gap_liggghts.h"

namespace LAMMPS_NS {
namespace LigEPD {

  class PairLubricate : public PairGapBase {
   public:
    PairLubricate(class LAMMPS *);
    void compute(int, int) override;
    void settings(int, char **) override;
    void coeff(int, char **) override;
    void init_style() override;
    double init_one(int, int) override;
    double single(int, int, int, int, double, double, double, double &) override;

    epd::PairLubrication lubrication() const { return {viscosity, cutoff_factor, gap_floor}; }

   protected:
    double viscosity;
    bool resistance_elsewhere;    // fix epd/integrate applies the force instead
    void write_style_settings(FILE *fp) override { restart_write(fp, viscosity); }
    void read_style_settings(FILE *fp) override { restart_read(fp, viscosity); }
  };

  class PairVdW : public PairGapBase {
   public:
    PairVdW(class LAMMPS *);
    ~PairVdW() override;
    void compute(int, int) override;
    void settings(int, char **) override;
    void coeff(int, char **) override;
    double init_one(int, int) override;
    double single(int, int, int, int, double, double, double, double &) override;
    void *extract(const char *, int &) override;

    epd::PairVanDerWaals evaluator(int itype, int jtype) const
    {
      return {hamaker[itype][jtype], cutoff_factor, gap_floor};
    }

   protected:
    double **hamaker;
    void allocate() override;
    void write_pair_restart(FILE *fp, int i, int j) override { restart_write(fp, hamaker[i][j]); }
    void read_pair_restart(FILE *fp, int i, int j) override { restart_read(fp, hamaker[i][j]); }
  };

  class PairYukawa : public PairGapBase {
   public:
    PairYukawa(class LAMMPS *);
    void compute(int, int) override;
    void settings(int, char **) override;
    void coeff(int, char **) override;
    void init_style() override;
    double single(int, int, int, int, double, double, double, double &) override;

    epd::PairDoubleLayer evaluator(int, int) const { return law; }

   protected:
    epd::PairDoubleLayer law;
  };

}    // namespace LigEPD
}    // namespace LAMMPS_NS

#endif
