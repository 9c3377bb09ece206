/* Sums whose result does not depend on the order of the terms, nor on how they are split
   between MPI ranks: every term is added exactly into a fixed-point accumulator that spans the
   whole double range (a long accumulator after Kulisch), the ranks' accumulators are summed as
   integers (exact, associative), and the exact total is rounded to a double once. A plain double
   sum of the same terms depends on their order in its last bits, and so on the domain
   decomposition: with fix epd/integrate's `reproducible yes` the solver's global dot products
   use this instead, so that 1 and 2 ranks give the same bits. */

#ifndef EPD_EXACT_SUM_H
#define EPD_EXACT_SUM_H

#include <cmath>
#include <cstdint>
#include <cstring>

namespace epd {

class ExactSum {
 public:
  // Limb k weighs 2^(32 k + kLowExponent); a double m 2^e (|m| < 2^53, -1074 <= e <= 971)
  // touches three consecutive limbs. Normalised, every limb lies in [-2^31, 2^31): a balanced
  // representation, unique for each exact value (so the limbs of several ranks can be summed as
  // integers and the result normalised again), with no carry chain for a negative sum.
  static constexpr int kLimbs = 67;
  static constexpr int kLowExponent = -1076;
  static constexpr int kWords = kLimbs + 1;    // pack(): the limbs and the non-finite count

  ExactSum() { clear(); }
  void clear()
  {
    std::memset(limb, 0, sizeof(limb));
    nonfinite = 0;
    pending = 0;
    lo = kLimbs;
    hi = -1;
  }

  void add(double x)
  {
    std::uint64_t bits;
    std::memcpy(&bits, &x, sizeof(bits));
    const int biased = (int) ((bits >> 52) & 0x7ff);
    std::uint64_t mantissa = bits & ((std::uint64_t(1) << 52) - 1);
    if (biased == 0x7ff) {
      nonfinite++;
      return;
    }
    if (biased == 0 && mantissa == 0) return;
    int exponent = -1074;    // subnormal: x = mantissa 2^-1074
    if (biased != 0) {
      exponent = biased - 1075;    // x = mantissa 2^exponent
      mantissa |= std::uint64_t(1) << 52;
    }
    const int shift = exponent - kLowExponent;
    const int k = shift >> 5;
    const unsigned __int128 m = (unsigned __int128) mantissa << (shift & 31);
    const std::int64_t p0 = (std::int64_t) (std::uint64_t) (m & 0xffffffffu);
    const std::int64_t p1 = (std::int64_t) (std::uint64_t) ((m >> 32) & 0xffffffffu);
    const std::int64_t p2 = (std::int64_t) (std::uint64_t) (m >> 64);
    if (bits >> 63) {
      limb[k] -= p0, limb[k + 1] -= p1, limb[k + 2] -= p2;
    } else {
      limb[k] += p0, limb[k + 1] += p1, limb[k + 2] += p2;
    }
    if (k < lo) lo = k;
    if (k + 2 > hi) hi = k + 2;
    // Each add changes a limb by less than 2^32: normalise long before 2^63 is reached.
    if (++pending == (std::int64_t(1) << 29)) normalize();
  }

  // Carries between the used limbs until each lies in [-2^31, 2^31).
  void normalize()
  {
    pending = 0;
    if (hi < lo) return;
    std::int64_t carry = 0;
    int k = lo;
    for (; k <= hi || (carry != 0 && k < kLimbs); k++) {
      const std::int64_t v = limb[k] + carry;
      carry = (v + (std::int64_t(1) << 31)) >> 32;    // floor((v + 2^31) / 2^32)
      limb[k] = v - carry * (std::int64_t(1) << 32);
    }
    hi = k - 1;
    while (hi >= lo && limb[hi] == 0) hi--;
    while (lo <= hi && limb[lo] == 0) lo++;
    if (hi < lo) lo = kLimbs, hi = -1;
  }

  // The exact sum rounded to a double: a deterministic function of the exact value, within an
  // ulp or two of it.
  double value()
  {
    if (nonfinite) return std::nan("");
    normalize();
    double out = 0.0;
    for (int k = hi; k >= lo; k--)
      if (limb[k] != 0) out += std::ldexp((double) limb[k], 32 * k + kLowExponent);
    return out;
  }

  // The accumulator as kWords integers to be summed over ranks (normalised first).
  void pack(std::int64_t *words)
  {
    normalize();
    std::memcpy(words, limb, sizeof(limb));
    words[kLimbs] = nonfinite;
  }
  void unpack(const std::int64_t *words)
  {
    std::memcpy(limb, words, sizeof(limb));
    nonfinite = words[kLimbs];
    pending = 0;
    lo = 0;
    hi = kLimbs - 1;
    normalize();
  }

 private:
  std::int64_t limb[kLimbs];
  std::int64_t nonfinite = 0;    // count of NaN or infinite terms (the result is then NaN)
  std::int64_t pending = 0;      // adds since the last normalisation
  int lo = kLimbs, hi = -1;      // the limbs that may be nonzero
};

}    // namespace epd

#endif
