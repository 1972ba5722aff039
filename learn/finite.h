// finite: a whole weight vector checked for NaN and ±inf in one vectorised pass. Its sum is
// finite exactly when every entry is, but for sums past ±1.8e308 (weights that large are as
// broken as a NaN). Eigen's allFinite() compares x − x with itself entry by entry, which took
// a sixth of the learner thread's time when run on every network after every replay step
// (docs/performance.md).
#pragma once

#include <cmath>

namespace bipedlab {

template <class Vector>
bool all_finite(const Vector& v) {
  return std::isfinite(v.sum());
}

}  // namespace bipedlab
