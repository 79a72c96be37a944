// The elementwise kernels of nn/kernels.h, written once as plain loops and compiled once per
// instruction set (included by nn/kernels.cpp, nn/kernels_avx2.cpp, nn/kernels_avx512.cpp inside
// their own namespace; the compiler vectorises them for that set). Every element goes through
// the same IEEE operations in the same order on every path: those files are compiled with
// -ffp-contract=off (no FMA contraction) and -fno-math-errno (so sqrt vectorises; it stays exact),
// and comparisons/selects are exact. So the paths agree bit for bit (tests/test_nn_dispatch.cpp).
// The formulas are those of the Eigen expressions they replace (nn/optim.cpp, nn/layers.cpp), in
// the same order: m = b1 m + c1 g, v = b2 v + c2 (g g), p -= (step m) / (sqrt(v) bc2 + eps).

void adam(Index n, float* __restrict p, const float* __restrict g, float* __restrict m, float* __restrict v,
          const AdamCoefficients& k) {
  const float b1 = k.b1, c1 = k.c1, b2 = k.b2, c2 = k.c2, eps = k.eps, step = k.step_size, bc2 = k.inv_sqrt_bc2;
  if (k.decoupled) {
    const float decay = k.decay;
    for (Index i = 0; i < n; ++i) p[i] *= decay;
  }
  for (Index i = 0; i < n; ++i) {
    const float gi = g[i];
    const float mi = b1 * m[i] + c1 * gi;
    const float vi = b2 * v[i] + c2 * (gi * gi);
    p[i] -= step * mi / (std::sqrt(vi) * bc2 + eps);
    m[i] = mi;
    v[i] = vi;
  }
}

// relu is `z > 0 ? z : 0` (NaN becomes 0), as Eigen's vectorised cwiseMax(0) gives.
void bias_act(SimpleAct act, float alpha, float* __restrict y, const float* __restrict b, Index n) {
  switch (act) {
    case SimpleAct::identity:
      if (b != nullptr) {
        for (Index i = 0; i < n; ++i) y[i] += b[i];
      }
      return;
    case SimpleAct::relu:
      if (b != nullptr) {
        for (Index i = 0; i < n; ++i) {
          const float z = y[i] + b[i];
          y[i] = z > 0.0f ? z : 0.0f;
        }
      } else {
        for (Index i = 0; i < n; ++i) y[i] = y[i] > 0.0f ? y[i] : 0.0f;
      }
      return;
    case SimpleAct::leaky_relu:
      if (b != nullptr) {
        for (Index i = 0; i < n; ++i) {
          const float z = y[i] + b[i];
          y[i] = z > 0.0f ? z : alpha * z;
        }
      } else {
        for (Index i = 0; i < n; ++i) y[i] = y[i] > 0.0f ? y[i] : alpha * y[i];
      }
      return;
  }
}

// s and d may be the same array, so neither is __restrict; the loops still vectorise (GCC
// checks the overlap at run time).
void act_grad(SimpleAct act, float alpha, const float* y, const float* s, float* d, float* db, Index n) {
  switch (act) {
    case SimpleAct::identity:
      if (d != s) {
        for (Index i = 0; i < n; ++i) d[i] = s[i];
      }
      break;
    case SimpleAct::relu:
      for (Index i = 0; i < n; ++i) d[i] = y[i] > 0.0f ? s[i] : 0.0f;
      break;
    case SimpleAct::leaky_relu:
      for (Index i = 0; i < n; ++i) d[i] = y[i] > 0.0f ? s[i] : alpha * s[i];
      break;
  }
  if (db != nullptr) {
    for (Index i = 0; i < n; ++i) db[i] += d[i];
  }
}
