#include "server/gp/detail/stream_kernels.h"

#include <cstdlib>
#include <string_view>

#if defined(__x86_64__)
#include <immintrin.h>
#endif

// The vector helpers below are always inlined, so the ABI of passing a 32-byte vector by value (which GCC
// warns differs with and without AVX) never applies.
#pragma GCC diagnostic ignored "-Wpsabi"

namespace gaitopt::gp::detail {
namespace {

using Index = std::ptrdiff_t;

// The bodies, inlined into a baseline and an AVX2 + FMA function each (a function may inline one built
// for a subset of its instruction set). Eight columns per sweep over `out`, which stays in L1, so that each
// element of the block is loaded once and eight streams run at once.
[[gnu::always_inline]] inline void SubtractBody(const double* columns, Index stride, Index rows, Index count,
                                                const double* x, double* out) {
  constexpr Index kWidth = 8;
  Index j = 0;
  for (; j + kWidth <= count; j += kWidth) {
    const double* c = columns + j * stride;
    const double x0 = x[j], x1 = x[j + 1], x2 = x[j + 2], x3 = x[j + 3];
    const double x4 = x[j + 4], x5 = x[j + 5], x6 = x[j + 6], x7 = x[j + 7];
    for (Index i = 0; i < rows; ++i) {
      out[i] -= c[i] * x0 + c[i + stride] * x1 + c[i + 2 * stride] * x2 + c[i + 3 * stride] * x3 +
                c[i + 4 * stride] * x4 + c[i + 5 * stride] * x5 + c[i + 6 * stride] * x6 + c[i + 7 * stride] * x7;
    }
  }
  for (; j < count; ++j) {
    const double* c = columns + j * stride;
    const double xj = x[j];
    for (Index i = 0; i < rows; ++i) out[i] -= c[i] * xj;
  }
}

[[gnu::always_inline]] inline void SubtractTwoBody(const double* columns, Index stride, Index rows, Index count,
                                                   const double* x_a, const double* x_b, double* out_a,
                                                   double* out_b) {
  constexpr Index kWidth = 4;
  Index j = 0;
  for (; j + kWidth <= count; j += kWidth) {
    const double* c = columns + j * stride;
    const double a0 = x_a[j], a1 = x_a[j + 1], a2 = x_a[j + 2], a3 = x_a[j + 3];
    const double b0 = x_b[j], b1 = x_b[j + 1], b2 = x_b[j + 2], b3 = x_b[j + 3];
    for (Index i = 0; i < rows; ++i) {
      const double c0 = c[i], c1 = c[i + stride], c2 = c[i + 2 * stride], c3 = c[i + 3 * stride];
      out_a[i] -= c0 * a0 + c1 * a1 + c2 * a2 + c3 * a3;
      out_b[i] -= c0 * b0 + c1 * b1 + c2 * b2 + c3 * b3;
    }
  }
  for (; j < count; ++j) {
    const double* c = columns + j * stride;
    for (Index i = 0; i < rows; ++i) {
      out_a[i] -= c[i] * x_a[j];
      out_b[i] -= c[i] * x_b[j];
    }
  }
}

// Four doubles as one value: GCC's and clang's vector extension, which compiles to one AVX2 register in
// the AVX2 build and to two SSE2 registers in the baseline one.
typedef double Quad __attribute__((vector_size(32), aligned(8), may_alias));

[[gnu::always_inline]] inline Quad LoadQuad(const double* at) { return *reinterpret_cast<const Quad*>(at); }
[[gnu::always_inline]] inline void StoreQuad(double* at, const Quad& value) { *reinterpret_cast<Quad*>(at) = value; }

constexpr Index kPanel = 4;  // output columns per panel

// Panel [j0, j0 + 4) of the forward substitution for rows [i, i + 8): the eight-by-four tile of the output
// is held in registers while every column before the panel is subtracted from it (two loads and four
// broadcasts per eight fused multiply-adds, so that the multiply-adds, not the loads, set the pace), then
// the panel's own triangle is solved in the registers and the tile is stored once.
[[gnu::always_inline]] inline void ForwardTile(double* block, Index stride, Index i, Index j0, Index n,
                                               const double* lower_t) {
  Quad low[kPanel], high[kPanel];
  for (Index c = 0; c < kPanel; ++c) {
    low[c] = LoadQuad(block + (j0 + c) * stride + i);
    high[c] = LoadQuad(block + (j0 + c) * stride + i + 4);
  }
  const double* row0 = lower_t + j0 * n;
  const double* row1 = row0 + n;
  const double* row2 = row1 + n;
  const double* row3 = row2 + n;
  for (Index k = 0; k < j0; ++k) {
    const Quad a = LoadQuad(block + k * stride + i);
    const Quad b = LoadQuad(block + k * stride + i + 4);
    low[0] -= a * row0[k];
    high[0] -= b * row0[k];
    low[1] -= a * row1[k];
    high[1] -= b * row1[k];
    low[2] -= a * row2[k];
    high[2] -= b * row2[k];
    low[3] -= a * row3[k];
    high[3] -= b * row3[k];
  }
  const double* rows[kPanel] = {row0, row1, row2, row3};
  for (Index c = 0; c < kPanel; ++c) {
    for (Index e = 0; e < c; ++e) {
      low[c] -= low[e] * rows[c][j0 + e];
      high[c] -= high[e] * rows[c][j0 + e];
    }
    const double inverse = 1.0 / rows[c][j0 + c];
    low[c] *= inverse;
    high[c] *= inverse;
    StoreQuad(block + (j0 + c) * stride + i, low[c]);
    StoreQuad(block + (j0 + c) * stride + i + 4, high[c]);
  }
}

// One column j of the forward substitution for rows [begin, rows), one row at a time (the tail of a panel
// sweep, and the columns after the last whole panel).
[[gnu::always_inline]] inline void ForwardColumnRows(double* block, Index stride, Index begin, Index rows, Index j,
                                                     Index n, const double* lower_t) {
  const double* row = lower_t + j * n;
  double* out = block + j * stride;
  const double inverse = 1.0 / row[j];
  for (Index i = begin; i < rows; ++i) {
    double value = out[i];
    for (Index k = 0; k < j; ++k) value -= block[k * stride + i] * row[k];
    out[i] = value * inverse;
  }
}

// Column j becomes (column j - sum_{k<j} L(j, k) column k) / L(j, j), two columns per sweep sharing every
// load of the columns before them: the baseline's version (with two-lane SSE2 registers the tiles below
// spill and run several times slower).
[[gnu::always_inline]] inline void ForwardSweepBody(double* block, Index stride, Index rows, Index n,
                                                    const double* lower_t) {
  Index j = 0;
  for (; j + 2 <= n; j += 2) {
    double* out_a = block + j * stride;
    double* out_b = out_a + stride;
    const double* row_a = lower_t + j * n;
    const double* row_b = row_a + n;
    SubtractTwoBody(block, stride, rows, j, row_a, row_b, out_a, out_b);
    const double inverse_a = 1.0 / row_a[j];
    const double link = row_b[j];  // L(j+1, j): column j+1 also takes column j once it is final
    const double inverse_b = 1.0 / row_b[j + 1];
    for (Index i = 0; i < rows; ++i) {
      const double a = out_a[i] * inverse_a;
      out_a[i] = a;
      out_b[i] = (out_b[i] - link * a) * inverse_b;
    }
  }
  if (j < n) {
    double* out = block + j * stride;
    const double* row = lower_t + j * n;
    SubtractBody(block, stride, rows, j, row, out);
    const double inverse = 1.0 / row[j];
    for (Index i = 0; i < rows; ++i) out[i] *= inverse;
  }
}

// The same, panel by panel of four columns in register tiles (the AVX2 version).
[[gnu::always_inline]] inline void ForwardBody(double* block, Index stride, Index rows, Index n,
                                               const double* lower_t) {
  const Index whole_rows = rows / 8 * 8;
  Index j0 = 0;
  for (; j0 + kPanel <= n; j0 += kPanel) {
    for (Index i = 0; i < whole_rows; i += 8) ForwardTile(block, stride, i, j0, n, lower_t);
    for (Index c = 0; c < kPanel; ++c) ForwardColumnRows(block, stride, whole_rows, rows, j0 + c, n, lower_t);
  }
  for (; j0 < n; ++j0) ForwardColumnRows(block, stride, 0, rows, j0, n, lower_t);
}

void SubtractBaseline(const double* columns, Index stride, Index rows, Index count, const double* x, double* out) {
  SubtractBody(columns, stride, rows, count, x, out);
}
void SubtractTwoBaseline(const double* columns, Index stride, Index rows, Index count, const double* x_a,
                         const double* x_b, double* out_a, double* out_b) {
  SubtractTwoBody(columns, stride, rows, count, x_a, x_b, out_a, out_b);
}
void ForwardBaseline(double* block, Index stride, Index rows, Index n, const double* lower_t) {
  ForwardSweepBody(block, stride, rows, n, lower_t);
}

#if defined(__x86_64__)
#define GAITOPT_HAVE_AVX2_CLONES 1
[[gnu::target("avx2,fma")]] void SubtractAvx2(const double* columns, Index stride, Index rows, Index count,
                                              const double* x, double* out) {
  SubtractBody(columns, stride, rows, count, x, out);
}
[[gnu::target("avx2,fma")]] void SubtractTwoAvx2(const double* columns, Index stride, Index rows, Index count,
                                                 const double* x_a, const double* x_b, double* out_a,
                                                 double* out_b) {
  SubtractTwoBody(columns, stride, rows, count, x_a, x_b, out_a, out_b);
}
[[gnu::target("avx2,fma")]] void ForwardAvx2(double* block, Index stride, Index rows, Index n,
                                             const double* lower_t) {
  ForwardBody(block, stride, rows, n, lower_t);
}
#endif

// glibc's AVX2 exp of four doubles (libmvec, the x86-64 vector function ABI name of exp for 4 lanes).
extern "C" [[gnu::target("avx2")]] Quad _ZGVdN4v_exp(Quad x);

[[gnu::target("avx2,fma")]] void MaternRowAvx2(const double* grid, Index stride, Index dims, Index begin,
                                               Index count, const double* x, double signal_variance,
                                               double* out) {
  const double third = 1.0 / 3.0;
  Index i = 0;
  for (; i + 4 <= count; i += 4) {
    Quad sum = {0.0, 0.0, 0.0, 0.0};
    for (Index d = 0; d < dims; ++d) {
      // A direct load (Quad may alias doubles), not LoadQuad: clang wants every function that passes an AVX
      // vector to have AVX, and a copy through memory stalls the loop on store forwarding.
      const Quad difference = *reinterpret_cast<const Quad*>(grid + d * stride + begin + i) - x[d];
      sum += difference * difference;
    }
    // One vsqrtpd (correctly rounded, as the scalar sqrt is) rather than four scalar ones and the lane moves.
    const Quad r = reinterpret_cast<Quad>(_mm256_sqrt_pd(reinterpret_cast<__m256d>(sum)));
    *reinterpret_cast<Quad*>(out + i) = signal_variance * (1.0 + r + r * r * third) * _ZGVdN4v_exp(-r);
  }
  for (; i < count; ++i) {
    double sum = 0.0;
    for (Index d = 0; d < dims; ++d) {
      const double difference = grid[d * stride + begin + i] - x[d];
      sum += difference * difference;
    }
    const double r = __builtin_sqrt(sum);
    out[i] = signal_variance * (1.0 + r + r * r * third) * __builtin_exp(-r);
  }
}

struct Kernels {
  decltype(&SubtractBaseline) subtract = SubtractBaseline;
  decltype(&SubtractTwoBaseline) subtract_two = SubtractTwoBaseline;
  decltype(&ForwardBaseline) forward = ForwardBaseline;
  bool avx2 = false;
};

const Kernels& Chosen() {
  static const Kernels kernels = [] {
    Kernels chosen;
#ifdef GAITOPT_HAVE_AVX2_CLONES
    __builtin_cpu_init();
    const char* forced = std::getenv("GAITOPT_SIMD");  // "baseline": the x86-64 baseline code (tests run both)
    const bool baseline = forced != nullptr && std::string_view(forced) == "baseline";
    if (!baseline && __builtin_cpu_supports("avx2") && __builtin_cpu_supports("fma")) {
      chosen.subtract = SubtractAvx2;
      chosen.subtract_two = SubtractTwoAvx2;
      chosen.forward = ForwardAvx2;
      chosen.avx2 = true;
    }
#endif
    return chosen;
  }();
  return kernels;
}

}  // namespace

void SubtractColumnsTimes(const double* columns, Index stride, Index rows, Index count, const double* x,
                          double* out) {
  Chosen().subtract(columns, stride, rows, count, x, out);
}

void SubtractColumnsTimesTwo(const double* columns, Index stride, Index rows, Index count, const double* x_a,
                             const double* x_b, double* out_a, double* out_b) {
  Chosen().subtract_two(columns, stride, rows, count, x_a, x_b, out_a, out_b);
}

void ForwardSubstituteColumns(double* block, Index stride, Index rows, Index n, const double* lower_t) {
  Chosen().forward(block, stride, rows, n, lower_t);
}

bool MaternRowFast(const double* scaled_grid, Index stride, Index dims, Index begin, Index count,
                   const double* x_scaled, double signal_variance, double* out) {
#ifdef GAITOPT_HAVE_AVX2_CLONES
  if (!Chosen().avx2) return false;
  MaternRowAvx2(scaled_grid, stride, dims, begin, count, x_scaled, signal_variance, out);
  return true;
#else
  return false;
#endif
}

bool UsingAvx2() { return Chosen().avx2; }

}  // namespace gaitopt::gp::detail
