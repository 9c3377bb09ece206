/* Local sub-steps of a small isolated group of free atoms, host-independent (fix epd/integrate,
   deposit freeze): the lone sub-steps (epd_lone_approach.h) extended from one atom to a few.

   A group is a connected component of free atoms, linked by the near pairs of the step (pairs
   within reach of any interaction, with the margin of the neighbour skin), whose other partners
   within reach are all deposited (frozen) atoms. Over a global step nothing outside the group
   reaches it and nothing it does reaches another free atom, so its members' final approaches to
   the electrode or the deposit and their captures of each other are integrated here, with
   sub-steps of their own and their forces re-evaluated at each one, while the bulk takes the
   global step (individual or block time steps as in N-body codes).

   The sub-steps are those of the global step: a serial instance of epd::Integrator over a scene
   of the members and their deposited partners, with its own adaptive step (the same bounds, the
   same two-pass exponential step and coupled solve, contacts and captures). Between sub-steps
   the van der Waals and double-layer forces of the scene's pairs are re-evaluated; the rest of
   each member's explicit force (field, gravity, the host's other fixes) is held at its value at
   the global step's start, as for a lone atom. Deposition events inside a sub-step keep their
   located times. A group must lie on one rank with every free partner a local atom (the caller
   checks); everything here is serial. */

#ifndef EPD_GROUP_SUBSTEPS_H
#define EPD_GROUP_SUBSTEPS_H

#include "epd_integrate.h"
#include "epd_serial_views.h"

#include <string>
#include <vector>

namespace epd {

class GroupSubsteps {
 public:
  // What an atom of the scene is: a member (integrated here), a deposited partner (fixed), or
  // a free atom outside the group (moving at its velocity at the step's start).
  enum Role { MEMBER, FIXED, MOVING };
  // A new scene (the arrays keep their capacity).
  void clear();
  // Adds an atom of the host. The explicit force of a member is the host's at the step's start,
  // the surface forces of the partners included (integrate() splits them off).
  void add_atom(const double x[3], const double v[3], const double f[3], double radius,
                double rmass, int type, tag_t tag, Role role, const double *history);
  int size() const { return (int) radius_.size(); }

  // Integrates the members over dt from t_start (key: the global step number), with the
  // settings of the global step (no nested groups) and the host's neighbour skin. Appends the
  // deposition events to `events`. Returns the number of sub-steps; failure() names an error of the
  // serial integrator.
  long integrate(const IntegrateSettings &global, const ElectrodeField &field,
                 const Interactions &laws, double skin, double dt, double t_start,
                 std::uint64_t step, std::vector<DepositionEvent> &events);
  const std::string &failure() const { return host_.failure; }

  // Results of atom k (in the order added): displacement, new velocity, deposition.
  void displacement(int k, double dx[3]) const;
  const double *velocity(int k) const { return &v_[3 * (size_t) k]; }
  double deposit_time(int k) const { return deposit_time_[k]; }
  double touched(int k) const { return touched_[k]; }

 private:
  LocalHost host_;
  Integrator core_;
  std::vector<double> x0_, x_, v_, f_, fconst_, radius_, rmass_, deposit_time_, touched_, history_;
  std::vector<tag_t> tag_;
  std::vector<unsigned char> member_;
  std::vector<int> type_, mask_;
  SerialViews views_;
  const Interactions *laws_ = nullptr;

  // Adds the van der Waals and double-layer forces of every pair of the scene to f (sign -1:
  // subtracts them).
  void add_surface_forces(std::vector<double> &f, double sign) const;
  void bind(const IntegrateSettings &settings, const ElectrodeField &field, double skin);
};

}    // namespace epd

#endif
