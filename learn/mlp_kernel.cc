#include "learn/mlp_kernel.h"

#include <Eigen/Core>
#include <algorithm>
#include <atomic>
#include <string>

// This file is compiled with -ffp-contract=off (learn/CMakeLists.txt): no multiply-add is fused
// on the paths whose ISA has FMA, so each term is rounded as Eigen's SSE2 product rounds it.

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

// the baseline: Eigen's expressions, as mlp.cc had them
void product_baseline(const double* W, int rows, int depth, const double* A, int cols, double* Z) {
  Eigen::Map<Eigen::MatrixXd>(Z, rows, cols).noalias() =
      Eigen::Map<const Eigen::MatrixXd>(W, rows, depth) *
      Eigen::Map<const Eigen::MatrixXd>(A, depth, cols);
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
__attribute__((target("avx512f"))) void product_avx512(const double* W, int rows, int depth,
                                                       const double* A, int cols, double* Z) {
  typedef double V8 __attribute__((vector_size(64)));
  product_body<V8, 2>(W, rows, depth, A, cols, Z);
}
__attribute__((target("avx512f"))) void outer_avx512(double* G, int rows, int cols, const double* d,
                                                     const double* a) {
  outer_body(G, rows, cols, d, a);
}
#endif

struct Kernels {
  void (*product)(const double*, int, int, const double*, int, double*);
  void (*outer)(double*, int, int, const double*, const double*);
  const char* path;
};

constexpr Kernels kBaseline{product_baseline, outer_baseline, "baseline"};

// the named path's kernels if this CPU has its vector unit, else nullptr
const Kernels* kernels_for(const std::string& path) {
  if (path == "baseline") return &kBaseline;
#ifdef BIPEDLAB_MLP_DISPATCH
  static constexpr Kernels avx2{product_avx2, outer_avx2, "avx2"};
  static constexpr Kernels avx512{product_avx512, outer_avx512, "avx512f"};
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

const char* mlp_kernel_path() { return chosen().load()->path; }

bool set_mlp_kernel_path(const char* path) {
  const Kernels* k = kernels_for(path);
  if (!k) return false;
  chosen().store(k);
  return true;
}

}  // namespace bipedlab
