// An independent long-double evaluation of the segment integral's weights (design §3.5):
// composite 8-point Gauss-Legendre over intervals refined geometrically towards u = 0.
// Shared by the stability tests and the kernel bench. Header-only.
#pragma once
#include <cmath>

namespace parz::test {

template <class F>
long double quad01(F f) {
  static const long double xi[4] = {0.18343464249564980494L, 0.52553240991632898582L, 0.79666647741362673959L,
                                    0.96028985649753623168L};
  static const long double wi[4] = {0.36268378337836198297L, 0.31370664587788728734L, 0.22238103445337447054L,
                                    0.10122853629037625915L};
  long double total = 0, hi = 1;
  for (int g = 0; g < 80; ++g) {
    const long double lo = g == 79 ? 0.0L : hi / 2;
    for (int s = 0; s < 8; ++s) {
      const long double a = lo + (hi - lo) * s / 8, b = lo + (hi - lo) * (s + 1) / 8;
      const long double c = (a + b) / 2, r = (b - a) / 2;
      for (int i = 0; i < 4; ++i) total += wi[i] * r * (f(c - r * xi[i]) + f(c + r * xi[i]));
    }
    hi = lo;
  }
  return total;
}

struct RefWeights {
  long double front, back, zeta;
};

/// 1 - Psi, Psi - zeta and zeta for a = tau_f D, b = (tau_b - tau_f) D.
inline RefWeights reference_weights(long double a, long double b) {
  const long double m = a + b / 2;
  auto E = [&](long double u) { return a * u + b * u * u / 2; };
  RefWeights r;
  r.front = quad01([&](long double u) { return -std::expm1(-E(u)); });
  // e^-E(u) - e^-m: factor out e^-m while representable (keeps relative accuracy when thin),
  // subtract directly when thick (e^-m is then negligible and expm1 would overflow)
  r.back = m < 50 ? quad01([&](long double u) { return std::exp(-m) * std::expm1(m - E(u)); })
                  : quad01([&](long double u) { return std::exp(-E(u)) - std::exp(-m); });
  r.zeta = std::exp(-m);
  return r;
}

}  // namespace parz::test
