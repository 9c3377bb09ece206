/* Brownian motion of the EPD model: a random force held constant over each step.

   The force on the free atoms has the covariance (2 kT / dt) R(x_n) of the resistance R at the
   step's start (Stokes drag, electrode lubrication, pair lubrication coupling). It is built as a
   sum of independent parts, one per term of R: per atom and axis a deviate with the self part
   (Stokes + electrode, diagonal since the electrodes are axis planes), and per lubricated pair
   one deviate along the line of centres, +f on one atom and -f on the other. No factor of R is
   needed: any B with B B^T = R serves.

   The integrator takes each step twice, the second time with the resistances at the midpoint
   x* = x_n + dx_1/2 of the first pass. With the random force in both passes this is Fixman's
   midpoint scheme (Fixman 1978; Delong, Balboa Usabiaga & Donev, J. Chem. Phys. 140, 134110,
   2014): in the overdamped limit dx = dt M(x*) F_B, whose mean is kT div(M) dt (the drift that
   makes the stationary density the Boltzmann one for a position-dependent mobility) and whose
   covariance is 2 kT M dt. Contact constraints act on the random force as on any other.
   With inertia the exponential step solves m dv/dt = F - R v + F_B exactly for F_B piecewise
   constant: the long-time diffusion is kT/R for any step, the velocity variance kT/m for
   dt << m/R; for larger steps v is the mean velocity over the step. */

#ifndef EPD_BROWNIAN_H
#define EPD_BROWNIAN_H

#include "epd_integrator.h"
#include "epd_physics.h"

#include <cmath>
#include <cstdint>

