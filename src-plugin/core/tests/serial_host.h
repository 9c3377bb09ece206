// A one-rank serial host of epd::Integrator for the core's tests (no LAMMPS): an in-memory
// scene of spheres with an O(N^2) full neighbour list, explicit forces of its own (a constant
// force per atom plus the van der Waals attraction of the scene's law), and the fix's calling
// sequence: setup, then per step advance, new forces, assembly, step choice, step history.

#ifndef EPD_TESTS_SERIAL_HOST_H
#define EPD_TESTS_SERIAL_HOST_H

#include "epd_integrate.h"
#include "epd_serial_views.h"

#include <stdexcept>
#include <string>
#include <vector>

namespace epd_test {

// One rank, no ghost atoms: exchanges and reductions are the identity; a flagged atom throws.
class SerialHost : public epd::LocalHost {
 public:
  void stop_at_lowest(epd::tag_t mine, const std::string &message) override
  {
    if (mine > 0) throw std::runtime_error(message);
  }
};

class SerialScene {
 public:
  epd::ElectrodeField field;
  epd::Interactions laws;
  epd::Integrator core;
  double skin = 10e-6;
  double time = 0.0, dt = 0.0;
  std::uint64_t step = 0;
  std::vector<epd::DepositionEvent> events;    // all events so far

  SerialScene() { laws.resize(1); }

  // Atom k (tag k + 1) at x with velocity v, radius, mass and a constant explicit force.
  void add_atom(const std::vector<double> &x, const std::vector<double> &v, double radius,
                double mass, const std::vector<double> &force)
  {
    for (int d = 0; d < 3; d++) {
      x_.push_back(x[d]);
      v_.push_back(v[d]);
      fconst_.push_back(force[d]);
      f_.push_back(0.0);
    }
    radius_.push_back(radius);
    rmass_.push_back(mass);
    tag_.push_back((epd::tag_t) radius_.size());
    deposit_time_.push_back(-1.0);
    touched_.push_back(0.0);
    history_.resize(history_.size() + epd::StepHistory::size, 0.0);
  }
  int natoms() const { return (int) radius_.size(); }
  const double *x(int i) const { return &x_[3 * i]; }
  const double *v(int i) const { return &v_[3 * i]; }
  double radius(int i) const { return radius_[i]; }
  double deposit_time(int i) const { return deposit_time_[i]; }
  double touched(int i) const { return touched_[i]; }
  // Marks atom i as deposited (at time t on `what`) before the run.
  void set_deposited(int i, double t, double what)
  {
    deposit_time_[i] = t;
    touched_[i] = what;
  }

  // The run's setup: forces, assembly, deposits at the start, the first step (dt0 if fixed).
  void setup(double dt0)
  {
    dt = dt0;
    compute_forces();
    bind();
    core.assemble_start();
    core.deposit_touching(time, events);
    core.assemble_start();
    if (core.settings.adapt) dt = core.choose_step(true);
  }

  void run_step()
  {
    step++;
    bind();
    core.advance(dt, time, step, events);
    time += dt;
    compute_forces();
    bind();
    core.assemble_start();
    if (core.settings.adapt) dt = core.choose_step(false);
    core.remember_step();
  }

 private:
  SerialHost host_;
  std::vector<double> x_, v_, f_, fconst_, radius_, rmass_, deposit_time_, touched_, history_;
  std::vector<epd::tag_t> tag_;
  std::vector<int> type_, mask_;
  epd::SerialViews views_;

  // The constant forces plus the van der Waals attraction (law of type pair 1-1), as a pair style.
  void compute_forces()
  {
    const int n = natoms();
    f_ = fconst_;
    if (!laws.vdw_on) return;
    const epd::TypePairLaws &law = laws.at(1, 1);
    for (int i = 0; i < n; i++)
      for (int j = 0; j < n; j++) {
        if (j == i || !law.attracts) continue;
        const epd::PairGeometry g = epd::pair_geometry(x(i), x(j), radius_[i], radius_[j]);
        if (!law.vdw.acts(radius_[i], radius_[j], g.gap)) continue;
        const double fpair = law.vdw.force_over_r(radius_[i], radius_[j], g.gap, g.r);
        for (int d = 0; d < 3; d++) f_[3 * i + d] += fpair * g.del[d];
      }
  }

  void bind()
  {
    const int n = natoms();
    type_.assign(n, 1);
    mask_.assign(n, 1);
    const epd::SceneView scene =
        views_.bind(x_, v_, f_, history_, radius_, rmass_, type_, mask_, tag_, skin);
    core.bind(scene, {deposit_time_.data(), touched_.data(), views_.history()}, field, laws, host_);
  }
};

}    // namespace epd_test

#endif
