#include "learn/residual_gate.h"

#include <algorithm>
#include <cmath>

namespace bipedlab {

namespace {
constexpr int kTiltRate[6] = {0, 1, 2, 6, 7, 8};  // gravity, angular velocity (the full state)
}  // namespace

const ConfigSection<ResidualGate>& ResidualGate::schema() {
  using T = ConfigSection<ResidualGate>;
  static const T t =
      T().number(
             "from", [](auto& c) -> auto& { return c.from; }, 0.0, 100.0,
             "the tilt and rate deviation (RMS of the standardised features) up to which the "
             "residual acts in full")
          .number(
              "to", [](auto& c) -> auto& { return c.to; }, 0.0, 100.0,
              "the deviation from which the residual is off (0: no gate)")
          .number(
              "hold_s", [](auto& c) -> auto& { return c.hold_s; }, 0.0, 60.0,
              "after a deviation of 'to' the residual stays off this long (0: no trip)")
          .number(
              "ramp_s", [](auto& c) -> auto& { return c.ramp_s; }, 0.0, 60.0,
              "after the hold, the residual's way back to full");
  return t;
}

ResidualGate ResidualGate::from_config(const ConfigNode& n) {
  ResidualGate g;
  schema().read(n, g);
  if (g.enabled() && g.to <= g.from)
    n.at("to").fail("must be greater than 'from' (" + std::to_string(g.from) + ")");
  return g;
}

nlohmann::json ResidualGate::to_json() const {
  nlohmann::json j = nlohmann::json::object();
  schema().write(*this, j);
  return j;
}

double ResidualGate::deviation(const Eigen::VectorXd& x, const Standardizer& scaler) {
  double sum = 0.0;
  for (int i : kTiltRate) {
    const double z = (x[i] - scaler.mean[i]) / scaler.scale[i];
    sum += z * z;
  }
  return std::sqrt(sum / 6.0);
}

double ResidualGate::deviation(const Observation& o, const Standardizer& scaler) {
  return deviation(state_vector(StateSet::kFull, o), scaler);
}

double ResidualGate::factor(double d) const {
  if (!enabled()) return 1.0;
  return std::clamp((to - d) / (to - from), 0.0, 1.0);
}

double GateTracker::step(double d, double dt) {
  since_trip_ += dt;
  if (g_.hold_s <= 0.0) return g_.factor(d);
  if (d >= g_.to) since_trip_ = 0.0;
  const double back =
      g_.ramp_s > 0.0 ? (since_trip_ - g_.hold_s) / g_.ramp_s : (since_trip_ >= g_.hold_s ? 1 : 0);
  return std::min(g_.factor(d), std::clamp(back, 0.0, 1.0));
}

}  // namespace bipedlab
