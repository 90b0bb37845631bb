// The inner loops of the grid posterior over blocks of V (stored M x n, column-major, so that a column
// is one row of V over consecutive arms): each streams a block of arms once and does all its work on it
// while it sits in cache. Each is compiled twice, for the x86-64 baseline and for AVX2 with FMA, and the
// faster one this CPU can run is chosen once at start-up (__builtin_cpu_supports; the environment variable
// GAITOPT_SIMD=baseline forces the baseline, which is how the tests check both); the two give results
// equal to rounding (FMA rounds once where the baseline rounds twice). Hand-written because Eigen's gemv
// and trsm on this shape (many arms, ~100 columns, a matrix that does not fit in cache) are about twice
// as slow, and Eigen's own SIMD path is fixed at compile time for the whole program.
#pragma once

#include <cstddef>

namespace gaitopt::gp::detail {

// out[i] -= sum_j columns[i + j * stride] * x[j], for i < rows and j < count.
void SubtractColumnsTimes(const double* columns, std::ptrdiff_t stride, std::ptrdiff_t rows, std::ptrdiff_t count,
                          const double* x, double* out);

// The same for two vectors at once: out_a -= block * x_a and out_b -= block * x_b, one load of the block.
void SubtractColumnsTimesTwo(const double* columns, std::ptrdiff_t stride, std::ptrdiff_t rows,
                             std::ptrdiff_t count, const double* x_a, const double* x_b, double* out_a,
                             double* out_b);

// In place, for a block of `rows` arms of V^T (column j at block + j * stride): column j becomes
// (column j - sum_{k<j} lower_t[k + j * n] * column k) / lower_t[j + j * n], for j = 0..n-1, which is the
// forward substitution V = L^-1 K(X, arms) done for every arm of the block at once. lower_t is L^T
// (column-major n x n, so that row j of L is contiguous).
void ForwardSubstituteColumns(double* block, std::ptrdiff_t stride, std::ptrdiff_t rows, std::ptrdiff_t n,
                              const double* lower_t);

// out[i] = signal_variance * (1 + r + r^2 / 3) exp(-r), r = |scaled_grid row (begin + i) - x_scaled|, for
// i < count: a Matern 5/2 kernel row over arms already scaled by sqrt(5) / length scale (matern.h).
// scaled_grid is column-major with `stride` rows and `dims` columns. AVX2 only, with glibc's vector exp
// (libmvec, at most 4 ulp): returns false, doing nothing, on a CPU without AVX2 and FMA, where the caller
// uses its own (Eigen's, whose SIMD is fixed at compile time to the x86-64 baseline).
bool MaternRowFast(const double* scaled_grid, std::ptrdiff_t stride, std::ptrdiff_t dims, std::ptrdiff_t begin,
                   std::ptrdiff_t count, const double* x_scaled, double signal_variance, double* out);

// Whether the AVX2 versions are the ones running (for benchmarks to report).
bool UsingAvx2();

}  // namespace gaitopt::gp::detail
