/* Views of a one-rank scene kept in flat per-atom arrays (no ghosts), host-independent: the row
   pointers of epd::SceneView and a full neighbour list of every pair (the integrator filters
   the pairs by reach). Used by the sub-steps of isolated groups (epd_group_substeps.h) and by
   the serial host of the core's tests; LocalHost is the identity exchange of one rank. */

#ifndef EPD_SERIAL_VIEWS_H
#define EPD_SERIAL_VIEWS_H

#include "epd_scene.h"

#include <string>
#include <vector>

namespace epd {

// One rank and no ghosts: exchanges and reductions are the identity. A flagged atom's message
// is kept (the first one) for the caller.
class LocalHost : public Host {
 public:
  std::string failure;
  void forward(double *, int) override {}
  void sum(double *, int) override {}
  void sum_integers(std::int64_t *, int) override {}
  void forward_flags(unsigned char *) override {}
  void min(double *, int) override {}
  void max(double *, int) override {}
  void stop_at_lowest(tag_t mine, const std::string &message) override
  {
    if (mine > 0 && failure.empty()) failure = message;
  }
};

class SerialViews {
 public:
  // The scene view of n = radius.size() atoms (valid while the arrays and this object are): x,
  // v, f with 3 doubles per atom, history with StepHistory::size; skin in m.
  SceneView bind(std::vector<double> &x, std::vector<double> &v, std::vector<double> &f,
                 std::vector<double> &history, const std::vector<double> &radius,
                 const std::vector<double> &rmass, const std::vector<int> &type,
                 const std::vector<int> &mask, const std::vector<tag_t> &tag, double skin)
  {
    const int n = (int) radius.size();
    auto rows = [n](double *flat, std::vector<double *> &r, int width) {
      r.resize(n);
      for (int i = 0; i < n; i++) r[i] = flat + (size_t) width * i;
    };
    rows(x.data(), x_, 3);
    rows(v.data(), v_, 3);
    rows(f.data(), f_, 3);
    rows(history.data(), history_, StepHistory::size);
    ilist_.resize(n);
    numneigh_.assign(n, n - 1);
    neigh_.clear();
    for (int i = 0; i < n; i++) {
      ilist_[i] = i;
      for (int j = 0; j < n; j++)
        if (j != i) neigh_.push_back(j);
    }
    firstneigh_.resize(n);
    for (int i = 0; i < n; i++) firstneigh_[i] = neigh_.data() + (size_t) i * (n - 1);
    SceneView scene;
    scene.nlocal = n;
    scene.x = x_.data();
    scene.v = v_.data();
    scene.f = f_.data();
    scene.radius = radius.data();
    scene.rmass = rmass.data();
    scene.type = type.data();
    scene.mask = mask.data();
    scene.tag = tag.data();
    scene.neighbors.inum = n;
    scene.neighbors.ilist = ilist_.data();
    scene.neighbors.numneigh = numneigh_.data();
    scene.neighbors.firstneigh = firstneigh_.data();
    scene.skin = skin;
    return scene;
  }
  double **history() { return history_.data(); }

 private:
  std::vector<double *> x_, v_, f_, history_;
  std::vector<int> ilist_, numneigh_, neigh_;
  std::vector<int *> firstneigh_;
};

}    // namespace epd

#endif
