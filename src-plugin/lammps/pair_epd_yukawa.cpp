#include "pair_epd_yukawa.h"

#include "fix_epd_field.h"

#include "error.h"
#include "modify.h"

#include <cmath>

using namespace LAMMPS_NS;

PairEPDYukawa::PairEPDYukawa(LAMMPS *lmp) : PairEPDGapBase(lmp, "epd/yukawa") {}

void PairEPDYukawa::settings(int narg, char **arg)
{
  parse_gap_keywords(narg, arg, 0);
}

void PairEPDYukawa::coeff(int narg, char **arg)
{
  coeff_without_values(narg, arg);
}

// One source of truth: zeta, the permittivity and the Debye length are those of fix epd/field,
// whose field force uses the same effective charges (Eq 6 with kappa).
void PairEPDYukawa::init_style()
{
  PairEPDGapBase::init_style();
  auto fields = modify->get_fix_by_style("^epd/field");
  if (fields.size() != 1)
    error->all(FLERR, "{} requires exactly one fix epd/field (zeta, permittivity, kappa), found {}",
               style, fields.size());
  const epd::FieldParameters &p = dynamic_cast<FixEPDField *>(fields[0])->field_parameters();
  if (!(p.kappa > 0.0))
    error->all(FLERR,
               "{} requires the Debye length: fix epd/field {} has no kappa (add kappa "
               "1/lambda_D > 0)",
               style, fields[0]->id);
  law = {p.zeta, p.rel_permittivity, p.kappa, cutoff_factor, gap_floor};
}

// LAMMPS 22Jul2025 cannot order the neighbor lists of pair hybrid when three or more sub-styles
// request lists of one cut-off besides a shorter one (lammps/lammps issue 4529, fixed by pull
// request 5154): `hybrid/overlay granular epd/lubricate epd/vdw epd/yukawa` stops with "Failed
// to reorder neighbor lists". The list of this style is made longer by 1e-9 relative, which
// breaks the tie; every pair is filtered on its own gap, so the forces are unchanged.
double PairEPDYukawa::init_one(int i, int j)
{
  return PairEPDGapBase::init_one(i, j) * (1.0 + 1e-9);
}

void PairEPDYukawa::compute(int eflag, int vflag)
{
  compute_surface_force(eflag, vflag, [this](int, int) { return law; });
}

double PairEPDYukawa::single(int i, int j, int /*itype*/, int /*jtype*/, double rsq,
                             double /*factor_coul*/, double /*factor_lj*/, double &fforce)
{
  return single_surface_force(i, j, rsq, law, fforce);
}
