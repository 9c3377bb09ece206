/* Host-independent pieces of the stiff-stable EPD integrator (fix epd/integrate).

   Each particle obeys m dv/dt = G - A v over a step, with m = m_p + m_a, A the 3x3 symmetric
   positive definite self-resistance (Stokes drag, wall lubrication, the self part of pair
   lubrication) and G the explicit force plus the lubrication coupling to neighbours, both held
   constant over the step. Its exact solution is advanced in the eigenbasis of A:
     v(dt) = v* + exp(-A dt/m) (v0 - v*),   v* = A^-1 G,
     x(dt) = x0 + v* dt + m A^-1 (I - exp(-A dt/m)) (v0 - v*).
   For a free particle (A = 6 pi mu R I, constant G) this is Eq 24 to round-off for any step. */

#ifndef EPD_INTEGRATOR_H
#define EPD_INTEGRATOR_H

#include <algorithm>
#include <cmath>
#include <cstdint>

namespace epd {

// Eigen-decomposition of a symmetric 3x3 matrix by cyclic Jacobi rotations:
// a = q diag(w) q^T, the columns of q being the eigenvectors.
inline void symmetric_eigen3(const double a_in[3][3], double w[3], double q[3][3])
{
  double a[3][3];
  for (int i = 0; i < 3; i++)
    for (int j = 0; j < 3; j++) {
      a[i][j] = a_in[i][j];
      q[i][j] = (i == j) ? 1.0 : 0.0;
    }
  for (int sweep = 0; sweep < 50; sweep++) {
    const double off = a[0][1] * a[0][1] + a[0][2] * a[0][2] + a[1][2] * a[1][2];
    const double diag = a[0][0] * a[0][0] + a[1][1] * a[1][1] + a[2][2] * a[2][2];
    if (off <= 1e-32 * diag || off == 0.0) break;
    for (int p = 0; p < 2; p++)
      for (int r = p + 1; r < 3; r++) {
        if (a[p][r] == 0.0) continue;
        const double theta = (a[r][r] - a[p][p]) / (2.0 * a[p][r]);
        const double t =
            (theta >= 0.0 ? 1.0 : -1.0) / (std::fabs(theta) + std::sqrt(theta * theta + 1.0));
        const double c = 1.0 / std::sqrt(t * t + 1.0), s = t * c;
        for (int k = 0; k < 3; k++) {
          const double akp = a[k][p], akr = a[k][r];
          a[k][p] = c * akp - s * akr;
          a[k][r] = s * akp + c * akr;
        }
        for (int k = 0; k < 3; k++) {
          const double apk = a[p][k], ark = a[r][k];
          a[p][k] = c * apk - s * ark;
          a[r][k] = s * apk + c * ark;
        }
        for (int k = 0; k < 3; k++) {
          const double qkp = q[k][p], qkr = q[k][r];
          q[k][p] = c * qkp - s * qkr;
          q[k][r] = s * qkp + c * qkr;
        }
      }
  }
  for (int i = 0; i < 3; i++) w[i] = a[i][i];
}

// The step operator of one particle for a given resistance A, inertia m and step dt.
// A diagonal A (no lubrication, or walls and pairs along the axes) skips the rotation.
struct ExponentialStep {
  double w[3];        // eigenvalues of A (resistances, kg/s)
  double q[3][3];     // eigenvectors (columns)
  double decay[3];    // exp(-w dt/m)
  double onem[3];     // 1 - exp(-w dt/m), kept apart for precision at small steps
  double mass = 0.0, dt = 0.0;
  bool diagonal = true;

  ExponentialStep() = default;

  // Eigen-decomposes the resistance a (kg/s) of a particle of inertia m (kg).
  ExponentialStep(const double a[3][3], double m) : mass(m), dt(0.0)
  {
    diagonal = (a[0][1] == 0.0 && a[0][2] == 0.0 && a[1][2] == 0.0);
    if (diagonal) {
      for (int i = 0; i < 3; i++) {
        w[i] = a[i][i];
        for (int j = 0; j < 3; j++) q[i][j] = (i == j) ? 1.0 : 0.0;
      }
    } else {
      symmetric_eigen3(a, w, q);
    }
  }

  // Prepares the operator for a step of length step (s). A zero mass is the overdamped limit.
  void set_step(double step)
  {
    dt = step;
    for (int k = 0; k < 3; k++) {
      if (mass == 0.0) {
        onem[k] = 1.0;
        decay[k] = 0.0;
        continue;
      }
      int same = 0;    // an axis of the same resistance (isotropic drag): the same numbers
      while (same < k && w[same] != w[k]) same++;
      if (same < k) {
        onem[k] = onem[same];
        decay[k] = decay[same];
        continue;
      }
      const double tau = mass / w[k];
      const double one_minus = -std::expm1(-dt / tau);
      onem[k] = one_minus;
      decay[k] = std::exp(-dt / tau);
    }
  }

