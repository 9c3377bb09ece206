/* Accurate normal resistances beyond the paper's leading-order forms (issue 10, section 2).

   Electrode: Brenner (1961), "The slow motion of a sphere through a viscous fluid towards a plane
   surface", Chem. Eng. Sci. 16, 242, Eq 2.19: the exact drag factor lambda (F = 6 pi mu R lambda v)
   of a sphere moving normal to a plane no-slip wall,
     lambda = 4/3 sinh(a) sum_n n(n+1)/((2n-1)(2n+3)) *
              [(2 sinh((2n+1)a) + (2n+1) sinh(2a)) / (4 sinh^2((n+1/2)a) - (2n+1)^2 sinh^2(a)) - 1],
   a = acosh(1 + h/R); near contact Cox & Brenner (1967), Chem. Eng. Sci. 22, 1753:
     lambda = R/h + (1/5) ln(R/h) + 0.971264 + O((h/R) ln(h/R)).

   Sphere pair: Jeffrey & Onishi (1984), J. Fluid Mech. 139, 261, Eq 3.17: the near-contact forms
   of X11A and X12A for spheres a1, a2 (lam = a2/a1, xi = 2h/(a1+a2)),
     X11A = g1/xi + g2 ln(1/xi) + A11X(lam) + g3 xi ln(1/xi),
     X12A = -(2/(1+lam)) [g1/xi + g2 ln(1/xi) - (1+lam)/2 A12X(lam) + g3 xi ln(1/xi)],
   A11 = 6 pi mu a1 X11A, A12 = 3 pi mu (a1+a2) X12A, with A11X, A12X from their series (3.22,
   3.23; the recurrence of their Eqs 3.9-3.11 as corrected by Townsend 2018, arXiv:1802.08226).

   Both are dimensionless factors here; epd_physics.h turns them into resistances. No LAMMPS
   header. */

#ifndef EPD_RESISTANCE_H
#define EPD_RESISTANCE_H

#include <algorithm>
#include <cmath>
#include <vector>

namespace epd {

// The law of the lubrication resistances: the paper's leading order (Eq 17, 19) or the accurate
// forms of this header.
enum class ResistanceModel { paper, accurate };

// ---------------------------------------------------------------------------------------------
// Electrode
// ---------------------------------------------------------------------------------------------

// Brenner's series at a = acosh(1 + h/R), written with q = exp(-(2n+1) a) so that no term
// overflows: each bracket minus one is q (2 - 2q + k sinh 2a + k^2 s^2) / ((1 - q)^2 - k^2 s^2 q),
// k = 2n+1, s = sinh a. Terms fall like q: about 20/a of them.
inline double brenner_wall_series(double a)
{
  const double s = std::sinh(a), s2 = s * s, sinh2a = std::sinh(2.0 * a);
  const double step = std::exp(-2.0 * a);
  double q = std::exp(-3.0 * a), sum = 0.0;
  for (int n = 1; n < 100000; n++) {
    const double k = 2.0 * n + 1.0;
    const double bracket =
        q * (2.0 - 2.0 * q + k * sinh2a + k * k * s2) / ((1.0 - q) * (1.0 - q) - k * k * s2 * q);
    const double term = n * (n + 1.0) / ((2.0 * n - 1.0) * (2.0 * n + 3.0)) * bracket;
    sum += term;
    if (n > 2 && term < 1e-17 * sum) break;
    q *= step;
  }
  return 4.0 / 3.0 * s * sum;
}

// Cox & Brenner's near-contact form at eps = h/R.
inline double cox_brenner_wall(double eps)
{
  return 1.0 / eps + 0.2 * std::log(1.0 / eps) + 0.971264;
}

// Below this h/R (a = 0.1) the series needs ever more terms and loses digits to cancellation:
// the near-contact form is used, with its remainder taken as c eps ln(1/eps) and c matched to the
// series there (c ~ 0.08), so that lambda is continuous (within 5e-5 of the series below it).
constexpr double kWallSeriesFrom = 0.005004168055583;    // cosh(0.1) - 1

// The exact drag factor lambda(h/R) of a sphere approaching a wall (> 1).
inline double wall_drag_factor(double eps)
{
  if (eps >= kWallSeriesFrom) return brenner_wall_series(std::acosh(1.0 + eps));
  static const double remainder = (brenner_wall_series(0.1) - cox_brenner_wall(kWallSeriesFrom)) /
                                  (kWallSeriesFrom * std::log(1.0 / kWallSeriesFrom));
  return cox_brenner_wall(eps) + remainder * eps * std::log(1.0 / eps);
}

// ---------------------------------------------------------------------------------------------
// Sphere pair
// ---------------------------------------------------------------------------------------------

// Jeffrey & Onishi's g1, g2, g3 of X11A (Eq 3.17), size ratio lam = a2/a1.
inline double xa_g1(double lam)
{
  return 2.0 * lam * lam / ((1.0 + lam) * (1.0 + lam) * (1.0 + lam));
}
inline double xa_g2(double lam)
{
  return lam * (1.0 + 7.0 * lam + lam * lam) / (5.0 * (1.0 + lam) * (1.0 + lam) * (1.0 + lam));
}
inline double xa_g3(double lam)
{
  const double l2 = lam * lam;
  return (1.0 + 18.0 * lam - 29.0 * l2 + 18.0 * l2 * lam + l2 * l2) /
         (42.0 * (1.0 + lam) * (1.0 + lam) * (1.0 + lam));
}

// The O(1) constants A11X(lam), A11X(1/lam) (that of sphere 2, X22A) and A12X(lam), 0 < lam <= 1,
// from Jeffrey & Onishi's series truncated at m = kTerms (its tail is below 1e-4).
class JeffreyOnishiXA {
 public:
  static constexpr int kTerms = 100;

