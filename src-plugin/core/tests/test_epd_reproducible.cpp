// Unit tests of what makes fix epd/integrate's `reproducible yes` give the same bits on any
// number of ranks: exact sums (epd_exact_sum.h) independent of order and of the split between
// ranks, pair forces summed in the order of the partners (epd_host_loops.h) whatever the
// neighbour list's order, and pair laws symmetric in the two radii to the last bit.

#include "checks.h"
#include "epd_exact_sum.h"
#include "epd_host_loops.h"
#include "epd_physics.h"

#include <algorithm>
#include <cmath>
#include <cstdint>
#include <cstring>
#include <random>
#include <vector>

using namespace epd_test;

namespace {

bool same_bits(double a, double b)
{
  return std::memcmp(&a, &b, sizeof(double)) == 0;
}

double exact_sum(const std::vector<double> &terms)
{
  epd::ExactSum s;
  for (double t : terms) s.add(t);
  return s.value();
}

// The terms split over `ranks` accumulators, summed as integers as the host's MPI_Allreduce does.
double split_sum(const std::vector<double> &terms, int ranks)
{
  std::vector<std::int64_t> total(epd::ExactSum::kWords, 0), words(epd::ExactSum::kWords);
  for (int r = 0; r < ranks; r++) {
    epd::ExactSum s;
    for (size_t k = r; k < terms.size(); k += ranks) s.add(terms[k]);
    s.pack(words.data());
    for (int w = 0; w < epd::ExactSum::kWords; w++) total[w] += words[w];
  }
  epd::ExactSum s;
  s.unpack(total.data());
  return s.value();
}

void test_exact_sum()
{
  // Non-associative in doubles: (1 + 1e-16) - 1 = 0 but (1 - 1) + 1e-16 = 1e-16.
  std::vector<double> t = {1.0, 1e-16, -1.0};
  std::sort(t.begin(), t.end());
  bool plain_differs = false, exact_same = true;
  const double first_plain = (t[0] + t[1]) + t[2];
  do {
    plain_differs = plain_differs || !same_bits((t[0] + t[1]) + t[2], first_plain);
    exact_same = exact_same && same_bits(exact_sum(t), 1e-16);
  } while (std::next_permutation(t.begin(), t.end()));
  check_true("plain double sums of {1, 1e-16, -1} depend on the order (the fixture)",
             plain_differs);
  check_true("exact sum of {1, 1e-16, -1} is 1e-16 in all 6 orders", exact_same);

  check_close("2^60 + 1 - 2^60", exact_sum({std::ldexp(1.0, 60), 1.0, -std::ldexp(1.0, 60)}), 1.0,
              0.0, true);
  check_close("1e308 + 1e308 - 1e308 (no overflow)", exact_sum({1e308, 1e308, -1e308}), 1e308, 0.0,
              false);
  check_close("subnormals: 3 x 4.9e-324 - 4.9e-324",
              exact_sum({4.9e-324, 4.9e-324, 4.9e-324, -4.9e-324}), 9.9e-324, 0.0, true);
  check_close("a negative sum", exact_sum({-3.5, 1.25, -1e-300}), -2.25, 0.0, false);
  check_true("a NaN term gives NaN", std::isnan(exact_sum({1.0, std::nan(""), 2.0})));
  check_true("an empty sum is +0", same_bits(exact_sum({}), 0.0));

  // Terms over 600 binades of both signs: every order and every split over ranks gives the same
  // bits, close to a compensated reference.
  std::mt19937_64 rng(12345);
  std::uniform_real_distribution<double> unit(-1.0, 1.0), expo(-300.0, 300.0);
  std::vector<double> terms(20000);
  for (double &v : terms) v = unit(rng) * std::pow(10.0, expo(rng) / 10.0);
  for (int k = 0; k < 1000; k++) terms.push_back(-terms[k]);    // cancellations
  const double reference = exact_sum(terms);
  bool orders_same = true, splits_same = true;
  for (int trial = 0; trial < 5; trial++) {
    std::shuffle(terms.begin(), terms.end(), rng);
    orders_same = orders_same && same_bits(exact_sum(terms), reference);
    for (int ranks : {2, 3, 7})
      splits_same = splits_same && same_bits(split_sum(terms, ranks), reference);
  }
  check_true("exact sum: the same bits in 5 random orders of 21000 terms", orders_same);
  check_true("exact sum: the same bits split over 2, 3 and 7 ranks", splits_same);
  long double kahan = 0.0L, comp = 0.0L;
  for (double v : terms) {
    const long double y = v - comp, s = kahan + y;
    comp = (s - kahan) - y;
    kahan = s;
  }
  check_close("exact sum vs a compensated long double sum", reference, (double) kahan, 1e-15,
              false);
}

// The pair loop in partner order: atom 0 with three partners whose forces on it are 1, 1e-16
// and -1 (along x): any neighbour order and a split of the pairs as on two ranks (newton off)
// give the same bits; the plain loop does not (the fixture can tell).
void test_partner_order()
{
  double xs[4][3] = {{0, 0, 0}, {-1, 0, 0}, {-2, 0, 0}, {1, 0, 0}};
  double *x[4] = {xs[0], xs[1], xs[2], xs[3]};
  const double radius[4] = {0.1, 0.1, 0.1, 0.1};
  // F_0 = fpair del: del = x0 - xj = (1, 2, -1) along x
  auto pair_force = [](int, int j, const double *, double, double, double, double &) {
    return j == 1 ? 1.0 : (j == 2 ? 0.5e-16 : 1.0);
  };
  auto no_tally = [](int, int, double, double, const double *) {};
  auto force_on_0 = [&](std::vector<int> order, bool partner_order) {
    double fs[4][3] = {};
    double *f[4] = {fs[0], fs[1], fs[2], fs[3]};
    std::vector<epd::PartnerForce> scratch;
    const int ilist[1] = {0};
    const int numneigh[1] = {(int) order.size()};
    int *firstneigh[1] = {order.data()};
    const epd::HalfListView list{1, ilist, numneigh, firstneigh, ~0};
    epd::PairAtomsView atoms{x, f, radius, 4, false, partner_order, &scratch};
    epd::compute_gap_pairs(list, atoms, 100.0, false, pair_force, no_tally);
    return fs[0][0];
  };
  std::vector<int> order = {1, 2, 3};
  const double plain0 = force_on_0(order, false), sorted0 = force_on_0(order, true);
  bool plain_differs = false, sorted_same = true;
  do {
    plain_differs = plain_differs || !same_bits(force_on_0(order, false), plain0);
    sorted_same = sorted_same && same_bits(force_on_0(order, true), sorted0);
  } while (std::next_permutation(order.begin(), order.end()));
  check_true("plain pair loop: the force depends on the neighbour order (the fixture)",
             plain_differs);
  check_true("partner order: the same bits in all 6 neighbour orders", sorted_same);
  check_close("partner order: partners summed by position (-2, -1, +1)", sorted0,
              (0.0 + 1e-16 + 1.0) - 1.0, 0.0, true);
}

void test_symmetric_laws()
{
  epd::PairVanDerWaals vdw;
  vdw.hamaker = 5e-20;
  epd::PairDoubleLayer dl;
  dl.zeta = -0.03, dl.rel_permittivity = 78, dl.kappa = 1e8;
  epd::PairLubrication paper, accurate;
  paper.viscosity = accurate.viscosity = 1e-3;
  accurate.model = epd::ResistanceModel::accurate;
  std::mt19937_64 rng(7);
  std::uniform_real_distribution<double> logr(-6.0, -4.3), logh(-9.4, -5.0);
  bool same = true;
  for (int k = 0; k < 2000; k++) {
    const double ri = std::pow(10.0, logr(rng)), rj = std::pow(10.0, logr(rng));
    const double h = std::pow(10.0, logh(rng));
    same = same && same_bits(vdw.attraction(ri, rj, h), vdw.attraction(rj, ri, h)) &&
           same_bits(vdw.energy(ri, rj, h), vdw.energy(rj, ri, h)) &&
           same_bits(dl.attraction(ri, rj, h), dl.attraction(rj, ri, h)) &&
           same_bits(paper.resistance(ri, rj, h), paper.resistance(rj, ri, h)) &&
           same_bits(accurate.resistance(ri, rj, h), accurate.resistance(rj, ri, h));
  }
  check_true("vdW, double layer, paper and accurate lubrication: (Ri, Rj) and (Rj, Ri) give "
             "the same bits (2000 random pairs)",
             same);
}

}    // namespace

int main()
{
  test_exact_sum();
  test_partner_order();
  test_symmetric_laws();
  return summary();
}
