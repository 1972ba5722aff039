#include "learn/mlp_kernel.h"

#include <Eigen/Core>
#include <algorithm>
#include <atomic>
#include <cmath>
#include <cstdint>
#include <string>

// This file is compiled with -ffp-contract=off (learn/CMakeLists.txt): no multiply-add is fused
// on the paths whose ISA has FMA, so each operation is rounded as Eigen's SSE2 code rounds it.

// The vector helpers below take and return AVX vectors; they are always inlined into the
// functions of their own target, so the ABI note GCC gives for them does not apply.
#pragma GCC diagnostic ignored "-Wpsabi"

namespace bipedlab {

namespace {

constexpr int kTileCols = 4;  // output columns per tile

// an unaligned load of a vector
template <typename V>
__attribute__((always_inline)) inline void load(V& v, const double* p) {
  __builtin_memcpy(&v, p, sizeof v);
}

// one tile of Z = W·A: NV·|V| rows from r0, NC columns from c0; the depth is summed in order
// into accumulators that start at 0.0, each term one multiply then one add
template <typename V, int NV, int NC>
__attribute__((always_inline)) inline void product_tile(const double* __restrict W, int rows,
                                                        int depth, const double* __restrict A,
                                                        double* __restrict Z, int r0, int c0) {
  V acc[NC][NV] = {};
  for (int k = 0; k < depth; ++k) {
    const double* w = W + long(k) * rows + r0;
    V wv[NV];  // V: a GCC vector of doubles (8 on AVX-512, 4 on AVX2)
    for (int v = 0; v < NV; ++v) load(wv[v], w + v * int(sizeof(V) / sizeof(double)));
    for (int c = 0; c < NC; ++c) {
      const double a = A[long(c0 + c) * depth + k];
      for (int v = 0; v < NV; ++v) acc[c][v] += wv[v] * a;
    }
  }
  for (int c = 0; c < NC; ++c)
    __builtin_memcpy(Z + long(c0 + c) * rows + r0, acc[c], sizeof acc[c]);
}

// the full tiles' columns of rows r0.. (NC = kTileCols, then the 1-3 left)
template <typename V, int NV>
__attribute__((always_inline)) inline void product_rows(const double* W, int rows, int depth,
                                                        const double* A, int cols, double* Z,
                                                        int r0) {
  int c0 = 0;
  for (; c0 + kTileCols <= cols; c0 += kTileCols)
    product_tile<V, NV, kTileCols>(W, rows, depth, A, Z, r0, c0);
  if (cols - c0 == 3) product_tile<V, NV, 3>(W, rows, depth, A, Z, r0, c0);
  if (cols - c0 == 2) product_tile<V, NV, 2>(W, rows, depth, A, Z, r0, c0);
  if (cols - c0 == 1) product_tile<V, NV, 1>(W, rows, depth, A, Z, r0, c0);
}

// the rows past the last full tile, one entry at a time in the same order
__attribute__((always_inline)) inline void product_rest(const double* __restrict W, int rows,
                                                        int depth, const double* __restrict A,
                                                        int cols, double* __restrict Z, int r0) {
  for (int c = 0; c < cols; ++c)
    for (int i = r0; i < rows; ++i) {
      double s = 0.0;
      for (int k = 0; k < depth; ++k) s += W[long(k) * rows + i] * A[long(c) * depth + k];
      Z[long(c) * rows + i] = s;
    }
}

// one body for every vector path, compiled per ISA by its callers' attributes (always_inline)
template <typename V, int NV>
__attribute__((always_inline)) inline void product_body(const double* W, int rows, int depth,
                                                        const double* A, int cols, double* Z) {
  constexpr int kTileRows = NV * int(sizeof(V) / sizeof(double));
  const int full = rows - rows % kTileRows;
  for (int r0 = 0; r0 < full; r0 += kTileRows) product_rows<V, NV>(W, rows, depth, A, cols, Z, r0);
  product_rest(W, rows, depth, A, cols, Z, full);
}

__attribute__((always_inline)) inline void outer_body(double* __restrict G, int rows, int cols,
                                                      const double* __restrict d,
                                                      const double* __restrict a) {
  for (int k = 0; k < cols; ++k) {
    double* g = G + long(k) * rows;
    const double ak = a[k];
    for (int i = 0; i < rows; ++i) g[i] += ak * d[i];
  }
}

// ---- the sigmoid 1 / (1 + e^−z), as Eigen's SSE2 build computes it ----
// On GCC vectors V of doubles (I: as many 64-bit integers), every operation Eigen's pexp_double
// and pldexp<Packet2d> do, in their order, each rounded alone (no FMA).

// std::min and std::max as Eigen's pmin and pmax on SSE2 are (a NaN in a is kept)
template <typename V>
__attribute__((always_inline)) inline V min_of(V a, V b) {
  return b < a ? b : a;
}
template <typename V>
__attribute__((always_inline)) inline V max_of(V a, V b) {
  return a < b ? b : a;
}

// floor of |a| < 2^52 (or NaN) as Eigen's SSE2 pfloor: round by adding and subtracting 2^52,
// then 1 less where that rounded up
template <typename V>
__attribute__((always_inline)) inline V floor_of(V a) {
  const double limit = 4503599627370496.0;  // 2^52
  const V abs_a = a < 0.0 ? -a : a;
  V r = (abs_a + limit) - limit;
  r = a < 0.0 ? -r : r;
  return r > a ? r - 1.0 : r;
}

// 2^n for integral doubles n in [−1022, 1023]: n + 1023 + 2^52 holds n + 1023 in its low bits
template <typename V, typename I>
__attribute__((always_inline)) inline V pow2(V n) {
  const V biased = n + (1023.0 + 4503599627370496.0);
  I bits;
  __builtin_memcpy(&bits, &biased, sizeof bits);
  bits = (bits - 0x4330000000000000LL) << 52;
  V out;
  __builtin_memcpy(&out, &bits, sizeof out);
  return out;
}

// Eigen's pldexp<Packet2d>: a·2^e with e clamped to ±2099 and split as 2^b·2^b·2^b·2^(e−3b)
template <typename V, typename I>
__attribute__((always_inline)) inline V ldexp_eigen(V a, V e) {
  e = min_of<V>(max_of<V>(e, V{} - 2099.0), V{} + 2099.0);
  e = e == e ? e : V{};            // (a is NaN where e is)
  const V b = floor_of(e * 0.25);  // floor(e / 4)
  const V c = pow2<V, I>(b);
  return ((a * c) * c) * c * pow2<V, I>(e - b - b - b);
}

// Eigen's pexp_double (Cephes' rational approximation), operation for operation
template <typename V, typename I>
__attribute__((always_inline)) inline V exp_eigen(V x0) {
  V x = max_of<V>(min_of<V>(x0, V{} + 709.784), V{} - 709.784);
  const V fx = floor_of(1.4426950408889634073599 * x + 0.5);
  x = x - fx * 0.693145751953125;
  x = x - fx * 1.42860682030941723212e-6;
  const V x2 = x * x;
  V px = 1.26177193074810590878e-4 * x2 + 3.02994407707441961300e-2;  // the same rounding as
  px = px * x2 + 9.99999999999999999910e-1;                           // p0·x2 + p1
  px = px * x;
  V qx = 3.00198505138664455042e-6 * x2 + 2.52448340349684104192e-3;
  qx = qx * x2 + 2.27265548208155028766e-1;
  qx = qx * x2 + 2.00000000000000000009e0;
  x = px / (qx - px);
  x = 2.0 * x + 1.0;
  return max_of<V>(ldexp_eigen<V, I>(x, fx), x0);
}

// z ← 1 / (1 + e^−z): Eigen's packets cover the entries in pairs from the first, a last odd
// entry goes through std::exp, as Eigen's expression on an aligned matrix does
template <typename V, typename I>
__attribute__((always_inline)) inline void sigmoid_body(double* z, long n) {
  constexpr long kLanes = long(sizeof(V) / sizeof(double));
  long i = 0;
  for (; i + kLanes <= n; i += kLanes) {
    V v;
    __builtin_memcpy(&v, z + i, sizeof v);
    v = 1.0 / (1.0 + exp_eigen<V, I>(-v));
    __builtin_memcpy(z + i, &v, sizeof v);
  }
  for (; i + 1 < n; i += 2) {  // the pairs left, on Eigen's own packet width
    typedef double V2 __attribute__((vector_size(16)));
    typedef long long I2 __attribute__((vector_size(16)));
    V2 v;
    __builtin_memcpy(&v, z + i, sizeof v);
    v = 1.0 / (1.0 + exp_eigen<V2, I2>(-v));
    __builtin_memcpy(z + i, &v, sizeof v);
  }
  if (i < n) z[i] = 1.0 / (1.0 + std::exp(-z[i]));
}

// the baseline: Eigen's expressions, as mlp.cc had them
void product_baseline(const double* W, int rows, int depth, const double* A, int cols, double* Z) {
  Eigen::Map<Eigen::MatrixXd>(Z, rows, cols).noalias() =
      Eigen::Map<const Eigen::MatrixXd>(W, rows, depth) *
      Eigen::Map<const Eigen::MatrixXd>(A, depth, cols);
}
void sigmoid_baseline(double* z, long n) {
  Eigen::Map<Eigen::ArrayXd> a(z, n);
  a = (1.0 + (-a).exp()).inverse();
}
void outer_baseline(double* G, int rows, int cols, const double* d, const double* a) {
  Eigen::Map<Eigen::MatrixXd>(G, rows, cols).noalias() +=
      Eigen::Map<const Eigen::VectorXd>(d, rows) *
      Eigen::Map<const Eigen::VectorXd>(a, cols).transpose();
}

#if defined(__x86_64__) && defined(__GNUC__)
#define BIPEDLAB_MLP_DISPATCH 1
__attribute__((target("avx2"))) void product_avx2(const double* W, int rows, int depth,
                                                  const double* A, int cols, double* Z) {
  typedef double V4 __attribute__((vector_size(32)));
  product_body<V4, 2>(W, rows, depth, A, cols, Z);
}
__attribute__((target("avx2"))) void outer_avx2(double* G, int rows, int cols, const double* d,
                                                const double* a) {
  outer_body(G, rows, cols, d, a);
}
__attribute__((target("avx2"))) void sigmoid_avx2(double* z, long n) {
  typedef double V4 __attribute__((vector_size(32)));
  typedef long long I4 __attribute__((vector_size(32)));
  sigmoid_body<V4, I4>(z, n);
}
__attribute__((target("avx512f"))) void product_avx512(const double* W, int rows, int depth,
                                                       const double* A, int cols, double* Z) {
  typedef double V8 __attribute__((vector_size(64)));
  product_body<V8, 2>(W, rows, depth, A, cols, Z);
}
__attribute__((target("avx512f"))) void outer_avx512(double* G, int rows, int cols, const double* d,
                                                     const double* a) {
  outer_body(G, rows, cols, d, a);
}
__attribute__((target("avx512f"))) void sigmoid_avx512(double* z, long n) {
  typedef double V8 __attribute__((vector_size(64)));
  typedef long long I8 __attribute__((vector_size(64)));
  sigmoid_body<V8, I8>(z, n);
}
#endif

struct Kernels {
  void (*product)(const double*, int, int, const double*, int, double*);
  void (*outer)(double*, int, int, const double*, const double*);
  void (*sigmoid)(double*, long);
  const char* path;
};

constexpr Kernels kBaseline{product_baseline, outer_baseline, sigmoid_baseline, "baseline"};

// the named path's kernels if this CPU has its vector unit, else nullptr
const Kernels* kernels_for(const std::string& path) {
  if (path == "baseline") return &kBaseline;
#ifdef BIPEDLAB_MLP_DISPATCH
  static constexpr Kernels avx2{product_avx2, outer_avx2, sigmoid_avx2, "avx2"};
  static constexpr Kernels avx512{product_avx512, outer_avx512, sigmoid_avx512, "avx512f"};
  __builtin_cpu_init();
  if (path == "avx2" && __builtin_cpu_supports("avx2")) return &avx2;
  if (path == "avx512f" && __builtin_cpu_supports("avx512f")) return &avx512;
#endif
  return nullptr;
}

const Kernels* choose() {
  for (const char* path : {"avx512f", "avx2"})  // the widest first
    if (const Kernels* k = kernels_for(path)) return k;
  return &kBaseline;
}

std::atomic<const Kernels*>& chosen() {
  static std::atomic<const Kernels*> c{choose()};
  return c;
}

}  // namespace

void layer_product(const double* W, int rows, int depth, const double* A, int cols, double* Z) {
  const Kernels* k = chosen().load(std::memory_order_relaxed);
  (rows % 8 == 0 && rows > 0 && depth <= kMlpKernelMaxDepth ? k->product : product_baseline)(
      W, rows, depth, A, cols, Z);
}

void add_outer(double* G, int rows, int cols, const double* d, const double* a) {
  chosen().load(std::memory_order_relaxed)->outer(G, rows, cols, d, a);
}

void sigmoid_inplace(double* z, long n) { chosen().load(std::memory_order_relaxed)->sigmoid(z, n); }

const char* mlp_kernel_path() { return chosen().load()->path; }

bool set_mlp_kernel_path(const char* path) {
  const Kernels* k = kernels_for(path);
  if (!k) return false;
  chosen().store(k);
  return true;
}

}  // namespace bipedlab