  static const JeffreyOnishiXA &instance()
  {
    static const JeffreyOnishiXA table;
    return table;
  }

  // A11X(lam) (which = 1) or A11X(1/lam) (which = 2), and A12X(lam).
  double a11(double lam, int which) const
  {
    const double inv = (which == 1) ? lam : 1.0 / lam;
    const double g1 = xa_g1(inv), g2 = xa_g2(inv), g3 = xa_g3(inv);
    const Powers w(lam, which);
    double sum = 0.0;
    for (int m = 2; m <= kTerms; m += 2) sum += term(m, w, g1, g2, g3);
    return 1.0 - 0.25 * g1 - g3 + sum;
  }

  double a12(double lam) const
  {
    const double g1 = xa_g1(lam), g2 = xa_g2(lam), g3 = xa_g3(lam);
    const Powers w(lam, 1);
    double sum = 0.0;
    for (int m = 1; m < kTerms; m += 2) sum += term(m, w, g1, g2, g3);
    return -2.0 / (1.0 + lam) * (0.25 * g1 + 2.0 * g2 * std::log(2.0) - 2.0 * g3 + sum);
  }

 private:
  std::vector<double> p1;    // P_{1,m-q,q} at m (kTerms+1) + q

  JeffreyOnishiXA() : p1((kTerms + 1) * (kTerms + 1), 0.0)
  {
    Recurrence r;
    for (int m = 0; m <= kTerms; m++)
      for (int q = 0; q <= m; q++) p1[m * (kTerms + 1) + q] = r.p(1, m - q, q);
  }

  // Powers x^q and y^q of x = lam/(1+lam), y = 1/(1+lam) (swapped for sphere 2).
  struct Powers {
    double x[kTerms + 1], y[kTerms + 1];
    Powers(double lam, int which)
    {
      const double a = lam / (1.0 + lam), b = 1.0 / (1.0 + lam);
      x[0] = y[0] = 1.0;
      for (int q = 1; q <= kTerms; q++) {
        x[q] = x[q - 1] * (which == 1 ? a : b);
        y[q] = y[q - 1] * (which == 1 ? b : a);
      }
    }
  };

  // 2^-m (1+lam)^-m f_m(lam) - g1 - 2 g2/m + 4 g3/(m(m+2)), f_m(lam) = 2^m sum_q P_{1,m-q,q}
  // lam^q, i.e. sum_q P_{1,m-q,q} x^q y^(m-q); for sphere 2 (lam -> 1/lam) x and y swap, so that
  // no power of lam > 1 is formed.
  double term(int m, const Powers &w, double g1, double g2, double g3) const
  {
    double f = 0.0;
    for (int q = 0; q <= m; q++) f += p1[m * (kTerms + 1) + q] * w.x[q] * w.y[m - q];
    return f - g1 - 2.0 * g2 / m + 4.0 * g3 / (m * (m + 2.0));
  }

