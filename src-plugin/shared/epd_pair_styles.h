/* The EPD pair styles on every host, as templates over the host's gap-pair base (epd_gap_pair.h
   instantiated with the host's Pair and Host API struct):
     pair_style epd/lubricate mu [cutoff c] [hmin h] [resistance paper|accurate]
                                                 normal squeeze lubrication (Eq 17, 18, 20)
     pair_style epd/vdw [cutoff c] [hmin h], pair_coeff I J A_H   Hamaker attraction (Eq 16)
     pair_style epd/yukawa [cutoff c] [hmin h]   double-layer repulsion (Eqs 11-12) with zeta,
                                                 permittivity and kappa of fix epd/field
   The host's classes (PairEPDLubricate, ... on LAMMPS; LigEPD::PairLubricate, ... on LIGGGHTS)
   only name these for their style tables. */

#ifndef EPD_PAIR_STYLES_H
#define EPD_PAIR_STYLES_H

#include "epd_checks.h"
#include "epd_gap_pair.h"
#include "epd_host_loops.h"
#include "epd_physics.h"

#include <cmath>
#include <cstring>

namespace epd_host {

template <class Base> class LubricatePair : public Base {
 public:
  explicit LubricatePair(typename Base::LMP *lmp) : Base(lmp, "epd/lubricate") {}

  void settings(int narg, char **arg) override
  {
    if (narg < 1)
      this->fail("Illegal pair_style epd/lubricate command: missing viscosity mu (Pa s)");
    viscosity = parse_positive<typename Base::HostApi>(this->lmp, "pair_style epd/lubricate",
                                                       this->style, "viscosity", narg, arg, 0);
    model = epd::ResistanceModel::paper;
    int iarg = 1;
    while (iarg < narg) {
      if (std::strcmp(arg[iarg], "resistance") == 0) {
        model = parse_resistance_model<typename Base::HostApi>(
            this->lmp, "pair_style epd/lubricate", this->style, "resistance", narg, arg, iarg + 1);
        iarg += 2;
        continue;
      }
      const int used = this->parse_gap_keyword(narg, arg, iarg);
      if (used == 0) this->fail(text("Unknown pair_style epd/lubricate keyword: ", arg[iarg]));
      iarg += used;
    }
  }

  void coeff(int narg, char **arg) override { this->coeff_without_values(narg, arg); }

  void init_style() override
  {
    Base::init_style();
    if (!this->comm->ghost_velocity)
      this->fail(this->style + " requires ghost atoms store velocity: use " +
                 Base::HostApi::comm_velocity_command);
    resistance_elsewhere = Base::HostApi::count_fixes(this->lmp, "epd/integrate") > 0;
  }

  double init_one(int i, int j) override
  {
    const double cut = Base::init_one(i, j);
    const auto &maxrad = this->maxrad;
    require_within_limit<typename Base::HostApi>(
        this->lmp, this->style,
        text("the lubrication resistance of types ", i, " ", j, " at the gap floor"),
        epd::pair_resistance_bound(lubrication(), maxrad[i], maxrad[j]), epd::kResistanceLimit,
        "kg/s",
        text("mu = ", viscosity, " Pa s, largest radii ", maxrad[i], " and ", maxrad[j],
             " m, hmin ", this->gap_floor, " m"));
    return cut;
  }

  void compute(int eflag, int vflag) override
  {
    if (resistance_elsewhere) {
      this->begin_tallies(eflag, vflag);
      return;
    }
    this->compute_pairs(eflag, vflag,
                        epd::LubricationPair{lubrication(), this->atom->v, this->atom->radius});
  }

  double single(int i, int j, int, int, double rsq, double, double, double &fforce) override
  {
    fforce = 0.0;
    double **x = this->atom->x;
    double r, gap, no_energy;
    if (!this->gap_in_range(this->atom->radius[i], this->atom->radius[j], rsq, r, gap)) return 0.0;
    const double del[3] = {x[i][0] - x[j][0], x[i][1] - x[j][1], x[i][2] - x[j][2]};
    fforce = epd::LubricationPair{lubrication(), this->atom->v,
                                  this->atom->radius}(i, j, del, rsq, r, gap, no_energy);
    return 0.0;
  }

  // For fix epd/integrate, which integrates the lubrication resistance implicitly.
  epd::PairLubrication lubrication() const
  {
    return {viscosity, this->cutoff_factor, this->gap_floor, model};
  }

 protected:
  double viscosity = 0.0;
  epd::ResistanceModel model = epd::ResistanceModel::paper;    // keyword resistance
  bool resistance_elsewhere = false;    // fix epd/integrate applies the force instead
  // The law follows the viscosity as an int (0 paper, 1 accurate).
  void write_style_settings(FILE *fp) override
  {
    this->restart_write(fp, viscosity);
    this->restart_write(fp, model == epd::ResistanceModel::accurate ? 1 : 0);
  }
  void read_style_settings(FILE *fp) override
  {
    int law = 0;
    this->restart_read(fp, viscosity);
    this->restart_read(fp, law);
    model = law == 1 ? epd::ResistanceModel::accurate : epd::ResistanceModel::paper;
  }
};

template <class Base> class VdWPair : public Base {
 public:
  explicit VdWPair(typename Base::LMP *lmp) : Base(lmp, "epd/vdw") {}

  ~VdWPair() override
  {
    if (this->allocated) this->memory->destroy(hamaker);
  }

  void settings(int narg, char **arg) override { this->parse_gap_keywords(narg, arg, 0); }

  void coeff(int narg, char **arg) override
  {
    if (narg != 3) this->fail("Incorrect args for pair coefficients of epd/vdw: expected I J A_H");
    int ilo, ihi, jlo, jhi;
    this->coeff_types(narg, arg, 1, ilo, ihi, jlo, jhi);
    const double a =
        parse_number<typename Base::HostApi>(this->lmp, "pair_coeff epd/vdw", "A_H", narg, arg, 2);
    if (!std::isfinite(a)) this->fail(text(this->style, " A_H must be finite, got ", arg[2]));
    for (int i = ilo; i <= ihi; i++)
      for (int j = std::max(jlo, i); j <= jhi; j++) {
        hamaker[i][j] = a;
        this->setflag[i][j] = 1;
      }
  }

  double init_one(int i, int j) override
  {
    const double cut = Base::init_one(i, j);
    if (this->setflag[i][j] == 0) {
      // Combining rule for Hamaker constants of two materials across the same medium.
      if (hamaker[i][i] < 0.0 || hamaker[j][j] < 0.0)
        this->fail(text(this->style, " cannot mix negative A_H for types ", i, " ", j,
                        ": set pair_coeff ", i, " ", j, " explicitly"));
      hamaker[i][j] = std::sqrt(hamaker[i][i] * hamaker[j][j]);
    }
    hamaker[j][i] = hamaker[i][j];
    const auto &maxrad = this->maxrad;
    require_within_limit<typename Base::HostApi>(
        this->lmp, this->style,
        text("the van der Waals force of types ", i, " ", j, " at the gap floor"),
        epd::vdw_force_bound(evaluator(i, j), maxrad[i], maxrad[j]), epd::kForceLimit, "N",
        text("A_H = ", hamaker[i][j], " J, largest radii ", maxrad[i], " and ", maxrad[j],
             " m, hmin ", this->gap_floor, " m"));
    return cut;
  }

  void compute(int eflag, int vflag) override
  {
    this->compute_surface_force(eflag, vflag,
                                [this](int itype, int jtype) { return evaluator(itype, jtype); });
  }

  double single(int i, int j, int itype, int jtype, double rsq, double, double,
                double &fforce) override
  {
    return this->single_surface_force(i, j, rsq, evaluator(itype, jtype), fforce);
  }

  void *extract(const char *str, int &dim) override
  {
    dim = 2;
    if (std::strcmp(str, "hamaker") == 0) return (void *) hamaker;
    return nullptr;
  }

  // For fix epd/integrate, which re-evaluates the attraction at the midpoint of its steps.
  epd::PairVanDerWaals evaluator(int itype, int jtype) const
  {
    return {hamaker[itype][jtype], this->cutoff_factor, this->gap_floor};
  }

 protected:
  double **hamaker = nullptr;

  void allocate() override
  {
    Base::allocate();
    const int n = this->atom->ntypes + 1;
    this->memory->create(hamaker, n, n, "pair:hamaker");
  }
  void write_pair_restart(FILE *fp, int i, int j) override
  {
    this->restart_write(fp, hamaker[i][j]);
  }
  void read_pair_restart(FILE *fp, int i, int j) override { this->restart_read(fp, hamaker[i][j]); }
};

// FieldFix: the host's fix epd/field class (field_parameters()).
template <class Base, class FieldFix> class YukawaPair : public Base {
 public:
  explicit YukawaPair(typename Base::LMP *lmp) : Base(lmp, "epd/yukawa") {}

  void settings(int narg, char **arg) override { this->parse_gap_keywords(narg, arg, 0); }

  void coeff(int narg, char **arg) override { this->coeff_without_values(narg, arg); }

  // One source of truth: zeta, the permittivity and the Debye length are those of fix
  // epd/field, whose field force uses the same effective charges (Eq 6 with kappa).
  void init_style() override
  {
    Base::init_style();
    const auto fields = Base::HostApi::fixes_of_style(this->lmp, "epd/field");
    if (fields.size() != 1)
      this->fail(text(this->style,
                      " requires exactly one fix epd/field (zeta, permittivity, kappa), found ",
                      fields.size()));
    const epd::FieldParameters &p = dynamic_cast<FieldFix *>(fields[0])->field_parameters();
    if (!(p.kappa > 0.0))
      this->fail(text(this->style, " requires the Debye length: fix epd/field ", fields[0]->id,
                      " has no kappa (add kappa 1/lambda_D > 0)"));
    law = {p.zeta, p.rel_permittivity, p.kappa, this->cutoff_factor, this->gap_floor};
  }

  // LAMMPS 22Jul2025 cannot order the neighbor lists of pair hybrid when three or more
  // sub-styles request lists of one cut-off besides a shorter one (lammps/lammps issue 4529,
  // fixed by pull request 5154): `hybrid/overlay granular epd/lubricate epd/vdw epd/yukawa`
  // stops with "Failed to reorder neighbor lists". The list of this style is made longer by
  // 1e-9 relative, which breaks the tie; every pair is filtered on its own gap, so the forces
  // are unchanged (on every host).
  double init_one(int i, int j) override { return Base::init_one(i, j) * (1.0 + 1e-9); }

  void compute(int eflag, int vflag) override
  {
    this->compute_surface_force(eflag, vflag, [this](int, int) { return law; });
  }

  double single(int i, int j, int, int, double rsq, double, double, double &fforce) override
  {
    return this->single_surface_force(i, j, rsq, law, fforce);
  }

  // zeta, permittivity and kappa of fix epd/field (read by init_style()), for fix epd/integrate.
  epd::PairDoubleLayer evaluator(int, int) const { return law; }

 protected:
  epd::PairDoubleLayer law;
};

}    // namespace epd_host

#endif
