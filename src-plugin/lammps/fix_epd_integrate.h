/* fix epd/integrate: stiff-stable integrator of the EPD model. Stokes drag, electrode-wall and
   pair lubrication are integrated exactly/implicitly, all other forces explicitly; optional
   adaptive step, deposition (freeze or contact) and Brownian motion. The algorithm is the
   host-independent epd::Integrator (src-plugin/core/epd_integrate.h); this adapter parses the
   command, keeps the per-atom state with its exchange and restart, communicates for the core
   (epd::Host), changes the time step, writes the deposition log and the outputs. */

#ifdef FIX_CLASS
// clang-format off
FixStyle(epd/integrate,FixEPDIntegrate);
// clang-format on
#else

#ifndef LMP_FIX_EPD_INTEGRATE_H
#define LMP_FIX_EPD_INTEGRATE_H

#include "epd_integrate.h"
#include "fix.h"

#include <cstdio>
#include <string>
#include <vector>

namespace LAMMPS_NS {

class FixEPDIntegrate : public Fix {
 public:
  FixEPDIntegrate(class LAMMPS *, int, char **);
  ~FixEPDIntegrate() override;

  int setmask() override;
  void init() override;
  void init_list(int, class NeighList *) override;
  void setup(int) override;
  void initial_integrate(int) override;
  void end_of_step() override;
  void reset_dt() override;
  double compute_scalar() override;
  double compute_vector(int) override;
  double memory_usage() override;

  void grow_arrays(int) override;
  void copy_arrays(int, int, int) override;
  void set_arrays(int) override;
  int pack_exchange(int, double *) override;
  int unpack_exchange(int, double *) override;
  int pack_restart(int, double *) override;
  void unpack_restart(int, int) override;
  int size_restart(int) override;
  int maxsize_restart() override;

  int pack_forward_comm(int, int *, double *, int, int *) override;
  void unpack_forward_comm(int, int, double *) override;
  int pack_reverse_comm(int, int, double *) override;
  void unpack_reverse_comm(int, int *, double *) override;

 private:
  epd::Integrator core;
  double max_move_user;    // max_move keyword (0: the default, see setup())
  std::string log_name;
  FILE *log_fp;

  class FixEPDField *field;
  class PairEPDLubricate *lubricate;
  class PairEPDVdW *vdw;
  class PairEPDYukawa *dlayer;    // double layer: a surface force like van der Waals
  class NeighList *list;

  // per-atom persistent state (exchanged with atoms and kept in restarts)
  double *deposit_time;    // -1 until deposited (the per-atom vector output)
  double *touched;         // what it deposited on: atom id > 0, -1-face for an electrode face
  double **history;        // epd::StepHistory rows

  // What the core sees, refreshed before each call (bind()).
  epd::ElectrodeField electrodes;
  epd::Interactions interactions;

  // The core's communication: ghost exchange of flat per-atom arrays or of the atom states,
  // reductions over MPI_COMM_WORLD.
  class Host : public epd::Host {
   public:
    explicit Host(FixEPDIntegrate *f) : fix(f) {}
    void forward(double *values, int width) override;
    void reverse_sum(double *values, int width) override;
    void sum(double *values, int count) override;
    void forward_flags(unsigned char *flags) override;
    void min(double *values, int count) override;
    void max(double *values, int count) override;
    void stop_at_lowest(epd::tag_t mine, const std::string &message) override;

   private:
    FixEPDIntegrate *fix;
  };
  Host host;
  int comm_width;
  double *comm_flat;
  unsigned char *comm_flags;    // non-null: the forward exchange carries atom states
  friend class Host;

  double dt_next;

  void bind();
  void apply_dt(double dt);
  int record_events(const std::vector<epd::DepositionEvent> &events);    // the global count
  double count_resting();
};

}    // namespace LAMMPS_NS

#endif
#endif
