#include "core/gait.h"

#include <cmath>
#include <sstream>

#include "core/config.h"

namespace bipedlab {

namespace {
constexpr double kDegToRad = 3.14159265358979323846 / 180.0;

std::string deg_text(double v) {
  std::ostringstream s;
  s << v;
  return s.str();
}
}  // namespace

std::string Gait::default_path() { return resource_path("gaits/initial.json"); }

namespace {
Gait from_config(const ConfigNode& root, const std::string& path, const RobotDescription& robot);
}

Gait Gait::load(const std::string& path, const RobotDescription& robot) {
  return from_config(ConfigNode::load_file(path), path, robot);
}

Gait Gait::parse(const std::string& text, const std::string& origin,
                 const RobotDescription& robot) {
  return from_config(ConfigNode::parse(text, origin), origin, robot);
}

namespace {
Gait from_config(const ConfigNode& root, const std::string& path, const RobotDescription& robot) {
  root.expect_keys(
      {"format", "version", "name", "intervals", "interval_s", "postures_deg", "comment"});
  if (root.string("format") != "bipedlab-gait")
    root.at("format").fail("expected \"bipedlab-gait\"");
  root.integer("version", 1, 1);
  Gait g;
  g.source = path;
  g.name = root.string("name");
  g.intervals = static_cast<int>(root.integer("intervals", 1, 1000));
  g.interval_s = root.number("interval_s", 0.01, 10.0);
  ConfigNode postures = root.at("postures_deg");
  postures.expect_keys({"p0", "p1", "p2", "p3", "p4"});
  for (int k = 0; k <= Gait::kPostures; ++k) {
    std::string key = "p" + std::to_string(k);
    ConfigNode p = postures.at(key);
    p.expect_object();
    // joints a posture does not list keep their p0 value (p0's unlisted joints are 0°)
    JointVector q = k == 0 ? JointVector::Zero() : g.postures[0];
    for (auto it = p.json().begin(); it != p.json().end(); ++it) {
      ConfigNode v = p.at(it.key());
      int idx = robot.find(it.key());
      if (idx < 0) v.fail("unknown joint name");
      double deg = v.as_number(-360.0, 360.0);
      const Joint& j = robot.joint(idx);
      if (deg * kDegToRad < j.min_rad - 1e-9 || deg * kDegToRad > j.max_rad + 1e-9)
        v.fail(deg_text(deg) + "° is outside the joint's limits [" +
               deg_text(j.min_rad / kDegToRad) + ", " + deg_text(j.max_rad / kDegToRad) + "]");
      q[idx] = deg * kDegToRad;
    }
    g.postures[static_cast<std::size_t>(k)] = q;
  }
  return g;
}
}  // namespace

JointVector Gait::sample(long long n) const {
  if (n < 0) n = 0;
  const long long seg = n / intervals;  // which posture-to-posture segment
  const int j = static_cast<int>(n % intervals);
  const int k = static_cast<int>(seg % kPostures);  // 0..3: towards p1..p4
  // first cycle: p0 → p1; later cycles resume from the last posture p4 → p1
  const JointVector& from = (k == 0) ? (seg == 0 ? postures[0] : postures[kPostures])
                                     : postures[static_cast<std::size_t>(k)];
  const JointVector& to = postures[static_cast<std::size_t>(k + 1)];
  // eq. 5.3: u = ((N_i - j) p_{i-1} + j p_i) / N_i
  return (static_cast<double>(intervals - j) * from + static_cast<double>(j) * to) /
         static_cast<double>(intervals);
}

JointVector Gait::at_time(double t) const {
  // the small epsilon keeps an instant that lands on an interval boundary in the new interval
  return sample(static_cast<long long>(std::floor(t / interval_s + 1e-9)));
}

}  // namespace bipedlab
