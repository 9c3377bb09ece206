#include "pair_epd_styles_liggghts.h"

#include "epd_liggghts_common.h"
#include "fix_epd_field_liggghts.h"

#include "comm.h"
#include "error.h"
#include "memory.h"
#include "modify.h"

#include <cmath>
#include <cstring>

using namespace LAMMPS_NS;
using namespace LAMMPS_NS::LigEPD;

// --- pair_style epd/lubricate mu [cutoff c] [hmin h] -------------------------------------------

PairLubricate::PairLubricate(LAMMPS *lmp) :
    PairGapBase(lmp, "epd/lubricate"), viscosity(0.0), resistance_elsewhere(false)
{
}

void PairLubricate::settings(int narg, char **arg)
{
  if (narg < 1)
    fail(lmp, FLERR, "Illegal pair_style epd/lubricate command: missing viscosity mu (Pa s)");
  viscosity = positive(lmp, "pair_style " + name, style, "viscosity", narg, arg, 0);
  parse_gap_keywords(narg, arg, 1);
}

void PairLubricate::coeff(int narg, char **arg)
{
  coeff_without_values(narg, arg);
}

void PairLubricate::init_style()
{
  PairGapBase::init_style();
  if (!comm->ghost_velocity)
    fail(lmp, FLERR, style + " requires ghost atoms store velocity: use comm_modify vel yes");
  resistance_elsewhere = modify->n_fixes_style("epd/integrate") > 0;
}

double PairLubricate::init_one(int i, int j)
{
  const double cut = PairGapBase::init_one(i, j);
  require_within_limit(lmp, style,
                       text("the lubrication resistance of types ", i, " ", j, " at the gap floor"),
                       epd::pair_resistance_bound(lubrication(), maxrad[i], maxrad[j]),
                       epd::kResistanceLimit, "kg/s",
                       text("mu = ", viscosity, " Pa s, largest radii ", maxrad[i], " and ",
                            maxrad[j], " m, hmin ", gap_floor, " m"));
  return cut;
}

void PairLubricate::compute(int eflag, int vflag)
{
  if (resistance_elsewhere) {
    compute_pairs(eflag, vflag,
                  [](int, int, const double *, double, double, double, double &) { return 0.0; });
    return;
  }
  compute_pairs(eflag, vflag, epd::LubricationPair{lubrication(), atom->v, atom->radius});
}

double PairLubricate::single(int i, int j, int, int, double rsq, double, double, double &fforce)
{
  fforce = 0.0;
  double **x = atom->x;
  double r, gap, no_energy;
  if (!epd::pair_in_range(atom->radius[i], atom->radius[j], rsq, cutoff_factor, r, gap)) return 0.0;
  const double del[3] = {x[i][0] - x[j][0], x[i][1] - x[j][1], x[i][2] - x[j][2]};
  fforce =
      epd::LubricationPair{lubrication(), atom->v, atom->radius}(i, j, del, rsq, r, gap, no_energy);
  return 0.0;
}

// --- pair_style epd/vdw [cutoff c] [hmin h]; pair_coeff I J A_H --------------------------------

PairVdW::PairVdW(LAMMPS *lmp) : PairGapBase(lmp, "epd/vdw"), hamaker(nullptr) {}

PairVdW::~PairVdW()
{
  if (allocated) memory->destroy(hamaker);
}

void PairVdW::allocate()
{
  PairGapBase::allocate();
  const int n = atom->ntypes + 1;
  memory->create(hamaker, n, n, "pair:hamaker");
}

void PairVdW::settings(int narg, char **arg)
{
  parse_gap_keywords(narg, arg, 0);
}

void PairVdW::coeff(int narg, char **arg)
{
  if (narg != 3)
    fail(lmp, FLERR, "Incorrect args for pair coefficients of epd/vdw: expected I J A_H");
  int ilo, ihi, jlo, jhi;
  coeff_types(narg, arg, 1, ilo, ihi, jlo, jhi);
  const double a = number(lmp, "pair_coeff epd/vdw", "A_H", narg, arg, 2);
  if (!std::isfinite(a)) fail(lmp, FLERR, text(style, " A_H must be finite, got ", arg[2]));
  for (int i = ilo; i <= ihi; i++)
    for (int j = std::max(jlo, i); j <= jhi; j++) {
      hamaker[i][j] = a;
      setflag[i][j] = 1;
    }
}

double PairVdW::init_one(int i, int j)
{
  const double cut = PairGapBase::init_one(i, j);
  if (setflag[i][j] == 0) {
    // Combining rule for Hamaker constants of two materials across the same medium.
    if (hamaker[i][i] < 0.0 || hamaker[j][j] < 0.0)
      fail(lmp, FLERR,
           text(style, " cannot mix negative A_H for types ", i, " ", j, ": set pair_coeff ", i,
                " ", j, " explicitly"));
    hamaker[i][j] = std::sqrt(hamaker[i][i] * hamaker[j][j]);
  }
  hamaker[j][i] = hamaker[i][j];
  require_within_limit(
      lmp, style, text("the van der Waals force of types ", i, " ", j, " at the gap floor"),
      epd::vdw_force_bound(evaluator(i, j), maxrad[i], maxrad[j]), epd::kForceLimit, "N",
      text("A_H = ", hamaker[i][j], " J, largest radii ", maxrad[i], " and ", maxrad[j],
           " m, hmin ", gap_floor, " m"));
  return cut;
}

void PairVdW::compute(int eflag, int vflag)
{
  compute_surface_force(eflag, vflag,
                        [this](int itype, int jtype) { return evaluator(itype, jtype); });
}

double PairVdW::single(int i, int j, int itype, int jtype, double rsq, double, double,
                       double &fforce)
{
  return single_surface_force(i, j, rsq, evaluator(itype, jtype), fforce);
}

void *PairVdW::extract(const char *str, int &dim)
{
  dim = 2;
  if (strcmp(str, "hamaker") == 0) return (void *) hamaker;
  return nullptr;
}

// --- pair_style epd/yukawa [cutoff c] [hmin h]: zeta, permittivity, kappa of fix epd/field -----

PairYukawa::PairYukawa(LAMMPS *lmp) : PairGapBase(lmp, "epd/yukawa") {}

void PairYukawa::settings(int narg, char **arg)
{
  parse_gap_keywords(narg, arg, 0);
}

void PairYukawa::coeff(int narg, char **arg)
{
  coeff_without_values(narg, arg);
}

void PairYukawa::init_style()
{
  PairGapBase::init_style();
  const int found = modify->n_fixes_style("epd/field");
  if (found != 1)
    fail(lmp, FLERR,
         text(style, " requires exactly one fix epd/field (zeta, permittivity, kappa), found ",
              found));
  auto *field = dynamic_cast<FixField *>(modify->find_fix_style("epd/field", 0));
  const epd::FieldParameters &p = field->field_parameters();
  if (!(p.kappa > 0.0))
    fail(lmp, FLERR,
         text(style, " requires the Debye length: fix epd/field ", field->id,
              " has no kappa (add kappa 1/lambda_D > 0)"));
  law = {p.zeta, p.rel_permittivity, p.kappa, cutoff_factor, gap_floor};
}

void PairYukawa::compute(int eflag, int vflag)
{
  compute_surface_force(eflag, vflag, [this](int, int) { return law; });
}

double PairYukawa::single(int i, int j, int, int, double rsq, double, double, double &fforce)
{
  return single_surface_force(i, j, rsq, law, fforce);
}
