// The Krylov part of epd::StepSolver: the KKT operator, preconditioned MINRES with its fused
// dot products, and the ghost entries of the solve (periodic images read their owners).

#include "epd_step_solver.h"

#include <algorithm>
#include <cmath>

namespace epd {

void StepSolver::resize(KVec &k, int natoms) const
{
  k.v.resize(3 * (size_t) natoms);
  k.l.resize((friction > 0.0 ? 3 : 1) * contacts_->size());
}

double StepSolver::memory_usage() const
{
  double bytes = (double) (system_.capacity() + active_.capacity() + held_.capacity() +
                           rebounded_.capacity()) *
                 sizeof(int);
  bytes += (double) (in_system_.capacity() + solved_.capacity());
  bytes += (double) images_.capacity() * sizeof(Image) + slots_.capacity() * sizeof(int);
  for (const std::vector<double> *a : {&gain_, &precond_, &member_, &geff_, &vel_, &disp_})
    bytes += (double) a->capacity() * sizeof(double);
  for (const KVec *k : {&x_, &b_, &r1_, &r2_, &y_, &w_, &w1_, &w2_, &vk_})
    bytes += (double) (k->v.capacity() + k->l.capacity()) * sizeof(double);
  return bytes + direct_memory_usage();
}

void StepSolver::add_contacts(int k, const KVec &a, const KVec &b)
{
  for (int c : active_)
    if (!(*contacts_)[contact_of(c)].mirror) add_term(k, a.l[c] * b.l[c]);
}

void StepSolver::reduce_dots(SolverHost &host, int count, double *out)
{
  Dots &dots = dots_;
  if (reproducible) {
    std::int64_t words[Dots::kMax * ExactSum::kWords];
    for (int k = 0; k < count; k++) dots.exact[k].pack(words + k * ExactSum::kWords);
    host.sum_integers(words, count * ExactSum::kWords);
    for (int k = 0; k < count; k++) {
      dots.exact[k].unpack(words + k * ExactSum::kWords);
      out[k] = dots.exact[k].value();
    }
    return;
  }
  for (int k = 0; k < count; k++) out[k] = dots.plain[k];
  host.sum(out, count);
}

// out = [K v - J^T lambda ; -J v] over the system atoms and active contacts.
void StepSolver::apply(SolverHost &host, KVec &in, KVec &out)
{
  to_ghosts(host, in.v.data(), 3);
  for (int i : system_) (*steps_)[i].apply_inverse_gain(&in.v[3 * i], &out.v[3 * i]);
  for (const Coupling &c : *couplings_) {
    const double *p = &in.v[3 * c.j];
    const double bpn = c.beta * (c.n[0] * p[0] + c.n[1] * p[1] + c.n[2] * p[2]);
    double *o = &out.v[3 * c.i];
    for (int d = 0; d < 3; d++) o[d] -= bpn * c.n[d];
  }
  const int ncontacts = (int) contacts_->size();
  for (int k : active_) {
    const Contact &c = (*contacts_)[contact_of(k)];
    // the row's direction: the normal, or a tangent of a sticking contact
    const double *dir = (k < ncontacts) ? c.n : c.t[(k - ncontacts) % 2];
    const double *vi = &in.v[3 * c.i];
    double jv = dir[0] * vi[0] + dir[1] * vi[1] + dir[2] * vi[2];
    if (c.kind == ContactKind::Pair) {
      const double *vj = &in.v[3 * c.j];
      jv -= dir[0] * vj[0] + dir[1] * vj[1] + dir[2] * vj[2];
    }
    for (int d = 0; d < 3; d++) out.v[3 * c.i + d] -= in.l[k] * dir[d];
    out.l[k] = -jv;
  }
}

// Preconditioned MINRES (Paige & Saunders 1975) on the symmetric indefinite KKT system, from
// the first guess in x_ (right-hand side in b_). Only the entries of system atoms and active
// contacts are ever read: the vectors are updated there alone (O(system) per iteration, not
// O(atoms)), each update in the pass that first reads its result. An iteration's two dot
// products depend on each other (beta needs the vector that alfa updates): two reductions.
void StepSolver::minres(SolverHost &host)
{
  const std::vector<ExponentialStep> &steps = *steps_;
  KVec &r = r1_;
  apply(host, x_, y_);
  // The norms of b and of the first residual (preconditioned) in one reduction.
  start_dots(2);
  for (int i : system_) {
    double *ri = &r.v[3 * i], mb[3], mr[3];
    for (int d = 0; d < 3; d++) ri[d] = b_.v[3 * i + d] - y_.v[3 * i + d];
    steps[i].apply_gain(&b_.v[3 * i], mb);
    add_atom(0, &b_.v[3 * i], mb);
    steps[i].apply_gain(ri, mr);
    add_atom(1, ri, mr);
    for (int d = 0; d < 3; d++) y_.v[3 * i + d] = mr[d];
  }
  for (int k : active_) {
    r.l[k] = b_.l[k] - y_.l[k];
    y_.l[k] = r.l[k] * precond_[k];
  }
  // (the contacts' terms after the atoms', as in every dot product here)
  for (int c : active_)
    if (!(*contacts_)[contact_of(c)].mirror) {
      add_term(0, b_.l[c] * (b_.l[c] * precond_[c]));
      add_term(1, r.l[c] * y_.l[c]);
    }
  double norms[2];
  reduce_dots(host, 2, norms);
  const double bnorm = std::sqrt(std::max(norms[0], 0.0));
  double beta1 = std::sqrt(std::max(norms[1], 0.0));
  residual = (bnorm > 0.0) ? beta1 / bnorm : 0.0;
  if (!(beta1 > tol * bnorm) || beta1 == 0.0) return;

  for (int i : system_)
    for (int d = 0; d < 3; d++) {
      const int m = 3 * i + d;
      r2_.v[m] = r.v[m];
      w_.v[m] = w1_.v[m] = w2_.v[m] = 0.0 * r.v[m];    // (the signs of zero of 0 r)
      vk_.v[m] = y_.v[m] * (1.0 / beta1);
    }
  for (int k : active_) {
    r2_.l[k] = r.l[k];
    w_.l[k] = w1_.l[k] = w2_.l[k] = 0.0 * r.l[k];
    vk_.l[k] = y_.l[k] * (1.0 / beta1);
  }
  double oldb = 0.0, beta = beta1, dbar = 0.0, epsln = 0.0, phibar = beta1;
  double cs = -1.0, sn = 0.0;
  for (int itn = 1; itn <= maxiter; itn++) {
    // vk = y / beta (made by the previous pass); y = K vk - (beta / oldb) r1; alfa = vk . y
    apply(host, vk_, y_);
    const double c1 = (itn >= 2) ? -beta / oldb : 0.0;
    start_dots(1);
    for (int i : system_) {
      double *y = &y_.v[3 * i];
      if (itn >= 2)
        for (int d = 0; d < 3; d++) y[d] = y[d] + c1 * r1_.v[3 * i + d];
      add_atom(0, &vk_.v[3 * i], y);
    }
    if (itn >= 2)
      for (int k : active_) y_.l[k] = y_.l[k] + c1 * r1_.l[k];
    add_contacts(0, vk_, y_);
    double alfa;
    reduce_dots(host, 1, &alfa);

    // r1 = r2, r2 = y - (alfa / beta) r2, y = M r2; beta = sqrt(r2 . y)
    const double c2 = -alfa / beta;
    std::swap(r1_, r2_);
    std::swap(r2_, y_);
    start_dots(1);
    for (int i : system_) {
      double *r2 = &r2_.v[3 * i];
      for (int d = 0; d < 3; d++) r2[d] = r2[d] + c2 * r1_.v[3 * i + d];
      steps[i].apply_gain(r2, &y_.v[3 * i]);
      add_atom(0, r2, &y_.v[3 * i]);
    }
    for (int k : active_) {
      r2_.l[k] = r2_.l[k] + c2 * r1_.l[k];
      y_.l[k] = r2_.l[k] * precond_[k];
    }
    add_contacts(0, r2_, y_);
    double beta2;
    reduce_dots(host, 1, &beta2);
    oldb = beta;
    beta = std::sqrt(std::max(beta2, 0.0));

    const double oldeps = epsln;
    const double delta = cs * dbar + sn * alfa;
    const double gbar = sn * dbar - cs * alfa;
    epsln = sn * beta;
    dbar = -cs * beta;
    const double gamma = std::max(std::hypot(gbar, beta), 1e-300);
    cs = gbar / gamma;
    sn = beta / gamma;
    const double phi = cs * phibar;
    phibar = sn * phibar;
    const double denom = 1.0 / gamma;
    std::swap(w1_, w2_);    // w1 = w2, w2 = w
    std::swap(w2_, w_);
    // w = (vk - oldeps w1 - delta w2) / gamma, x += phi w; the next vk = y / beta
    const double next = 1.0 / beta;
    for (int i : system_)
      for (int d = 0; d < 3; d++) {
        const int m = 3 * i + d;
        w_.v[m] = (vk_.v[m] - oldeps * w1_.v[m] - delta * w2_.v[m]) * denom;
        x_.v[m] += phi * w_.v[m];
        vk_.v[m] = y_.v[m] * next;
      }
    for (int k : active_) {
      w_.l[k] = (vk_.l[k] - oldeps * w1_.l[k] - delta * w2_.l[k]) * denom;
      x_.l[k] += phi * w_.l[k];
      vk_.l[k] = y_.l[k] * next;
    }
    iterations++;
    residual = (bnorm > 0.0) ? std::fabs(phibar) / bnorm : 0.0;
    if (residual <= tol || beta == 0.0) break;
  }
}

// Returns the number of ghost partners that no local atom owns.
double StepSolver::find_images()
{
  images_.clear();
  for (const Coupling &c : *couplings_)
    if (c.j >= nlocal_) images_.push_back({c.j, -1});
  for (const Contact &c : *contacts_)
    if (c.kind == ContactKind::Pair && c.j >= nlocal_) images_.push_back({c.j, -1});
  if (images_.empty() || !tag) return (double) images_.size();
  // Each ghost once, then its owner by ID: a hash table of the ghosts' IDs (open addressing,
  // at most half full) probed once per local atom.
  std::sort(images_.begin(), images_.end(),
            [](const Image &a, const Image &b) { return a.ghost < b.ghost; });
  images_.erase(std::unique(images_.begin(), images_.end(),
                            [](const Image &a, const Image &b) { return a.ghost == b.ghost; }),
                images_.end());
  int bits = 1;
  while ((size_t) 1 << bits < 2 * images_.size()) bits++;
  slots_.assign((size_t) 1 << bits, -1);
  const size_t mask = slots_.size() - 1;
  auto home = [&](tag_t t) {
    return (size_t) (((std::uint64_t) t * 0x9E3779B97F4A7C15ull) >> (64 - bits));
  };
  for (int k = 0; k < (int) images_.size(); k++) {
    size_t h = home(tag[images_[k].ghost]);
    while (slots_[h] >= 0) h = (h + 1) & mask;
    slots_[h] = k;
  }
  // (IDs 0: atoms without IDs, whose owners cannot be told apart, stay exchanged)
  for (int i = 0; i < nlocal_; i++) {
    if (tag[i] <= 0) continue;
    for (size_t h = home(tag[i]); slots_[h] >= 0; h = (h + 1) & mask)
      if (tag[images_[slots_[h]].ghost] == tag[i]) images_[slots_[h]].owner = i;
  }
  double remote = 0.0;
  for (const Image &g : images_) remote += (g.owner < 0) ? 1.0 : 0.0;
  return remote;
}

// The owners' entries of `values` (width per atom) to the ghosts that are read: the host's
// exchange, or a copy from the local owners (the same values) when every rank owns its own.
void StepSolver::to_ghosts(SolverHost &host, double *values, int width)
{
  if (exchange_) {
    host.forward(values, width);
    return;
  }
  for (const Image &g : images_)
    for (int d = 0; d < width; d++) values[width * g.ghost + d] = values[width * g.owner + d];
}

}    // namespace epd
