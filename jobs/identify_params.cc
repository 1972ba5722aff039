#include "jobs/identify_params.h"

#include <algorithm>
#include <cmath>
#include <stdexcept>

#include "core/cli.h"

namespace bipedlab {

const std::vector<IdentParam>& ident_params() {
  static const std::vector<IdentParam> kParams = {
      {"strength_scale", "servo", 0.5, 1.5, false, 0.05, 0.05, true,
       "the servos' stall torque against the AX-12+ datasheet's"},
      {"compliance_slope", "servo", 8, 128, true, 4, 4, false,
       "units over which the servos' drive ramps to full (stiffness near the goal)"},
      {"punch", "servo", 0, 128, true, 8, 8, false, "the servos' minimum drive outside the margin"},
      {"speed_lag_s", "servo", 0.0, 0.3, false, 0.01, 0.01, false,
       "how old the present-speed reading is (a 10 ms grid: profiled by shifting)"},
      {"friction_scale", "physics", 0.3, 2.0, false, 0.1, 0.1, true,
       "the floor's (and soles') friction against the model's"},
      {"mass_scale", "physics", 0.7, 1.4, false, 0.05, 0.05, true,
       "the bodies' masses and inertias against the model's"},
      {"overload_time_s", "servo", 0.2, 5.0, false, 0.2, 0.2, false,
       "continuous saturation before a servo's overload error"},
  };
  return kParams;
}

std::string default_ident_params() {
  return "strength_scale,compliance_slope,speed_lag_s,friction_scale,mass_scale";
}

std::vector<IdentParam> parse_ident_params(const std::string& list) {
  std::vector<IdentParam> out;
  std::string known;
  for (const IdentParam& p : ident_params())
    known += (known.empty() ? "" : ", ") + std::string(p.name);
  std::size_t pos = 0;
  while (pos <= list.size()) {
    const std::size_t comma = std::min(list.find(',', pos), list.size());
    const std::string name = list.substr(pos, comma - pos);
    pos = comma + 1;
    auto it = std::find_if(ident_params().begin(), ident_params().end(),
                           [&](const IdentParam& p) { return name == p.name; });
    if (it == ident_params().end())
      throw UsageError("--params: unknown parameter '" + name + "' (expected some of: " + known +
                       ")");
    for (const IdentParam& q : out)
      if (name == q.name) throw UsageError("--params: '" + name + "' given twice");
    out.push_back(*it);
  }
  return out;
}

double get_param(const sim::SimConfig& c, const IdentParam& p) {
  const std::string n = p.name;
  if (n == "strength_scale") return c.strength_scale;
  if (n == "compliance_slope") return c.compliance_slope;
  if (n == "punch") return c.punch;
  if (n == "speed_lag_s") return c.speed_lag_s;
  if (n == "friction_scale") return c.friction_scale;
  if (n == "mass_scale") return c.mass_scale;
  if (n == "overload_time_s") return c.overload_time_s;
  throw std::logic_error("identify: no parameter " + n);
}

void set_param(sim::SimConfig& c, const IdentParam& p, double v) {
  const std::string n = p.name;
  const int iv = static_cast<int>(std::lround(v));
  if (n == "strength_scale")
    c.strength_scale = v;
  else if (n == "compliance_slope")
    c.compliance_slope = iv;
  else if (n == "punch")
    c.punch = iv;
  else if (n == "speed_lag_s")
    c.speed_lag_s = v;
  else if (n == "friction_scale")
    c.friction_scale = v;
  else if (n == "mass_scale")
    c.mass_scale = v;
  else if (n == "overload_time_s")
    c.overload_time_s = v;
  else
    throw std::logic_error("identify: no parameter " + n);
}

nlohmann::json param_overlay(const std::vector<IdentParam>& ps, const std::vector<double>& v) {
  nlohmann::json o = nlohmann::json::object();
  for (std::size_t i = 0; i < ps.size(); ++i) {
    if (ps[i].integer)
      o[ps[i].section][ps[i].name] = std::lround(v[i]);
    else
      o[ps[i].section][ps[i].name] = v[i];
  }
  return o;
}

}  // namespace bipedlab
