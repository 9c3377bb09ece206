/* Registers the EPD styles with a LAMMPS binary built with the PLUGIN package.

   The plugin ABI is a small C struct; it is declared here so that the plugin also builds against
   installations (such as the PyPI wheel) that ship no lammpsplugin.h or version.h. */

#include "fix_epd_field.h"
#include "fix_epd_integrate.h"
#include "lammps.h"
#include "pair_epd_lubricate.h"
#include "pair_epd_vdw.h"
#include "pair_epd_yukawa.h"

using namespace LAMMPS_NS;

extern "C" {
typedef void *(lammpsplugin_factory1) (void *);
typedef void *(lammpsplugin_factory2) (void *, int, char **);
typedef struct {
  const char *version;
  const char *style;
  const char *name;
  const char *info;
  const char *author;
  union {
    lammpsplugin_factory1 *v1;
    lammpsplugin_factory2 *v2;
  } creator;
  void *handle;
} lammpsplugin_t;
typedef void (*lammpsplugin_regfunc)(lammpsplugin_t *, void *);
void lammpsplugin_init(void *lmp, void *handle, void *regfunc);
}

static Pair *create_pair_epd_lubricate(LAMMPS *lmp)
{
  return new PairEPDLubricate(lmp);
}

static Pair *create_pair_epd_vdw(LAMMPS *lmp)
{
  return new PairEPDVdW(lmp);
}

static Pair *create_pair_epd_yukawa(LAMMPS *lmp)
{
  return new PairEPDYukawa(lmp);
}

static Fix *create_fix_epd_integrate(LAMMPS *lmp, int narg, char **arg)
{
  return new FixEPDIntegrate(lmp, narg, arg);
}

static Fix *create_fix_epd_field(LAMMPS *lmp, int narg, char **arg)
{
  return new FixEPDField(lmp, narg, arg);
}

extern "C" void lammpsplugin_init(void *lmp_ptr, void *handle, void *regfunc)
{
  auto *lmp = (LAMMPS *) lmp_ptr;
  auto register_plugin = (lammpsplugin_regfunc) regfunc;
  lammpsplugin_t plugin;
  // The host's own version string: the styles use only API present since 22Jul2025.
  plugin.version = lmp->version;
  plugin.author = "EPD-DEM developers";
  plugin.handle = handle;

  plugin.style = "pair";
  plugin.name = "epd/lubricate";
  plugin.info = "EPD normal squeeze-film lubrication between spheres (Eq 17)";
  plugin.creator.v1 = (lammpsplugin_factory1 *) &create_pair_epd_lubricate;
  (*register_plugin)(&plugin, lmp);

  plugin.name = "epd/vdw";
  plugin.info = "EPD sphere-sphere van der Waals attraction (Eq 16)";
  plugin.creator.v1 = (lammpsplugin_factory1 *) &create_pair_epd_vdw;
  (*register_plugin)(&plugin, lmp);

  plugin.name = "epd/yukawa";
  plugin.info = "EPD screened double-layer repulsion between spheres (Eqs 11-12, Yukawa)";
  plugin.creator.v1 = (lammpsplugin_factory1 *) &create_pair_epd_yukawa;
  (*register_plugin)(&plugin, lmp);

  plugin.style = "fix";
  plugin.name = "epd/field";
  plugin.info = "EPD field force, Stokes drag, gravity, added mass, wall lubrication";
  plugin.creator.v2 = (lammpsplugin_factory2 *) &create_fix_epd_field;
  (*register_plugin)(&plugin, lmp);

  plugin.name = "epd/integrate";
  plugin.info = "EPD stiff-stable integrator: implicit resistances, adaptive step, deposition";
  plugin.creator.v2 = (lammpsplugin_factory2 *) &create_fix_epd_integrate;
  (*register_plugin)(&plugin, lmp);
}
