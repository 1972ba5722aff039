#include "jobs/identify_output.h"

#include <cmath>
#include <cstdio>

#include "core/config.h"
#include "sim/sim_config.h"

namespace bipedlab {

std::string ident_value_text(double v) {
  char b[64];
  std::snprintf(b, sizeof b, "%.4f", v);
  return b;
}

std::string ident_fitted_text(const FittedParam& p) {
  return ident_value_text(p.fitted) + " ± " +
         (std::isfinite(p.halfwidth) ? ident_value_text(p.halfwidth) : std::string("inf"));
}

nlohmann::json fitted_sim_file(const nlohmann::json& base_overlay, const IdentifyResult& r,
                               const std::string& log) {
  nlohmann::json j = ConfigNode::load_file(sim::SimConfig::default_path()).json();
  j.merge_patch(base_overlay);
  j.merge_patch(r.overlay);
  std::string c = "identified by bipedlab identify from " + log + ":";
  for (const FittedParam& p : r.params)
    c += std::string(" ") + p.param.name + " " + ident_fitted_text(p) +
         (p.determined ? "" : " (poorly determined)") + ";";
  j["comment"] = c;
  return j;
}

PlotSpec identify_trace_plot(const IdentifyLog& log, const IdentifyResult& r,
                             const RobotDescription& robot) {
  constexpr double kDeg = 180.0 / 3.14159265358979323846;
  PlotSpec p;
  p.title = "identify: recorded vs simulated joint angles";
  p.x_label = "time (s)";
  p.y_label = "angle (deg)";
  for (const char* name : {"l_elbow", "l_knee"}) {
    const int j = robot.find(name);
    PlotSeries rec{std::string(name) + " recorded", {}, {}, {}, PlotSeries::Style::kLine};
    PlotSeries b = rec, a = rec;
    b.name = std::string(name) + " sim, start values";
    a.name = std::string(name) + " sim, fitted";
    for (std::size_t k = log.seg_start.front(); k < log.routine_end && k < r.sim_after.size();
         ++k) {
      const double t = log.frames[k].time;
      for (auto* s : {&rec, &b, &a}) s->x.push_back(t);
      rec.y.push_back(joint_angles(robot, log.frames[k])[j] * kDeg);
      b.y.push_back(joint_angles(robot, r.sim_before[k])[j] * kDeg);
      a.y.push_back(joint_angles(robot, r.sim_after[k])[j] * kDeg);
    }
    for (auto* s : {&rec, &b, &a}) p.series.push_back(*s);
  }
  return p;
}

}  // namespace bipedlab
