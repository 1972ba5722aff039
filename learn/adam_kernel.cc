#include "learn/adam_kernel.h"

#include <cmath>
#include <string>

// This file is compiled with -ffp-contract=off and -fno-math-errno (core/CMakeLists.txt): no
// multiply-add is fused on the paths whose ISA has FMA, and std::sqrt vectorises (v ≥ 0, so errno
// is never set).

namespace bipedlab {

namespace {

// one body, compiled for each ISA by the attributes of its callers (always_inline)
__attribute__((always_inline)) inline void adam_body(double* __restrict p, double* __restrict m,
                                                     double* __restrict v,
                                                     const double* __restrict g, std::size_t n,
                                                     const AdamCoefficients& k) {
  const double a1 = 1.0 - k.beta1, a2 = 1.0 - k.beta2;
  for (std::size_t i = 0; i < n; ++i) {
    const double mi = k.beta1 * m[i] + a1 * g[i];
    const double vi = k.beta2 * v[i] + a2 * (g[i] * g[i]);
    m[i] = mi;
    v[i] = vi;
    p[i] -= (k.rate * (mi / k.c1)) / (std::sqrt(vi / k.c2) + k.eps);
  }
}

void adam_baseline(double* p, double* m, double* v, const double* g, std::size_t n,
                   const AdamCoefficients& k) {
  adam_body(p, m, v, g, n, k);
}

#if defined(__x86_64__) && defined(__GNUC__)
#define BIPEDLAB_ADAM_DISPATCH 1
__attribute__((target("avx2"))) void adam_avx2(double* p, double* m, double* v, const double* g,
                                               std::size_t n, const AdamCoefficients& k) {
  adam_body(p, m, v, g, n, k);
}
__attribute__((target("avx512f"))) void adam_avx512(double* p, double* m, double* v,
                                                    const double* g, std::size_t n,
                                                    const AdamCoefficients& k) {
  adam_body(p, m, v, g, n, k);
}
#endif

using Kernel = void (*)(double*, double*, double*, const double*, std::size_t,
                        const AdamCoefficients&);

struct Chosen {
  Kernel kernel;
  const char* path;
};

// the named path's kernel if this CPU has its vector unit, else nullptr
Kernel kernel_for(const std::string& path) {
  if (path == "baseline") return adam_baseline;
#ifdef BIPEDLAB_ADAM_DISPATCH
  __builtin_cpu_init();
  if (path == "avx2" && __builtin_cpu_supports("avx2")) return adam_avx2;
  if (path == "avx512f" && __builtin_cpu_supports("avx512f")) return adam_avx512;
#endif
  return nullptr;
}

Chosen choose() {
  for (const char* path : {"avx512f", "avx2"})  // the widest first
    if (Kernel k = kernel_for(path)) return {k, path};
  return {adam_baseline, "baseline"};
}

const Chosen& chosen() {
  static const Chosen c = choose();
  return c;
}

}  // namespace

void adam_update(double* params, double* m, double* v, const double* g, std::size_t n,
                 const AdamCoefficients& k) {
  chosen().kernel(params, m, v, g, n, k);
}

const char* adam_kernel_path() { return chosen().path; }

bool adam_update_on(const char* path, double* params, double* m, double* v, const double* g,
                    std::size_t n, const AdamCoefficients& k) {
  const Kernel kernel = kernel_for(path);
  if (!kernel) return false;
  kernel(params, m, v, g, n, k);
  return true;
}

}  // namespace bipedlab
