/* The host-independent parts of fix epd/integrate's adapter, shared by the LAMMPS and LIGGGHTS
   hosts: the argument parser (keywords, ranges and error texts), the deposition log (gathered on
   rank 0, sorted by time then ID, written with %.17g) and the collective search of the lowest
   flagged atom. Templates over the host API of epd_host_api.h; no host header. */

#ifndef EPD_INTEGRATE_ARGS_H
#define EPD_INTEGRATE_ARGS_H

#include "epd_host_checks.h"
#include "epd_scene.h"

#include <algorithm>
#include <cmath>
#include <cstdint>
#include <cstdio>
#include <cstring>
#include <mpi.h>
#include <string>
#include <vector>

namespace epd_host {

inline const char *const kIntegrateStyle = "Fix epd/integrate";
inline const char *const kIntegrateCommand = "fix epd/integrate";

// What the adapter keeps of the arguments besides the core's settings.
struct IntegrateArgs {
  double max_move_user = 0.0;    // max_move keyword (0: the default, set at the run's setup)
  std::string log_name;          // deposition log ("none": no log)
};

// fix ID group epd/integrate keyword value ... (arg[3] on); errors name the style and keyword.
template <class Host, class LMP>
void parse_integrate_args(LMP *lmp, int narg, char **arg, epd::IntegrateSettings &set,
                          IntegrateArgs &out)
{
  const char *const style = kIntegrateStyle;
  const std::string cmd = kIntegrateCommand;
  out.log_name = std::string("deposition.") + arg[0] + ".log";
  auto fail = [&](const std::string &message) { Host::fail(lmp, __FILE__, __LINE__, message); };
  auto number = [&](const char *key, int index) {
    return parse_number<Host>(lmp, cmd, key, narg, arg, index);
  };
  auto positive = [&](const char *key, int index, bool allow_zero = false) {
    return parse_positive<Host>(lmp, cmd, style, key, narg, arg, index, allow_zero);
  };
  // A keyword with one of two words (true for the first).
  auto either = [&](const char *key, int index, const char *first, const char *second) {
    if (index >= narg)
      fail(text("Illegal ", cmd, " command: ", key, " expects ", first, " or ", second));
    if (strcmp(arg[index], first) == 0) return true;
    if (strcmp(arg[index], second) == 0) return false;
    fail(text(style, " ", key, " must be ", first, " or ", second, ", got ", arg[index]));
    return false;
  };
  auto yes_no = [&](const char *key, int index) {
    return parse_logical<Host>(lmp, cmd, style, key, narg, arg, index);
  };

  bool have_seed = false;
  int iarg = 3;
  while (iarg < narg) {
    const char *key = arg[iarg];
    if (strcmp(key, "adapt") == 0) {
      set.xfrac = number("adapt xfrac", iarg + 1);
      set.dtmin = number("adapt dtmin", iarg + 2);
      set.dtmax = number("adapt dtmax", iarg + 3);
      if (!(set.xfrac > 0.0 && set.xfrac < 1.0))
        fail(text(style, " adapt xfrac must be in (0, 1), got ", arg[iarg + 1]));
      if (!(set.dtmin > 0.0)) fail(text(style, " adapt dtmin must be > 0, got ", arg[iarg + 2]));
      if (!(set.dtmax >= set.dtmin))
        fail(text(style, " adapt dtmax must be >= dtmin, got ", arg[iarg + 3]));
      set.adapt = true;
      iarg += 4;
      continue;
    }
    if (strcmp(key, "deposit") == 0) {
      set.freeze = either(key, iarg + 1, "freeze", "contact");
    } else if (strcmp(key, "friction") == 0) {
      set.friction = positive(key, iarg + 1, true);
    } else if (strcmp(key, "hmin") == 0) {
      set.deposit_gap = positive(key, iarg + 1);
    } else if (strcmp(key, "range") == 0) {
      set.range_factor = positive(key, iarg + 1);
    } else if (strcmp(key, "temperature") == 0) {
      set.temperature = positive(key, iarg + 1, true);
    } else if (strcmp(key, "seed") == 0) {
      const double s = number(key, iarg + 1);
      if (!(s > 0.0) || s != std::floor(s))
        fail(text(style, " seed must be a positive integer, got ", arg[iarg + 1]));
      set.seed = (std::uint64_t) s;
      have_seed = true;
    } else if (strcmp(key, "log") == 0) {
      if (iarg + 1 >= narg) fail(text("Illegal ", cmd, " command: log expects a file name"));
      out.log_name = arg[iarg + 1];
    } else if (strcmp(key, "inertia") == 0) {
      set.inertia = yes_no(key, iarg + 1);
    } else if (strcmp(key, "max_move") == 0) {
      out.max_move_user = positive(key, iarg + 1);
    } else if (strcmp(key, "substep") == 0) {
      set.substep = yes_no(key, iarg + 1);
    } else if (strcmp(key, "reproducible") == 0) {
      set.reproducible = yes_no(key, iarg + 1);
    } else if (strcmp(key, "substep_group") == 0) {
      const double n = number(key, iarg + 1);
      if (!(n >= 1.0) || n != std::floor(n) || n > 1e6)
        fail(text(style, " substep_group must be an integer from 1 to 1000000, got ",
                  arg[iarg + 1]));
      set.group_size = (int) n;
    } else if (strcmp(key, "sleep") == 0) {
      const double n = number(key, iarg + 1);
      if (!(n >= 0.0) || n != std::floor(n) || n > 1e9)
        fail(text(style, " sleep must be an integer from 0 to 1000000000, got ", arg[iarg + 1]));
      set.sleep_steps = (int) n;
    } else if (strcmp(key, "capture") == 0) {
      set.catch_captures = either(key, iarg + 1, "catch", "resolve");
    } else if (strcmp(key, "solver") == 0) {
      if (iarg + 1 >= narg)
        fail(text("Illegal ", cmd, " command: solver expects auto, minres or direct"));
      const char *value = arg[iarg + 1];
      if (strcmp(value, "auto") == 0)
        set.solver = epd::IntegrateSettings::Solver::Auto;
      else if (strcmp(value, "minres") == 0)
        set.solver = epd::IntegrateSettings::Solver::Minres;
      else if (strcmp(value, "direct") == 0)
        set.solver = epd::IntegrateSettings::Solver::Direct;
      else
        fail(text(style, " solver must be auto, minres or direct, got ", value));
    } else if (strcmp(key, "cg_tol") == 0) {
      set.cg_tol = positive(key, iarg + 1);
    } else {
      fail(text("Unknown fix epd/integrate keyword: ", key));
    }
    iarg += 2;
  }
  if (set.temperature > 0.0 && !have_seed)
    fail(text(style, " temperature requires the seed keyword"));
  // A frozen particle cannot slide: friction belongs to the contacts of deposit contact (and
  // friction 0, none, is accepted with either mode).
  if (set.friction > 0.0 && set.freeze)
    fail(text(style, " friction > 0 requires deposit contact (deposit freeze fixes particles)"));
  // Brownian particles never rest (with deposit freeze, sleep has nothing to do: every deposited
  // particle is fixed).
  if (set.sleep_steps > 0 && set.temperature > 0.0)
    fail(text(style, " sleep > 0 requires temperature 0 (Brownian particles never rest)"));
}

// The deposition log: opened by rank 0 (appending), its header, and one line per event.
inline std::FILE *open_deposition_log(const std::string &name)
{
  std::FILE *fp = std::fopen(name.c_str(), "a");
  if (!fp) return nullptr;
  std::fputs("# time(s) id radius(m) x y z touched (atom id; -1..-6 electrode xlo xhi ylo yhi zlo "
             "zhi)\n",
             fp);
  std::fflush(fp);
  return fp;
}

// Collective: the events of all ranks gathered on rank 0, sorted by time then ID, written to fp
// (rank 0, if not null). Returns the global number of events.
inline int record_deposition_events(MPI_Comm world, const std::vector<epd::DepositionEvent> &events,
                                    std::FILE *fp)
{
  int me = 0, nprocs = 1;
  MPI_Comm_rank(world, &me);
  MPI_Comm_size(world, &nprocs);
  const int width = epd::DepositionEvent::size;
  int nmine = (int) events.size() * width;
  int ntotal = 0;
  MPI_Allreduce(&nmine, &ntotal, 1, MPI_INT, MPI_SUM, world);
  if (ntotal == 0) return 0;
  std::vector<double> packed(nmine);
  for (size_t k = 0; k < events.size(); k++) events[k].pack(&packed[width * k]);
  std::vector<int> counts(nprocs), displs(nprocs, 0);
  MPI_Gather(&nmine, 1, MPI_INT, counts.data(), 1, MPI_INT, 0, world);
  std::vector<double> gathered(me == 0 ? ntotal : 0);
  if (me == 0)
    for (int p = 1; p < nprocs; p++) displs[p] = displs[p - 1] + counts[p - 1];
  MPI_Gatherv(packed.data(), nmine, MPI_DOUBLE, gathered.data(), counts.data(), displs.data(),
              MPI_DOUBLE, 0, world);
  const int nevents = ntotal / width;
  if (me != 0 || !fp) return nevents;
  std::vector<epd::DepositionEvent> all;
  for (int k = 0; k < nevents; k++)
    all.push_back(epd::DepositionEvent::unpack(&gathered[width * k]));
  std::sort(all.begin(), all.end(),
            [](const epd::DepositionEvent &a, const epd::DepositionEvent &b) {
              return a.time != b.time ? a.time < b.time : a.id < b.id;
            });
  for (const epd::DepositionEvent &e : all)
    std::fprintf(fp, "%.17g %s %.17g %.17g %.17g %.17g %s\n", e.time, std::to_string(e.id).c_str(),
                 e.radius, e.x[0], e.x[1], e.x[2], std::to_string(e.touched).c_str());
  std::fflush(fp);
  return nevents;
}

// Collective: whether any rank flagged an atom (mine > 0, its ID, with two values `data`); if
// so, the lowest such ID over all ranks and its values.
inline bool lowest_flagged_atom(MPI_Comm world, epd::tag_t mine, const double data[2],
                                epd::tag_t &tag, double all[2])
{
  double local = mine > 0 ? (double) mine : HUGE_VAL, first = HUGE_VAL;
  MPI_Allreduce(&local, &first, 1, MPI_DOUBLE, MPI_MIN, world);
  if (first == HUGE_VAL) return false;
  // Its owner sends its data; the others add zeros.
  const double send[2] = {local == first ? data[0] : 0.0, local == first ? data[1] : 0.0};
  MPI_Allreduce(send, all, 2, MPI_DOUBLE, MPI_SUM, world);
  tag = (epd::tag_t) first;
  return true;
}

}    // namespace epd_host

#endif
