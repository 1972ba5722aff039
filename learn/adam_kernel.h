// adam_kernel: Adam's per-parameter update (Kingma & Ba 2015) in one pass over the vectors,
//   m ← β1·m + (1 − β1)·g,  v ← β2·v + (1 − β2)·g²,  θ ← θ − (β·(m/c1)) / (√(v/c2) + ε),
// with c1 = 1 − β1^t, c2 = 1 − β2^t. The widest vector unit the CPU has is chosen once at run
// time (AVX-512, AVX2, else the baseline build's SSE2). Every path does the same IEEE operations
// in the same order with no fused multiply-add, so all give the same bits: a seeded run is the
// same on any x86-64, and the same as the Eigen expression this replaced.
#pragma once

#include <cstddef>

namespace bipedlab {

struct AdamCoefficients {
  double beta1, beta2;  // the moments' decay
  double rate;          // β
  double c1, c2;        // the bias corrections 1 − β1^t, 1 − β2^t
  double eps;
};

void adam_update(double* params, double* m, double* v, const double* g, std::size_t n,
                 const AdamCoefficients& k);

// the path adam_update takes on this CPU: "avx512f", "avx2" or "baseline"
const char* adam_kernel_path();

// adam_update on the named path (tests: every path against the baseline); false, and nothing
// changed, if the path is unknown or this CPU does not have its vector unit
bool adam_update_on(const char* path, double* params, double* m, double* v, const double* g,
                    std::size_t n, const AdamCoefficients& k);

}  // namespace bipedlab
