/* fix epd/integrate on every host, as a template over the host's Fix, its host API
   (epd_host_api.h) and its EPD styles (IntegrateStyles): the thin adapter of the core's
   epd::Integrator (src-plugin/core/epd_integrate.h). It parses the command, keeps the per-atom
   state with its exchange and restart, communicates for the core (epd::Host), changes the time
   step, writes the deposition log and the outputs. The host's concrete class (FixEPDIntegrate
   on LAMMPS, LigEPD::FixIntegrate on LIGGGHTS) adds what differs in signature: the ghost
   communication overrides. The including header includes the host's atom.h, comm.h, domain.h,
   error.h, fix.h, force.h, group.h, memory.h, neigh_list.h, neighbor.h and update.h first: some
   of their names are looked up where this template is defined. */

#ifndef EPD_INTEGRATE_FIX_H
#define EPD_INTEGRATE_FIX_H

#include "epd_host_checks.h"
#include "epd_integrate.h"
#include "epd_integrate_args.h"

#include <cmath>
#include <cstdint>
#include <cstdio>
#include <cstring>
#include <mpi.h>
#include <string>
#include <vector>

namespace LAMMPS_NS {
class NeighList;
}

namespace epd_host {

// The host's EPD styles that fix epd/integrate reads.
template <class FieldFix, class LubricatePair, class VdWPair, class YukawaPair>
struct IntegrateStyles {
  using Field = FieldFix;
  using Lubricate = LubricatePair;
  using VdW = VdWPair;
  using Yukawa = YukawaPair;
  using NeighList = LAMMPS_NS::NeighList;
};

template <class HostFix, class Api, class Styles> class IntegrateFix : public HostFix {
 public:
  using LMP = typename Api::LMP;
  using Field = typename Styles::Field;
  using NeighList = typename Styles::NeighList;
  static constexpr int NPREV = epd::StepHistory::size;
  // deposition time, what it touched, history, steps at rest
  static constexpr int NPERATOM = 3 + NPREV;
  // Atom::add_callback's kinds on both hosts (LAMMPS's Atom::GROW, RESTART).
  static constexpr int GROW_CALLBACK = 0, RESTART_CALLBACK = 1;

  IntegrateFix(LMP *lmp, int narg, char **arg) : HostFix(lmp, narg, arg), host(this)
  {
    this->time_integrate = 1;
    this->scalar_flag = 1;
    this->extscalar = 0;
    this->vector_flag = 1;
    this->size_vector = 13;
    this->extvector = 0;
    this->global_freq = 1;
    this->peratom_flag = 1;
    this->size_peratom_cols = 0;
    this->peratom_freq = 1;
    this->restart_peratom = 1;
    this->restart_global = 1;
    this->comm_forward = 6;
    this->nevery = 1;

    parse_integrate_args<Api>(lmp, narg, arg, core.settings, args);
    require_si_and_spheres<Api>(lmp, kIntegrateStyle);

    IntegrateFix::grow_arrays(this->atom->nmax);
    this->atom->add_callback(GROW_CALLBACK);
    this->atom->add_callback(RESTART_CALLBACK);
    for (int i = 0; i < this->atom->nlocal; i++) IntegrateFix::set_arrays(i);

    if (this->comm->me == 0 && args.log_name != "none") {
      log_fp = open_deposition_log(args.log_name);
      if (!log_fp)
        this->error->one(
            __FILE__, __LINE__,
            text(kIntegrateStyle, " cannot open deposition log ", args.log_name).c_str());
    }
  }

  ~IntegrateFix() override
  {
    if (log_fp) std::fclose(log_fp);
    this->atom->delete_callback(this->id, GROW_CALLBACK);
    this->atom->delete_callback(this->id, RESTART_CALLBACK);
    this->memory->destroy(deposit_time);
    this->memory->destroy(touched);
    this->memory->destroy(history);
    this->memory->destroy(rest_steps);
  }

  int setmask() override
  {
    return LAMMPS_NS::FixConst::INITIAL_INTEGRATE | LAMMPS_NS::FixConst::END_OF_STEP;
  }

  void init() override
  {
    LMP *lmp = this->lmp;
    auto *atom = this->atom;
    const char *const style = kIntegrateStyle;
    require_si_and_spheres<Api>(lmp, style);
    auto fields = Api::fixes_of_style(lmp, "epd/field");
    if (fields.size() != 1)
      Api::fail(lmp, __FILE__, __LINE__,
                text(style, " requires exactly one fix epd/field (found ", fields.size(), ")"));
    field = dynamic_cast<Field *>(fields[0]);

    int missing = 0;
    for (int i = 0; i < atom->nlocal; i++)
      if ((atom->mask[i] & this->groupbit) && !(atom->mask[i] & field->groupbit)) missing = 1;
    int any_missing = 0;
    MPI_Allreduce(&missing, &any_missing, 1, MPI_INT, MPI_MAX, this->world);
    if (any_missing)
      Api::fail(lmp, __FILE__, __LINE__,
                text(style, ": every atom of group ", this->group->names[this->igroup],
                     " must be in the group of fix epd/field ", field->id));

    require_extended_particles<Api>(lmp, style,
                                    [&](int i) { return atom->mask[i] & this->groupbit; });

    lubricate =
        dynamic_cast<typename Styles::Lubricate *>(Api::pair_of_style(lmp, "epd/lubricate"));
    vdw = dynamic_cast<typename Styles::VdW *>(Api::pair_of_style(lmp, "epd/vdw"));
    dlayer = dynamic_cast<typename Styles::Yukawa *>(Api::pair_of_style(lmp, "epd/yukawa"));
    if (!this->comm->ghost_velocity)
      Api::fail(
          lmp, __FILE__, __LINE__,
          text(style, " requires ghost atoms store velocity: use ", Api::comm_velocity_command));

    // reproducible yes: the pair styles sum each atom's force in the order of its partners,
    // which needs every pair force on a ghost to stay there (newton off).
    const bool reproducible = core.settings.reproducible;
    if (reproducible && this->force->newton_pair)
      Api::fail(lmp, __FILE__, __LINE__,
                text(style, " reproducible yes requires newton off (the command newton off)"));
    if (lubricate) lubricate->partner_order = reproducible;
    if (vdw) vdw->partner_order = reproducible;
    if (dlayer) dlayer->partner_order = reproducible;
    if (this->force->pair) Api::request_full_list(lmp, this);
    core.settings.kT = this->force->boltz * core.settings.temperature;
    dt_next = this->update->dt;
  }

  void init_list(int, NeighList *ptr) override { list = ptr; }

  void setup(int) override;
  void initial_integrate(int) override;
  void end_of_step() override;
  void reset_dt() override {}

  double compute_scalar() override;
  double compute_vector(int) override;
  double memory_usage() override
  {
    return (double) this->atom->nmax * NPERATOM * sizeof(double) + core.memory_usage();
  }

  // per-atom state that travels with atoms and into restart files
  void grow_arrays(int nmax) override
  {
    this->memory->grow(deposit_time, nmax, "epd/integrate:deposit_time");
    this->memory->grow(touched, nmax, "epd/integrate:touched");
    this->memory->grow(history, nmax, NPREV, "epd/integrate:history");
    this->memory->grow(rest_steps, nmax, "epd/integrate:rest_steps");
    this->vector_atom = deposit_time;
  }
  void copy_arrays(int i, int j, int) override
  {
    deposit_time[j] = deposit_time[i];
    touched[j] = touched[i];
    for (int k = 0; k < NPREV; k++) history[j][k] = history[i][k];
    rest_steps[j] = rest_steps[i];
  }
  void set_arrays(int i) override
  {
    deposit_time[i] = -1.0;
    touched[i] = 0.0;
    epd::StepHistory().pack(history[i]);
    rest_steps[i] = 0.0;
  }
  int pack_exchange(int i, double *buf) override
  {
    buf[0] = deposit_time[i];
    buf[1] = touched[i];
    for (int k = 0; k < NPREV; k++) buf[2 + k] = history[i][k];
    buf[2 + NPREV] = rest_steps[i];
    return NPERATOM;
  }
  int unpack_exchange(int nlocal, double *buf) override
  {
    deposit_time[nlocal] = buf[0];
    touched[nlocal] = buf[1];
    for (int k = 0; k < NPREV; k++) history[nlocal][k] = buf[2 + k];
    rest_steps[nlocal] = buf[2 + NPREV];
    return NPERATOM;
  }
  int pack_restart(int i, double *buf) override
  {
    buf[0] = NPERATOM + 1;
    return pack_exchange(i, buf + 1) + 1;
  }
  void unpack_restart(int nlocal, int nth) override
  {
    double **extra = this->atom->extra;
    int m = 0;
    for (int k = 0; k < nth; k++) m += static_cast<int>(extra[nlocal][m]);
    const int stored = static_cast<int>(extra[nlocal][m]) - 1;
    if (stored == NPERATOM) {
      unpack_exchange(nlocal, &extra[nlocal][m + 1]);
    } else if (stored == NPERATOM - 1) {    // a release before sleep: no steps at rest
      double row[NPERATOM];
      std::memcpy(row, &extra[nlocal][m + 1], (NPERATOM - 1) * sizeof(double));
      row[NPERATOM - 1] = 0.0;
      unpack_exchange(nlocal, row);
    } else {
      // (error->one: a rank may hold no atom of the file)
      this->error->one(__FILE__, __LINE__,
                       text(kIntegrateStyle, ": the restart file holds ", stored,
                            " values per atom, this release ", NPERATOM,
                            " (written by another release)")
                           .c_str());
    }
  }
  int size_restart(int) override { return NPERATOM + 1; }
  int maxsize_restart() override { return NPERATOM + 1; }
  // global state of the run: the step cap after a retaken step
  void write_restart(FILE *fp) override
  {
    if (this->comm->me != 0) return;
    const double list[1] = {core.retake_step_cap()};
    const int size = (int) sizeof(list);
    std::fwrite(&size, sizeof(int), 1, fp);
    std::fwrite(list, sizeof(double), 1, fp);
  }
  void restart(char *buf) override
  {
    double cap;
    std::memcpy(&cap, buf, sizeof(double));
    core.restore_retake_step_cap(cap);
  }

 protected:
  // Ghost communication of the core's arrays (the host's overrides call these): the owners' rows
  // (or atom states) to their ghosts. Returns the doubles it packed.
  int pack_ghost_rows(int n, const int *sendlist, double *buf) const;
  void unpack_ghost_rows(int n, int first, const double *buf);
  // Doubles per atom of the current exchange.
  int ghost_width() const { return comm_flags ? 1 : comm_width; }

 private:
  epd::Integrator core;
  IntegrateArgs args;
  std::FILE *log_fp = nullptr;

  Field *field = nullptr;
  typename Styles::Lubricate *lubricate = nullptr;
  typename Styles::VdW *vdw = nullptr;
  typename Styles::Yukawa *dlayer = nullptr;    // double layer: a surface force like vdW
  NeighList *list = nullptr;

  // per-atom persistent state (exchanged with atoms and kept in restarts)
  double *deposit_time = nullptr;    // -1 until deposited (the per-atom vector output)
  double *touched = nullptr;         // what it deposited on: atom ID > 0, -1-face for an electrode
  double **history = nullptr;        // epd::StepHistory rows
  double *rest_steps = nullptr;      // steps in a row at rest (sleep; >= sleep_steps: asleep)

  // What the core sees of the run (bind_laws(), at setup); atoms are rebound before each call.
  epd::ElectrodeField electrodes;
  epd::Interactions interactions;

  // The core's communication: ghost exchange of flat per-atom arrays or of the atom states,
  // reductions over the host's world.
  class CoreHost : public epd::Host {
   public:
    explicit CoreHost(IntegrateFix *f) : fix(f) {}
    void forward(double *values, int width) override
    {
      fix->comm_flags = nullptr;
      fix->comm_flat = values;
      fix->comm_width = width;
      Api::forward_comm(fix->lmp, fix, width);
    }
    void forward_flags(unsigned char *flags) override
    {
      fix->comm_flags = flags;
      Api::forward_comm(fix->lmp, fix, 1);
      fix->comm_flags = nullptr;
    }
    void sum(double *values, int count) override { reduce(values, count, MPI_SUM); }
    void sum_integers(std::int64_t *values, int count) override
    {
      if (fix->comm->nprocs > 1)
        MPI_Allreduce(MPI_IN_PLACE, values, count, MPI_INT64_T, MPI_SUM, fix->world);
    }
    size_t gather(const std::vector<double> &mine, std::vector<double> &all) override
    {
      const int nprocs = fix->comm->nprocs;
      if (nprocs == 1) {
        all = mine;
        return 0;
      }
      counts.resize(nprocs);
      offsets.resize(nprocs);
      int count = (int) mine.size();
      MPI_Allgather(&count, 1, MPI_INT, counts.data(), 1, MPI_INT, fix->world);
      int total = 0;
      for (int r = 0; r < nprocs; r++) offsets[r] = total, total += counts[r];
      all.resize(total);
      MPI_Allgatherv(mine.data(), count, MPI_DOUBLE, all.data(), counts.data(), offsets.data(),
                     MPI_DOUBLE, fix->world);
      return (size_t) offsets[fix->comm->me];
    }
    void min(double *values, int count) override { reduce(values, count, MPI_MIN); }
    void max(double *values, int count) override { reduce(values, count, MPI_MAX); }
    void stop_at_lowest(epd::tag_t mine, const std::string &message) override
    {
      epd_host::stop_at_lowest<Api>(fix->lmp, mine, message);
    }

   private:
    IntegrateFix *fix;
    std::vector<int> counts, offsets;    // gather: per rank
    // (on one rank the identity: several reductions per solver iteration)
    void reduce(double *values, int count, MPI_Op op)
    {
      if (fix->comm->nprocs > 1)
        MPI_Allreduce(MPI_IN_PLACE, values, count, MPI_DOUBLE, op, fix->world);
    }
  };
  CoreHost host;
  int comm_width = 3;
  double *comm_flat = nullptr;
  unsigned char *comm_flags = nullptr;    // non-null: the forward exchange carries atom states

  double dt_next = 0.0;

  void bind();
  void bind_laws();
  void apply_dt(double dt)
  {
    dt_next = dt;
    if (dt == this->update->dt) return;
    Api::change_dt(this->lmp, dt);
  }
  int record_events(const std::vector<epd::DepositionEvent> &events)    // the global count
  {
    return record_deposition_events(this->world, events, log_fp);
  }
  double count_resting();
  double count_asleep();
};

}    // namespace epd_host

#include "epd_integrate_fix_impl.h"

#endif
