// Small dense linear algebra on caller-owned buffers (row-major, leading dimension = n), for the
// variable-size systems of the global updates: no allocation, no exceptions, bounded loops.
#pragma once

#include <cmath>

namespace spheres::estimation::detail {

/// A = L Lᵀ in place (lower triangle of the row-major n×n array a). false if A is not positive
/// definite (or not finite); a is then partly overwritten.
inline bool cholesky(double* a, int n) {
  for (int j = 0; j < n; ++j) {
    double* row_j = a + static_cast<long>(j) * n;
    double d = row_j[j];
    for (int k = 0; k < j; ++k) d -= row_j[k] * row_j[k];
    if (!(d > 0.0) || !std::isfinite(d)) return false;
    d = std::sqrt(d);
    row_j[j] = d;
    const double inv = 1.0 / d;
    for (int i = j + 1; i < n; ++i) {
      double* row_i = a + static_cast<long>(i) * n;
      double s = row_i[j];
      for (int k = 0; k < j; ++k) s -= row_i[k] * row_j[k];
      row_i[j] = s * inv;
    }
  }
  return true;
}

/// Solves L y = b in place (b has n entries spaced by `stride`).
inline void forward_substitute(const double* l, int n, double* b, int stride) {
  for (int i = 0; i < n; ++i) {
    const double* row = l + static_cast<long>(i) * n;
    double s = b[static_cast<long>(i) * stride];
    for (int k = 0; k < i; ++k) s -= row[k] * b[static_cast<long>(k) * stride];
    b[static_cast<long>(i) * stride] = s / row[i];
  }
}

/// Solves Lᵀ x = y in place.
inline void back_substitute(const double* l, int n, double* b, int stride) {
  for (int i = n - 1; i >= 0; --i) {
    const double* row = l + static_cast<long>(i) * n;
    const double x = b[static_cast<long>(i) * stride] / row[i];
    b[static_cast<long>(i) * stride] = x;
    for (int k = 0; k < i; ++k) b[static_cast<long>(k) * stride] -= row[k] * x;
  }
}

/// Solves (L Lᵀ) X = B in place for the n×m row-major B (m right-hand sides, columns of B).
inline void cholesky_solve(const double* l, int n, double* b, int m) {
  for (int c = 0; c < m; ++c) {
    forward_substitute(l, n, b + c, m);
    back_substitute(l, n, b + c, m);
  }
}

}  // namespace spheres::estimation::detail
