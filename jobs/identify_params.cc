#include "jobs/identify_params.h"

#include <algorithm>
#include <cmath>
#include <stdexcept>

#include "core/cli.h"

namespace bipedlab {

const std::vector<IdentParam>& ident_params() {
  static const std::vector<IdentParam> kParams = {
      {"strength_scale", "/servo/strength_scale", 0.5, 1.5, false, 0.05, 0.05, true,
       "the servos' stall torque against the AX-12+ datasheet's"},
      {"strength_arms", "/servo/group_strength/arms", 0.5, 1.5, false, 0.05, 0.05, true,
       "the arm servos' strength on top of strength_scale"},
      {"strength_hips", "/servo/group_strength/hips", 0.5, 1.5, false, 0.05, 0.05, true,
       "the hip servos' strength on top of strength_scale"},
      {"strength_knees", "/servo/group_strength/knees", 0.5, 1.5, false, 0.05, 0.05, true,
       "the knee servos' strength on top of strength_scale"},
      {"strength_ankles", "/servo/group_strength/ankles", 0.5, 1.5, false, 0.05, 0.05, true,
       "the ankle servos' strength on top of strength_scale"},
      {"compliance_slope", "/servo/compliance_slope", 8, 128, true, 4, 4, false,
       "units over which the servos' drive ramps to full (stiffness near the goal)"},
      {"punch", "/servo/punch", 0, 128, true, 8, 8, false,
       "the servos' minimum drive outside the margin"},
      {"speed_lag_s", "/servo/speed_lag_s", 0.0, 0.3, false, 0.01, 0.01, false,
       "how old the present-speed reading is (a 10 ms grid: profiled by shifting)"},
      {"friction_scale", "/physics/friction_scale", 0.3, 2.0, false, 0.1, 0.1, true,
       "the floor's (and soles') friction against the model's"},
      {"mass_scale", "/physics/mass_scale", 0.7, 1.4, false, 0.05, 0.05, true,
       "the bodies' masses and inertias against the model's"},
      {"joint_damping_scale", "/physics/joint_damping_scale", 0.3, 3.0, false, 0.1, 0.15, true,
       "the joints' (gears') viscous damping against the model's"},
      {"joint_friction_scale", "/physics/joint_friction_scale", 0.3, 3.0, false, 0.1, 0.15, true,
       "the joints' (gears') dry friction against the model's"},
      {"overload_time_s", "/servo/overload_time_s", 0.2, 5.0, false, 0.2, 0.2, false,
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

namespace {

// the sim config's field of a real-valued parameter, or null for an integer one
double* real_field(sim::SimConfig& c, const std::string& n) {
  for (std::size_t k = 0; k < sim::kServoGroups.size(); ++k)
    if (n == std::string("strength_") + sim::kServoGroups[k]) return &c.group_strength[k];
  if (n == "strength_scale") return &c.strength_scale;
  if (n == "speed_lag_s") return &c.speed_lag_s;
  if (n == "friction_scale") return &c.friction_scale;
  if (n == "mass_scale") return &c.mass_scale;
  if (n == "joint_damping_scale") return &c.joint_damping_scale;
  if (n == "joint_friction_scale") return &c.joint_friction_scale;
  if (n == "overload_time_s") return &c.overload_time_s;
  return nullptr;
}

int* int_field(sim::SimConfig& c, const std::string& n) {
  if (n == "compliance_slope") return &c.compliance_slope;
  if (n == "punch") return &c.punch;
  throw std::logic_error("identify: no parameter " + n);
}

}  // namespace

double get_param(const sim::SimConfig& c, const IdentParam& p) {
  sim::SimConfig copy = c;
  if (double* f = real_field(copy, p.name)) return *f;
  return *int_field(copy, p.name);
}

void set_param(sim::SimConfig& c, const IdentParam& p, double v) {
  if (double* f = real_field(c, p.name))
    *f = v;
  else
    *int_field(c, p.name) = static_cast<int>(std::lround(v));
}

nlohmann::json param_overlay(const std::vector<IdentParam>& ps, const std::vector<double>& v) {
  nlohmann::json o = nlohmann::json::object();
  for (std::size_t i = 0; i < ps.size(); ++i) {
    const nlohmann::json::json_pointer at(ps[i].path);
    if (ps[i].integer)
      o[at] = std::lround(v[i]);
    else
      o[at] = v[i];
  }
  return o;
}

}  // namespace bipedlab
