// Local sub-steps of small isolated groups (epd_group_substeps.h): the serial scene of one group
// and its sub-step loop, and the integrator's search for groups and their advance.

#include "epd_group_substeps.h"

#include "epd_brownian.h"

#include <algorithm>
#include <cmath>

namespace epd {

void GroupSubsteps::clear()
{
  for (std::vector<double> *a :
       {&x0_, &x_, &v_, &f_, &fconst_, &radius_, &rmass_, &deposit_time_, &touched_, &history_})
    a->clear();
  member_.clear();
  tag_.clear();
  type_.clear();
  mask_.clear();
}

void GroupSubsteps::add_atom(const double x[3], const double v[3], const double f[3], double radius,
                             double rmass, int type, tag_t tag, Role role, const double *history)
{
  const bool member = role == MEMBER;
  member_.push_back(member ? 1 : 0);
  for (int d = 0; d < 3; d++) {
    x0_.push_back(x[d]);
    x_.push_back(x[d]);
    v_.push_back(role == FIXED ? 0.0 : v[d]);
    fconst_.push_back(member ? f[d] : 0.0);
    f_.push_back(0.0);
  }
  radius_.push_back(radius);
  rmass_.push_back(rmass);
  type_.push_back(type);
  mask_.push_back(role == MOVING ? 0 : 1);    // outside the group: prescribed
  tag_.push_back(tag);
  // A fixed partner is deposited: deposit freeze makes it frozen.
  deposit_time_.push_back(role == FIXED ? 0.0 : -1.0);
  touched_.push_back(0.0);
  for (int k = 0; k < StepHistory::size; k++)
    history_.push_back(member && history ? history[k] : 0.0);
}

void GroupSubsteps::displacement(int k, double dx[3]) const
{
  for (int d = 0; d < 3; d++) dx[d] = x_[3 * (size_t) k + d] - x0_[3 * (size_t) k + d];
}

void GroupSubsteps::add_surface_forces(std::vector<double> &f, double sign) const
{
  const Interactions &laws = *laws_;
  if (!laws.vdw_on && !laws.dlayer_on) return;
  const int n = size();
  for (int i = 0; i < n; i++) {
    if (!member_[i]) continue;    // a partner's force is not used
    for (int j = 0; j < n; j++) {
      if (j == i) continue;
      const TypePairLaws &law = laws.at(type_[i], type_[j]);
      const double ri = radius_[i], rj = radius_[j];
      const PairGeometry g = pair_geometry(&x_[3 * (size_t) i], &x_[3 * (size_t) j], ri, rj);
      if (g.r == 0.0) continue;
      double fpair = 0.0;
      if (laws.vdw_on && law.attracts && law.vdw.acts(ri, rj, g.gap))
        fpair += law.vdw.force_over_r(ri, rj, g.gap, g.r);
      if (laws.dlayer_on && law.repels && law.dlayer.acts(ri, rj, g.gap))
        fpair += law.dlayer.force_over_r(ri, rj, g.gap, g.r);
      for (int d = 0; d < 3; d++) f[3 * (size_t) i + d] += sign * fpair * g.del[d];
    }
  }
}

// Views of the scene for the serial integrator.
void GroupSubsteps::bind(const IntegrateSettings &settings, const ElectrodeField &field,
                         double skin)
{
  const SceneView scene =
      views_.bind(x_, v_, f_, history_, radius_, rmass_, type_, mask_, tag_, skin);
  core_.settings = settings;
  core_.bind(scene, {deposit_time_.data(), touched_.data(), views_.history()}, field, *laws_,
             host_);
}

long GroupSubsteps::integrate(const IntegrateSettings &global, const ElectrodeField &field,
                              const Interactions &laws, double skin, double dt, double t_start,
                              std::uint64_t step, std::vector<DepositionEvent> &events)
{
  laws_ = &laws;
  host_.failure.clear();
  IntegrateSettings settings = global;
  settings.group_size = 1;    // no nested groups (lone atoms within the group still sub-step)
  settings.dtmax = dt;
  // The host's force minus the surface forces of the group's pairs: what is held constant.
  add_surface_forces(fconst_, -1.0);
  auto forces = [&]() {
    f_ = fconst_;
    add_surface_forces(f_, 1.0);
  };
  forces();
  bind(settings, field, skin);
  core_.assemble_start();
  double h = core_.choose_step(true);
  double t = 0.0;
  long count = 0;
  const long most = 10000000;
  while (t < dt && count < most && host_.failure.empty()) {
    if (t + h > dt || dt - (t + h) < 1e-12 * dt) h = dt - t;
    core_.advance(h, t_start + t, substep_key(step, count), events);
    count++;
    t += h;
    if (!(t < dt)) break;
    for (int i = 0; i < size(); i++)    // moving partners at their velocity
      if (!mask_[i])
        for (int d = 0; d < 3; d++)
          x_[3 * (size_t) i + d] = x0_[3 * (size_t) i + d] + t * v_[3 * (size_t) i + d];
    forces();
    bind(settings, field, skin);
    core_.assemble_start();
    h = core_.choose_step(false);
    core_.remember_step();
  }
  return count;
}

/* ----------------------------------------------------------------------------------------------
   The integrator's groups: connected components of free local atoms through their near pairs,
   of 2 to group_size members, whose free neighbours are all local (a component that reaches a
   ghost is left to the global step, so that a group always lies on one rank). A member may move
   more than half the skin within the step (a capture closes a gap at many times the terminal
   speed): the group keeps clear of every other atom of the host's list (force cut-offs plus the
   skin) by the sum of its internal gaps, which bounds how far a capture carries a member: the
   atoms of the host's list within that margin are the partners that its sub-steps see,
   deposited (fixed) ones, and free ones outside the group as moving at their velocity at the
   step's start (prescribed: the global step moves them). Members are marked lone[i] = 2 (excluded
from the global step and its bounds as lone atoms are) and listed in group_atoms, group by group.
------------------------------------------------------------------------------------------------- */

void Integrator::find_groups()
{
  group_first.clear();
  group_atoms.clear();
  partner_first.clear();
  partner_atoms.clear();
  const NeighborView &list = scene.neighbors;
  if (!settings.substep || !settings.adapt || !settings.freeze || settings.group_size < 2 ||
      settings.temperature > 0.0 || !list.ilist)
    return;
  const int nlocal = scene.nlocal;
  double **x = scene.x;
  const double *radius = scene.radius;
  // The row of each local atom in the host's list, and the group search that reached it (-1:
  // none).
  std::vector<int> &row = group_scratch;
  row.assign(2 * (size_t) nlocal, -1);
  for (int ii = 0; ii < list.inum; ii++)
    if (list.ilist[ii] < nlocal) row[list.ilist[ii]] = ii;
  int *seen = row.data() + nlocal;
  std::vector<int> members;
  for (int start = 0; start < nlocal; start++) {
    if (!is_free(status[start]) || lone[start] || seen[start] >= 0 || row[start] < 0) continue;
    members.clear();
    members.push_back(start);
    seen[start] = start;
    bool isolated = true;
    double margin = 0.0;    // sum of the internal gaps
    for (size_t m = 0; m < members.size() && isolated; m++) {
      const int i = members[m];
      for (int k = near_first[i]; k < near_first[i] + near_count[i] && isolated; k++) {
        const int j = near[k].j;
        if (is_frozen(status[j]) && is_deposited(status[j])) continue;
        if (!is_free(status[j]) || j >= nlocal || lone[j] || row[j] < 0 ||
            (seen[j] >= 0 && seen[j] != start)) {
          isolated = false;
          break;
        }
        if (scene.tag[i] < scene.tag[j])
          margin += std::max(0.0, pair_geometry(x[i], x[j], radius[i], radius[j]).gap);
        if (seen[j] == start) continue;
        seen[j] = start;
        members.push_back(j);
        if ((int) members.size() > settings.group_size) isolated = false;
      }
    }
    if (!isolated || members.size() < 2) continue;
    // The partners: every other atom within the margin.
    const size_t npartners = partner_atoms.size();
    for (size_t m = 0; m < members.size() && isolated; m++) {
      const int i = members[m], ii = row[i];
      const int *jlist = list.firstneigh[ii];
      for (int jj = 0; jj < list.numneigh[ii]; jj++) {
        const int j = jlist[jj] & list.mask;
        if (j < nlocal && seen[j] == start) continue;
        const PairGeometry g = pair_geometry(x[i], x[j], radius[i], radius[j]);
        if (!within_reach(i, j, g.gap - scene.skin - margin)) continue;
        if (std::find(partner_atoms.begin() + npartners, partner_atoms.end(), j) ==
            partner_atoms.end())
          partner_atoms.push_back(j);
      }
    }
    if (!isolated) {
      partner_atoms.resize(npartners);
      continue;
    }
    group_first.push_back((int) group_atoms.size());
    partner_first.push_back((int) npartners);
    for (int i : members) {
      lone[i] = 2;
      group_atoms.push_back(i);
    }
  }
  if (group_atoms.empty()) return;
  group_first.push_back((int) group_atoms.size());
  partner_first.push_back((int) partner_atoms.size());
}

// Each group over the step with its own sub-steps (GroupSubsteps): new velocities and
// displacements of its members, and their deposition events.
void Integrator::advance_groups(double dt, double t_start, std::vector<DepositionEvent> &events)
{
  double **x = scene.x;
  const int ngroups = group_first.empty() ? 0 : (int) group_first.size() - 1;
  GroupSubsteps group;
  std::vector<int> order;
  std::string failure;
  tag_t failed = 0;
  double count = 0.0;
  for (int g = 0; g < ngroups; g++) {
    group.clear();
    order.clear();
    auto add = [&](int i, GroupSubsteps::Role role) {
      group.add_atom(x[i], scene.v[i], scene.f[i], scene.radius[i], scene.rmass[i], scene.type[i],
                     scene.tag[i], role, i < scene.nlocal ? rec.history[i] : nullptr);
      order.push_back(i);
    };
    for (int m = group_first[g]; m < group_first[g + 1]; m++)
      add(group_atoms[m], GroupSubsteps::MEMBER);
    const int nmembers = (int) order.size();
    for (int m = partner_first[g]; m < partner_first[g + 1]; m++) {
      const int j = partner_atoms[m];
      const bool fixed = is_frozen(status[j]) && is_deposited(status[j]);
      add(j, fixed ? GroupSubsteps::FIXED : GroupSubsteps::MOVING);
    }
    count += (double) group.integrate(settings, *field, *laws, scene.skin, dt, t_start, step_number,
                                      events);
    if (!group.failure().empty() && failed == 0) {
      failed = scene.tag[order[0]];
      failure = group.failure();
    }
    for (int k = 0; k < nmembers; k++) {
      const int i = order[k];
      group.displacement(k, disp[i]);
      for (int d = 0; d < 3; d++) vnew[i][d] = group.velocity(k)[d];
      if (group.deposit_time(k) >= 0.0 && rec.deposit_time[i] < 0.0) {
        rec.deposit_time[i] = group.deposit_time(k);
        rec.touched[i] = group.touched(k);
      }
    }
  }
  host->stop_at_lowest(failed, failure);    // collective: every rank calls it
  host->sum(&count, 1);
  substeps_last += count;
}

}    // namespace epd
