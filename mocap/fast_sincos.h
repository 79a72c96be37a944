// sin and cos of many angles at once, for forward kinematics (two per degree of freedom per
// frame). Cody-Waite reduction by pi/2 and the fdlibm kernel polynomials on [-pi/4, pi/4]:
// within 2 ulp of libm for |x| < 1e5 (tests/test_geometry.cpp checks it), and written as a
// plain loop that the compiler vectorises, which libm's scalar calls do not allow.
#pragma once

#include <cmath>
#include <cstddef>
#include <cstdint>

namespace posemend {

inline void sincos_many(const double* x, double* s, double* c, std::size_t n) {
  constexpr double kTwoOverPi = 6.36619772367581382433e-01;
  constexpr double kPio2Hi = 1.57079632673412561417e+00;   // first 33 bits of pi/2
  constexpr double kPio2Lo = 6.07710050650619224932e-11;   // pi/2 - kPio2Hi
  constexpr double S1 = -1.66666666666666324348e-01, S2 = 8.33333333332248946124e-03,
                   S3 = -1.98412698298579493134e-04, S4 = 2.75573137070700676789e-06,
                   S5 = -2.50507602534068634195e-08, S6 = 1.58969099521155010221e-10;
  constexpr double C1 = 4.16666666666666019037e-02, C2 = -1.38888888888741095749e-03,
                   C3 = 2.48015872894767294178e-05, C4 = -2.75573143513906633035e-07,
                   C5 = 2.08757232129817482790e-09, C6 = -1.13596475577881948265e-11;
  for (std::size_t i = 0; i < n; ++i) {
    const double k = std::nearbyint(x[i] * kTwoOverPi);
    const double r = (x[i] - k * kPio2Hi) - k * kPio2Lo;
    const double z = r * r;
    const double sr = r + r * z * (S1 + z * (S2 + z * (S3 + z * (S4 + z * (S5 + z * S6)))));
    const double cr = 1.0 - 0.5 * z + z * z * (C1 + z * (C2 + z * (C3 + z * (C4 + z * (C5 + z * C6)))));
    const auto q = static_cast<std::int64_t>(k) & 3;
    const double sv = (q & 1) ? cr : sr;
    const double cv = (q & 1) ? sr : cr;
    s[i] = (q & 2) ? -sv : sv;
    c[i] = ((q + 1) & 2) ? -cv : cv;
  }
}

}  // namespace posemend