  double min_resistance() const { return std::min(w[0], std::min(w[1], w[2])); }

  // Terminal velocity A^-1 g.
  void terminal(const double g[3], double v[3]) const
  {
    double ge[3];
    to_eigen(g, ge);
    for (int k = 0; k < 3; k++) ge[k] /= w[k];
    from_eigen(ge, v);
  }

  // In the eigenbasis and back. A diagonal resistance (most atoms: nothing anisotropic in reach)
  // has q = I, whose products are the copies themselves: skipped.
  void to_eigen(const double in[3], double out[3]) const
  {
    if (diagonal) {
      for (int k = 0; k < 3; k++) out[k] = in[k];
      return;
    }
    for (int k = 0; k < 3; k++) out[k] = q[0][k] * in[0] + q[1][k] * in[1] + q[2][k] * in[2];
  }
  void from_eigen(const double in[3], double out[3]) const
  {
    if (diagonal) {
      for (int i = 0; i < 3; i++) out[i] = in[i];
      return;
    }
    for (int i = 0; i < 3; i++) out[i] = q[i][0] * in[0] + q[i][1] * in[1] + q[i][2] * in[2];
  }

  // Exact update of velocity v (in place) and displacement dx under the constant force g.
  void advance(const double g[3], double v[3], double dx[3]) const
  {
    double ge[3], ve[3], dxe[3];
    to_eigen(g, ge);
    to_eigen(v, ve);
    for (int k = 0; k < 3; k++) {
      const double vterm = ge[k] / w[k];
      // (m/w) (1 - exp(-w dt/m)): the displacement per unit (v0 - v*); 0 when overdamped
      const double relax = (mass / w[k]) * onem[k];
      dxe[k] = vterm * dt + relax * (ve[k] - vterm);
      ve[k] = vterm + decay[k] * (ve[k] - vterm);
    }
    from_eigen(ve, v);
    from_eigen(dxe, dx);
  }

  // y = W^-1 x with W = (I - E) A^-1: the operator whose inverse maps the force to the new
  // velocity, v1 = E v0 + W g. Its diagonal blocks make the coupled system SPD.
  void apply_inverse_gain(const double x[3], double y[3]) const
  {
    double xe[3];
    to_eigen(x, xe);
    for (int k = 0; k < 3; k++) xe[k] *= w[k] / onem[k];
    from_eigen(xe, y);
  }
  void apply_gain(const double x[3], double y[3]) const
  {
    double xe[3];
    to_eigen(x, xe);
    for (int k = 0; k < 3; k++) xe[k] *= onem[k] / w[k];
    from_eigen(xe, y);
  }
  void apply_decay(const double x[3], double y[3]) const
  {
    double xe[3];
    to_eigen(x, xe);
    for (int k = 0; k < 3; k++) xe[k] *= decay[k];
    from_eigen(xe, y);
  }
};

// Counter-based normal deviates: the same (seed, particle, step, slot) always gives the same
// number, whatever the MPI decomposition. splitmix64 hashing + Box-Muller.
inline std::uint64_t splitmix64(std::uint64_t z)
{
  z += 0x9E3779B97F4A7C15ULL;
  z = (z ^ (z >> 30)) * 0xBF58476D1CE4E5B9ULL;
  z = (z ^ (z >> 27)) * 0x94D049BB133111EBULL;
  return z ^ (z >> 31);
}

inline double counter_uniform(std::uint64_t seed, std::uint64_t id, std::uint64_t step,
                              std::uint64_t slot)
{
  std::uint64_t h = splitmix64(seed);
  h = splitmix64(h ^ id);
  h = splitmix64(h ^ step);
  h = splitmix64(h ^ slot);
  return ((h >> 11) + 0.5) * (1.0 / 9007199254740992.0);    // in (0, 1)
}

// Six standard normal deviates for one particle and step.
inline void counter_normals6(std::uint64_t seed, std::uint64_t id, std::uint64_t step,
                             double out[6])
{
  constexpr double two_pi = 6.283185307179586476925;
  for (int k = 0; k < 3; k++) {
    const double u1 = counter_uniform(seed, id, step, 2 * k);
    const double u2 = counter_uniform(seed, id, step, 2 * k + 1);
    const double rad = std::sqrt(-2.0 * std::log(u1));
    out[2 * k] = rad * std::cos(two_pi * u2);
    out[2 * k + 1] = rad * std::sin(two_pi * u2);
  }
}

// Time to close `gap` at closing speed `rate` while moving at most the fraction `frac`:
// the adaptive step bound of one constraint (infinite when not closing).
inline double step_bound(double frac, double length, double rate)
{
  return (rate > 0.0) ? frac * length / rate : HUGE_VAL;
}

}    // namespace epd

#endif
