// mlp_kernel: the dense products of an MLP's layers on the CPU's widest vector unit, chosen once
// at run time (AVX-512, AVX2, else the baseline build's SSE2), as learn/adam_kernel.h does for
// Adam. Matrices are column-major.
//   layer_product: Z = W·A, each entry the sum over the depth in order from 0.0, one multiply
//     then one add per term (no fused multiply-add). Eigen's product on the baseline build sums
//     in the same order for the shapes the vector paths take (below; the hidden layers of the
//     thesis's actor and critic are 240 and 480 × 47), so every path gives the bits the Eigen
//     code gave (tests/learn/test_mlp_kernel.cc: per shape, and over seeded replay steps).
//   add_outer: G += d·aᵀ, one multiply and one add per entry: the same bits on every path.
//   sigmoid_inplace: z ← 1 / (1 + e^−z) with Eigen's own exp (its SSE2 pexp_double, operation for
//     operation, and std::exp for an odd last entry), so the bits of Eigen's expression on a
//     matrix Eigen allocated (aligned).
// The baseline path is Eigen's own expression (the code these kernels replaced).
#pragma once

namespace bipedlab {

// layer_product takes its vector paths for a multiple of 8 rows (outputs of a layer) and up to
// this depth (its inputs): shapes where Eigen's baseline product sums in the same order. Others
// stay Eigen's: it reduces one row as a dot product, and a few left-over rows or a deep column
// in orders of its own that the vector paths do not copy.
constexpr int kMlpKernelMaxDepth = 64;

void layer_product(const double* W, int rows, int depth, const double* A, int cols, double* Z);
void add_outer(double* G, int rows, int cols, const double* d, const double* a);
void sigmoid_inplace(double* z, long n);

// the path the kernels take: "avx512f", "avx2" or "baseline"
const char* mlp_kernel_path();
// bench and tests: force a path for the whole process; false, and nothing changed, if the path
// is unknown or this CPU does not have its vector unit
bool set_mlp_kernel_path(const char* path);

}  // namespace bipedlab