  // P_{npq} and V_{npq} of Jeffrey & Onishi Eqs 3.9-3.11, memoised (p + q falls at each level).
  struct Recurrence {
    static constexpr int kSize = kTerms + 2;
    std::vector<double> pm, vm;
    std::vector<char> pset, vset;
    std::vector<double> pascal;    // binomial coefficients C(n, k), n < 2 kSize
    Recurrence() :
        pm(kSize * kSize * kSize), vm(kSize * kSize * kSize), pset(kSize * kSize * kSize, 0),
        vset(kSize * kSize * kSize, 0), pascal(4 * kSize * kSize, 0.0)
    {
      for (int n = 0; n < 2 * kSize; n++) {
        pascal[n * 2 * kSize] = 1.0;
        for (int k = 1; k <= n; k++)
          pascal[n * 2 * kSize + k] =
              pascal[(n - 1) * 2 * kSize + k - 1] + (k < n ? pascal[(n - 1) * 2 * kSize + k] : 0.0);
      }
    }
    double binom(int n, int k) const { return pascal[n * 2 * kSize + k]; }
    int at(int n, int p, int q) const { return (n * kSize + p) * kSize + q; }
    // The cases without recursion: out of range (0) and P_{n00} = V_{n00} = delta_{n1}.
    static bool base_case(int n, int pp, int q, double &value)
    {
      value = (pp == 0 && q == 0 && n == 1) ? 1.0 : 0.0;
      return pp < 0 || q < 0 || n >= kSize || pp >= kSize || (pp == 0 && q == 0);
    }
    // The memoised value of (n, pp, q) in (values, known), computed by compute() once.
    template <class Compute>
    double memo(std::vector<double> &values, std::vector<char> &known, int n, int pp, int q,
                const Compute &compute)
    {
      double base;
      if (base_case(n, pp, q, base)) return base;
      const int k = at(n, pp, q);
      if (!known[k]) {
        values[k] = compute();
        known[k] = 1;
      }
      return values[k];
    }
    double p(int n, int pp, int q)
    {
      return memo(pm, pset, n, pp, q, [&] {
        double o = 0.0;
        for (int s = 1; s <= q; s++)
          o += binom(n + s, n) *
               (n * (2.0 * n + 1) * (2.0 * n * s - n - s + 2) /
                    (2.0 * (n + 1) * (2.0 * s - 1) * (n + s)) * p(s, q - s, pp - n + 1) -
                n * (2.0 * n - 1) / (2.0 * (n + 1)) * p(s, q - s, pp - n - 1) -
                n * (4.0 * n * n - 1) / (2.0 * (n + 1) * (2.0 * s + 1)) *
                    v(s, q - s - 2, pp - n + 1));
        return o;
      });
    }
    double v(int n, int pp, int q)
    {
      return memo(vm, vset, n, pp, q, [&] {
        double o = 0.0;
        for (int s = 1; s <= q; s++) o += binom(n + s, n) * p(s, q - s, pp - n - 1);
        return p(n, pp, q) - 2.0 * n / ((n + 1.0) * (2.0 * n + 3.0)) * o;
      });
    }
  };
};

// The constant C(lam), 0 <= lam <= 1, of the pair's relative resistance in units of 6 pi mu a1
// (a1 the larger sphere): with the near-contact matrix A = k u u^T + B, u = (1, -1),
// k = 6 pi mu a1 (g1/xi + g2 ln(1/xi) + g3 xi ln(1/xi)) and B the constants (B11 = A11X(lam),
// B22 = lam A11X(1/lam), B12 = (1+lam)/2 A12X(lam), all over 6 pi mu a1), equal and opposite
// forces give the relative velocity of a resistance 1/(u^T A^-1 u) = k + det B / (u^T adj B u);
// the pair-only form has beta + gamma1 gamma2/(gamma1 + gamma2) there. So
//   C = det B / (B11 + B22 + 2 B12) - lam/(1+lam).
// Tabulated at kNodes values of lam on first use, interpolated linearly (error below 1e-5).
class PairResistanceConstant {
 public:
  static constexpr int kNodes = 257;

  static double at(double lam)
  {
    static const PairResistanceConstant table;
    const double x = std::min(1.0, std::max(0.0, lam)) * (kNodes - 1);
    const int k = std::min(kNodes - 2, (int) x);
    const double t = x - k;
    return (1.0 - t) * table.c[k] + t * table.c[k + 1];
  }

  static double exact(double lam)
  {
    if (!(lam > 0.0)) return 0.0;    // a point partner: no lubrication
    const JeffreyOnishiXA &xa = JeffreyOnishiXA::instance();
    const double b11 = xa.a11(lam, 1), b22 = lam * xa.a11(lam, 2),
                 b12 = 0.5 * (1.0 + lam) * xa.a12(lam);
    return (b11 * b22 - b12 * b12) / (b11 + b22 + 2.0 * b12) - lam / (1.0 + lam);
  }

 private:
  double c[kNodes];
  PairResistanceConstant()
  {
    for (int k = 0; k < kNodes; k++) c[k] = exact((double) k / (kNodes - 1));
  }
};

// The accurate pair lubrication resistance in units of 6 pi mu a_large, at xi = 2h/(ri+rj) and
// lam = a_small/a_large, before the taper of epd_physics.h; never negative.
inline double pair_relative_factor(double xi, double lam)
{
  const double log_inv = std::log(1.0 / xi);
  const double f = xa_g1(lam) / xi + xa_g2(lam) * log_inv + xa_g3(lam) * xi * log_inv +
                   PairResistanceConstant::at(lam);
  return f > 0.0 ? f : 0.0;
}

// Smooth step from 1 (t <= 0) to 0 (t >= 1), flat at both ends.
inline double taper_weight(double t)
{
  if (t <= 0.0) return 1.0;
  if (t >= 1.0) return 0.0;
  return 1.0 - t * t * (3.0 - 2.0 * t);
}

}    // namespace epd

#endif
