/* The common adapter of the EPD pair styles on every host, as a template over the host's Pair
   class and its `Host` API struct: forces across the surface gap h = r - Ri - Rj of finite-size
   spheres, acting for h <= cutoff * max(Ri, Rj) (Eq 20) with a gap floor hmin.

   The neighbor list is an ordinary half list whose type cut-offs come from the per-type maximum
   radii (a size list would drop pairs beyond Ri + Rj + skin); each pair is then filtered on its
   own gap by the core's pair loop. Derived styles (epd_pair_styles.h) parse their own arguments
   and give the core evaluator of a pair. The host's concrete base (PairEPDGapBase on LAMMPS,
   LigEPD::PairGapBase on LIGGGHTS) adds what differs in signature: the restart overrides. */

#ifndef EPD_GAP_PAIR_H
#define EPD_GAP_PAIR_H

#include "epd_host_checks.h"
#include "epd_host_loops.h"
#include "epd_physics.h"

#include <cstdio>
#include <cstring>
#include <mpi.h>
#include <string>
#include <vector>

namespace epd_host {

template <class HostPair, class Host> class GapPair : public HostPair {
 public:
  using LMP = typename Host::LMP;    // the host's LAMMPS_NS::LAMMPS
  using HostApi = Host;

  GapPair(LMP *lmp, const char *style_name) :
      HostPair(lmp), name(style_name), style(std::string("Pair style ") + style_name),
      cutoff_factor(1.0), gap_floor(epd::kDefaultGapFloor)
  {
    this->restartinfo = 1;
    this->single_enable = 1;
  }

  ~GapPair() override
  {
    if (this->allocated) {
      this->memory->destroy(this->setflag);
      this->memory->destroy(this->cutsq);
    }
  }

  void init_style() override
  {
    auto *lmp = this->lmp;
    auto *atom = this->atom;
    require_si_and_spheres<Host>(lmp, style);
    // Atoms of every type this style may compute (set explicitly, or mixed from I,I and J,J).
    std::vector<char> uses(atom->ntypes + 1, 0);
    for (int i = 1; i <= atom->ntypes; i++)
      for (int j = 1; j <= atom->ntypes; j++) {
        const int lo = std::min(i, j), hi = std::max(i, j);
        if (this->allocated &&
            (this->setflag[lo][hi] || (this->setflag[i][i] && this->setflag[j][j])))
          uses[i] = 1;
      }
    require_extended_particles<Host>(lmp, style, [&](int k) { return uses[atom->type[k]] != 0; });
    Host::request_half_list(lmp, this);
    maxrad = max_radius_per_type(lmp);
    active.assign(atom->ntypes + 1, std::vector<char>(atom->ntypes + 1, 0));
  }

  double init_one(int i, int j) override
  {
    const int ntypes = this->atom->ntypes;
    if (this->setflag[i][j] == 0 && !(this->setflag[i][i] && this->setflag[j][j]))
      fail(text(style, ": pair coefficients for types ", i, " ", j, " are not set"));
    if ((int) maxrad.size() <= ntypes) maxrad = max_radius_per_type(this->lmp);
    if ((int) active.size() <= ntypes) active.assign(ntypes + 1, std::vector<char>(ntypes + 1, 0));
    active[i][j] = active[j][i] = 1;
    // Largest centre distance at which two atoms of these types can interact.
    double cut = maxrad[i] + maxrad[j] + epd::pair_cutoff_gap(maxrad[i], maxrad[j], cutoff_factor);
    // A type without atoms (yet) must not make the neighbor cut-off vanish.
    if (cut <= 0.0) cut = gap_floor;
    Host::cover_ghosts(this->lmp, cut);
    return cut;
  }

  // Whether init_one() was called for this type pair (under pair hybrid: the pairs this
  // sub-style is assigned to), for fix epd/integrate.
  bool acts_on_types(int itype, int jtype) const { return active[itype][jtype] != 0; }

  // Set by fix epd/integrate (reproducible yes, newton off): each atom's force summed in the
  // order of its partners' positions (epd::compute_gap_pairs).
  bool partner_order = false;

 protected:
  std::string name;                         // "epd/vdw"
  std::string style;                        // "Pair style epd/vdw" for messages
  double cutoff_factor;                     // interaction range in units of max(Ri, Rj)
  double gap_floor;                         // hmin
  std::vector<double> maxrad;               // per-type maximum radius, refreshed by init_style()
  std::vector<std::vector<char>> active;    // type pairs this style was initialised for
  std::vector<epd::PartnerForce> partner_forces;    // scratch of the partner-order sums

  [[noreturn]] void fail(const std::string &message) const
  {
    Host::fail(this->lmp, __FILE__, __LINE__, message);
  }

  virtual void allocate()
  {
    this->allocated = 1;
    const int n = this->atom->ntypes + 1;
    this->memory->create(this->setflag, n, n, "pair:setflag");
    for (int i = 0; i < n; i++)
      for (int j = 0; j < n; j++) this->setflag[i][j] = 0;
    this->memory->create(this->cutsq, n, n, "pair:cutsq");
  }

  // Parses `cutoff` and `hmin` at arg[iarg]; returns the number of words used, 0 if not one.
  int parse_gap_keyword(int narg, char **arg, int iarg)
  {
    const std::string command = "pair_style " + name;
    double *target = std::strcmp(arg[iarg], "cutoff") == 0 ? &cutoff_factor
                     : std::strcmp(arg[iarg], "hmin") == 0 ? &gap_floor
                                                           : nullptr;
    if (!target) return 0;
    *target = parse_positive<Host>(this->lmp, command, style, arg[iarg], narg, arg, iarg + 1);
    return 2;
  }

  // Parses gap keywords from arg[iarg] to the end; any other word is an error.
  void parse_gap_keywords(int narg, char **arg, int iarg)
  {
    while (iarg < narg) {
      const int used = parse_gap_keyword(narg, arg, iarg);
      if (used == 0) fail(text("Unknown pair_style ", name, " keyword: ", arg[iarg]));
      iarg += used;
    }
  }

  // Pairs I,J (with J >= I) from the coeff arguments with nextra values after them; allocates
  // on first use and returns the number of pairs.
  int coeff_types(int narg, char **arg, int nextra, int &ilo, int &ihi, int &jlo, int &jhi)
  {
    if (narg != 2 + nextra)
      fail(text("Incorrect args for pair coefficients of ", name, ": expected ", nextra,
                " value(s) after I J"));
    if (!this->allocated) allocate();
    Host::bounds(this->lmp, arg[0], this->atom->ntypes, ilo, ihi);
    Host::bounds(this->lmp, arg[1], this->atom->ntypes, jlo, jhi);
    int count = 0;
    for (int i = ilo; i <= ihi; i++)
      for (int j = std::max(jlo, i); j <= jhi; j++) count++;
    if (count == 0) fail(text("Incorrect args for pair coefficients of ", name));
    return count;
  }

  // pair_coeff I J without values: marks the pairs set.
  void coeff_without_values(int narg, char **arg)
  {
    int ilo, ihi, jlo, jhi;
    coeff_types(narg, arg, 0, ilo, ihi, jlo, jhi);
    for (int i = ilo; i <= ihi; i++)
      for (int j = std::max(jlo, i); j <= jhi; j++) this->setflag[i][j] = 1;
  }

  // Gap of a pair, and whether it is inside the cut-off (inline: it runs once per listed pair).
  bool gap_in_range(double ri, double rj, double rsq, double &r, double &gap) const
  {
    return epd::pair_in_range(ri, rj, rsq, cutoff_factor, r, gap);
  }

  // The pair loop of the styles (epd::compute_gap_pairs) on this style's half list, tallying
  // energy and virial: fpair = fn(i, j, del, rsq, r, gap, evdwl).
  template <class PairFn> void compute_pairs(int eflag, int vflag, PairFn fn)
  {
    begin_tallies(eflag, vflag);
    auto *atom = this->atom;
    auto *list = this->list;
    const int nlocal = atom->nlocal;
    const int newton_pair = this->force->newton_pair;
    const epd::HalfListView half{list->inum, list->ilist, list->numneigh, list->firstneigh,
                                 NEIGHMASK};
    const epd::PairAtomsView atoms{atom->x,          atom->f,       atom->radius,   nlocal,
                                   newton_pair != 0, partner_order, &partner_forces};
    epd::compute_gap_pairs(half, atoms, cutoff_factor, this->evflag != 0, fn,
                           [&](int i, int j, double evdwl, double fpair, const double *del) {
                             this->ev_tally(i, j, nlocal, newton_pair, evdwl, 0.0, fpair, del[0],
                                            del[1], del[2]);
                           });
    if (this->vflag_fdotr) this->virial_fdotr_compute();
  }

  // ev_init of LAMMPS, spelt with what both hosts have.
  void begin_tallies(int eflag, int vflag)
  {
    if (eflag || vflag)
      this->ev_setup(eflag, vflag);
    else
      this->ev_unset();
  }

  // A conservative surface force of the core (PairVanDerWaals, PairDoubleLayer: force_over_r and
  // energy of radii and gap): the pair loop and the tallied energy (shifted to zero at the
  // cut-off with pair_modify shift yes). law_of(itype, jtype) returns the evaluator of a type
  // pair.
  template <class LawOf> void compute_surface_force(int eflag, int vflag, LawOf law_of)
  {
    const int *type = this->atom->type;
    auto law_of_atoms = [&](int i, int j) { return law_of(type[i], type[j]); };
    compute_pairs(eflag, vflag,
                  epd::surface_force_pair(law_of_atoms, this->atom->radius, cutoff_factor,
                                          eflag != 0, this->offset_flag != 0));
  }

  template <class Law>
  double single_surface_force(int i, int j, double rsq, const Law &law, double &fforce) const
  {
    fforce = 0.0;
    const double *radius = this->atom->radius;
    double r, gap;
    if (!gap_in_range(radius[i], radius[j], rsq, r, gap)) return 0.0;
    fforce = law.force_over_r(radius[i], radius[j], gap, r);
    return epd::shifted_surface_energy(law, radius[i], radius[j], gap, cutoff_factor,
                                       this->offset_flag != 0);
  }

  // Restart files: settings, then setflag and the per-pair parameters of each I <= J.
  void write_restart_all(FILE *fp)
  {
    write_restart_settings_all(fp);
    for (int i = 1; i <= this->atom->ntypes; i++)
      for (int j = i; j <= this->atom->ntypes; j++) {
        restart_write(fp, this->setflag[i][j]);
        if (this->setflag[i][j]) write_pair_restart(fp, i, j);
      }
  }

  void read_restart_all(FILE *fp)
  {
    read_restart_settings_all(fp);
    allocate();
    for (int i = 1; i <= this->atom->ntypes; i++)
      for (int j = i; j <= this->atom->ntypes; j++) {
        restart_read(fp, this->setflag[i][j]);
        if (this->setflag[i][j]) read_pair_restart(fp, i, j);
      }
  }

  void write_restart_settings_all(FILE *fp)
  {
    restart_write(fp, cutoff_factor);
    restart_write(fp, gap_floor);
    restart_write(fp, this->offset_flag);
    restart_write(fp, this->mix_flag);
    write_style_settings(fp);
  }

  void read_restart_settings_all(FILE *fp)
  {
    restart_read(fp, cutoff_factor);
    restart_read(fp, gap_floor);
    restart_read(fp, this->offset_flag);
    restart_read(fp, this->mix_flag);
    read_style_settings(fp);
  }

  // A value in a restart file: written by rank 0, or read there and sent to all ranks.
  template <class T> void restart_write(FILE *fp, const T &value) const
  {
    fwrite(&value, sizeof(T), 1, fp);
  }

  template <class T> void restart_read(FILE *fp, T &value)
  {
    if (this->comm->me == 0 && fread(&value, sizeof(T), 1, fp) != 1)
      fail(text(style, ": unexpected end of the restart file"));
    MPI_Bcast(&value, (int) sizeof(T), MPI_BYTE, 0, this->world);
  }

  // Per-pair parameters in restart files (after setflag), and style settings, of derived styles.
  virtual void write_pair_restart(FILE *, int, int) {}
  virtual void read_pair_restart(FILE *, int, int) {}
  virtual void write_style_settings(FILE *) {}
  virtual void read_style_settings(FILE *) {}
};

}    // namespace epd_host

#endif
