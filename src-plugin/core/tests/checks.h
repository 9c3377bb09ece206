// The checks of the core's algorithm tests: one line per check, counted for the closing
// "N passed, N failed" line of each test program.

#ifndef EPD_TESTS_CHECKS_H
#define EPD_TESTS_CHECKS_H

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <string>

namespace epd_test {

inline int passed = 0, failed = 0;

// got == want within tol, relative (to |want|) or absolute.
inline void check_close(const std::string &name, double got, double want, double tol, bool absolute)
{
  const double err = absolute ? std::fabs(got - want)
                              : std::fabs(got - want) / std::max(std::fabs(want), 1e-300);
  const bool ok = std::isfinite(got) && err <= tol;
  (ok ? passed : failed)++;
  std::printf("%s %s: got %.17g want %.17g %s err %.3g (tol %.1g)\n", ok ? "PASS" : "FAIL",
              name.c_str(), got, want, absolute ? "abs" : "rel", err, tol);
}

inline void check_true(const std::string &name, bool cond)
{
  (cond ? passed : failed)++;
  std::printf("%s %s\n", cond ? "PASS" : "FAIL", name.c_str());
}

// The closing line and the exit code.
inline int summary()
{
  std::printf("%d passed, %d failed\n", passed, failed);
  return failed == 0 ? 0 : 1;
}

}    // namespace epd_test

#endif