namespace epd {

// Standard deviation (N) of one component of the random force for a resistance (kg/s).
inline double brownian_force_scale(double kT, double resistance, double dt)
{
  return std::sqrt(2.0 * kT * resistance / dt);
}

// One standard normal deviate for the pair of atoms (a, b) at a step, the same from both sides,
// so that both owners of a pair split over MPI ranks draw the same number. `image` tells apart
// the periodic images of b that a sees in a small box (each image is a pair of its own, with
// noise of its own): the periodic shift of the pair as seen from the lower ID (see
// pair_image_key). Its stream is apart from the per-atom ones (counter_normals6) by the slot.
inline double pair_normal(std::uint64_t seed, std::uint64_t a, std::uint64_t b, std::uint64_t step,
                          std::uint64_t image)
{
  constexpr double two_pi = 6.283185307179586476925;
  constexpr std::uint64_t pair_slot = 0x5041495200000000ULL;    // "PAIR"
  const std::uint64_t lo = a < b ? a : b, hi = a < b ? b : a;
  const std::uint64_t key = splitmix64(splitmix64(lo) ^ hi) ^ image;
  const double u1 = counter_uniform(seed, key, step, pair_slot);
  const double u2 = counter_uniform(seed, key, step, pair_slot + 1);
  return std::sqrt(-2.0 * std::log(u1)) * std::cos(two_pi * u2);
}

// The periodic image of a pair: del = x_a - x_b (b's image as a sees it), period[d] the box
// length of a periodic dimension (0 if not periodic). The shift round(del / L) per dimension
// names the image; it is the same seen from b (del changes sign; std::round is odd) once
// given from the lower ID's side. Packed as three 16-bit fields.
inline std::uint64_t pair_image_key(const double del[3], const double period[3], bool a_is_lower)
{
  std::uint64_t key = 0;
  for (int d = 0; d < 3; d++) {
    long shift = (period[d] > 0.0) ? std::lround(del[d] / period[d]) : 0;
    if (!a_is_lower) shift = -shift;
    key = (key << 16) | (std::uint64_t) ((shift + 32768) & 0xffff);
  }
  return key;
}

// Largest step for Brownian accuracy: the free diffusion length sqrt(2 D dt) over the step is
// sqrt(xfrac) of the radius (0.1 R at xfrac = 0.01). The scheme's error is first order in dt, so
// it goes like xfrac, as that of the deterministic bounds.
inline double brownian_step_bound(double xfrac, double radius, double diffusivity)
{
  return (diffusivity > 0.0) ? xfrac * radius * radius / (2.0 * diffusivity) : HUGE_VAL;
}

// Lamperti coordinate of a gap h, y(h) = int_0^h dh' sqrt(R_n(h') / kT), for the normal resistance
// R_n = gamma + c / h within the lubrication's reach (h <= reach; c = 0 without lubrication) and
// gamma beyond: in y the noise is that of a free coordinate (variance 2 dt), so the crossing
// test of a Brownian bridge holds in it although the normal diffusivity vanishes at contact.
// Electrode: gamma = 6 pi mu R, c = 6 pi mu R^2; fixed partner: c = beta(h) h of the pair.
inline double gap_lamperti(double h, double gamma, double c, double reach, double kT)
{
  const double inner = std::max(0.0, std::min(h, reach));
  double y = (c > 0.0) ? std::sqrt(inner * (gamma * inner + c)) +
                             c / std::sqrt(gamma) * std::asinh(std::sqrt(gamma * inner / c))
                       : std::sqrt(gamma) * inner;
  if (h > reach) y += std::sqrt(gamma) * (h - reach);
  return y / std::sqrt(kT);
}

// gap_lamperti under any normal resistance gamma + resistance(h) within reach (the accurate laws
// of epd_resistance.h), held at its value at the gap floor below it: exactly up to the floor, then
// Gauss-Legendre in u = sqrt(h), where the integrand 2 u sqrt(R_n(u^2)/kT) stays finite at
// contact (R_n ~ c/h).
template <class Resistance>
double lamperti_quadrature(const Resistance &resistance, double h, double gamma, double reach,
                           double floor, double kT)
{
  // 16-point Gauss-Legendre nodes and weights on [0, 1], found once by Newton's method.
  struct Rule {
    double x[16], w[16];
    Rule()
    {
      const int n = 16;
      for (int i = 0; i < n; i++) {
        double z = std::cos(3.14159265358979323846 * (i + 0.75) / (n + 0.5)), dp = 1.0;
        for (int it = 0; it < 100; it++) {
          double p0 = 1.0, p1 = z;
          for (int k = 2; k <= n; k++) {
            const double p2 = ((2.0 * k - 1.0) * z * p1 - (k - 1.0) * p0) / k;
            p0 = p1;
            p1 = p2;
          }
          dp = n * (z * p1 - p0) / (z * z - 1.0);
          const double dz = p1 / dp;
          z -= dz;
          if (std::fabs(dz) < 1e-16) break;
        }
        x[i] = 0.5 * (1.0 - z);
        w[i] = 1.0 / ((1.0 - z * z) * dp * dp);    // the weight 2/((1-z^2) p'^2), halved
      }
    }
  };
  static const Rule rule;
  const double top = std::sqrt(std::max(0.0, std::min(h, reach)));
  const double bottom = std::min(std::sqrt(floor), top);
  double y = bottom * bottom * std::sqrt(gamma + resistance(floor));
  for (int i = 0; i < 16; i++) {
    const double u = bottom + (top - bottom) * rule.x[i];
    y += (top - bottom) * rule.w[i] * 2.0 * u * std::sqrt(gamma + resistance(u * u));
  }
  if (h > reach) y += std::sqrt(gamma) * (h - reach);
  return y / std::sqrt(kT);
}

// The Lamperti coordinate of an electrode gap under the law of w: gap_lamperti for the paper's
// (c = 6 pi mu R^2 as the caller forms it; c = 0 without lubrication), the quadrature otherwise.
inline double wall_lamperti(const WallLubrication &w, double radius, double h, double gamma,
                            double c, double reach, double kT)
{
  if (w.model == ResistanceModel::paper || !(c > 0.0)) return gap_lamperti(h, gamma, c, reach, kT);
  return lamperti_quadrature([&](double g) { return w.resistance(radius, g); }, h, gamma, reach,
                             w.gap_floor, kT);
}

// The same for the gap to a fixed partner of radius rj under the pair law l.
inline double pair_lamperti(const PairLubrication &l, double ri, double rj, double h, double gamma,
                            double c, double reach, double kT)
{
  if (l.model == ResistanceModel::paper || !(c > 0.0)) return gap_lamperti(h, gamma, c, reach, kT);
  return lamperti_quadrature([&](double g) { return l.resistance(ri, rj, g); }, h, gamma, reach,
                             l.gap_floor, kT);
}

// A key of its own for the noise of sub-step k of a global step.
inline std::uint64_t substep_key(std::uint64_t step, long k)
{
  return splitmix64(step ^ 0x5355425354455000ULL) + (std::uint64_t) k;    // "SUBSTEP"
}

// Probability that a Brownian path with ends y0, y1 > ymin over a step dt (unit-free noise of
// variance 2 dt, as in wall_lamperti) went below ymin within the step: exp(-(y0-ymin)(y1-ymin)/dt).
// It finds the deposition events that a step's ends miss (their number grows like 1/sqrt(dt)).
inline double bridge_crossing(double y0, double y1, double ymin, double dt)
{
  if (y0 <= ymin || y1 <= ymin) return 1.0;
  return std::exp(-(y0 - ymin) * (y1 - ymin) / dt);
}

}    // namespace epd

#endif
