#include "jobs/identify_routine.h"

#include <algorithm>
#include <cmath>
#include <fstream>
#include <sstream>

#include "core/config.h"

namespace bipedlab {

namespace {

constexpr double kPi = 3.14159265358979323846;
constexpr double kDeg = kPi / 180.0;
constexpr double kRampS = 0.3;  // a sweep's amplitude fades in and out over this long

RoutineSegment::Kind kind_of(const std::string& k) {
  if (k == "sweep") return RoutineSegment::Kind::kSweep;
  if (k == "steps") return RoutineSegment::Kind::kSteps;
  if (k == "gait") return RoutineSegment::Kind::kGait;
  return RoutineSegment::Kind::kHold;
}

JointVector amplitudes(const ConfigNode& n, const RobotDescription& robot) {
  n.expect_object();
  JointVector a = JointVector::Zero();
  for (const auto& item : n.json().items()) {
    const int j = robot.find(item.key());
    if (j < 0) n.at(item.key()).fail("no joint of that name in the robot description");
    a[j] = n.number(item.key(), -90.0, 90.0) * kDeg;
  }
  return a;
}

RoutineSegment segment(const ConfigNode& n, const RobotDescription& robot) {
  RoutineSegment s;
  n.expect_keys({"name", "kind", "duration_s", "freq_hz", "period_s", "joints_deg"});
  s.name = n.string("name");
  s.kind = kind_of(n.choice("kind", {"hold", "sweep", "steps", "gait"}));
  s.duration_s = n.number("duration_s", 0.1, 60.0);
  if (s.kind == RoutineSegment::Kind::kSweep) {
    const std::vector<double> f = n.at("freq_hz").as_numbers(2, 0.05, 5.0);
    s.f0_hz = f[0];
    s.f1_hz = f[1];
  }
  if (s.kind == RoutineSegment::Kind::kSteps) s.period_s = n.number("period_s", 0.1, 10.0);
  if (s.kind == RoutineSegment::Kind::kSweep || s.kind == RoutineSegment::Kind::kSteps)
    s.amplitude = amplitudes(n.at("joints_deg"), robot);
  return s;
}

std::string file_bytes(const std::string& path) {
  std::ifstream in(path, std::ios::binary);
  std::ostringstream ss;
  ss << in.rdbuf();
  return ss.str();
}

// steps `seconds` of robot time with the given targets function (null: no external targets)
bool run_for(ControlLink& link, double seconds, const std::function<JointVector(double)>& target,
             const std::string& name, const RoutineProgress& progress, std::string* why) {
  wire::StateFrame f;
  const int n = static_cast<int>(std::lround(seconds / kControlPeriod));
  for (int k = 0; k < n; ++k) {
    const double t = k * kControlPeriod;
    JointVector q;
    if (target) q = target(t);
    if (!link.step(target ? &q : nullptr, f, why)) return false;
    if (progress && k % 100 == 0) progress(name, t);
  }
  return true;
}

}  // namespace

double Routine::duration_s() const {
  double d = 0.0;
  for (const RoutineSegment& s : segments) d += s.duration_s;
  return d;
}

std::string Routine::default_path() { return resource_path("identify/routine.json"); }

Routine Routine::load(const std::string& path, const RobotDescription& robot) {
  ConfigNode root = ConfigNode::load_file(path);
  root.expect_keys({"format", "version", "name", "comment", "segments"});
  if (root.string("format") != "bipedlab-identify-routine")
    root.at("format").fail("expected \"bipedlab-identify-routine\"");
  root.integer("version", 1, 1);
  Routine r;
  r.name = root.string("name");
  r.path = path;
  r.hash = fnv1a_hex(file_bytes(path));
  const ConfigNode segs = root.at("segments");
  if (segs.size() == 0) segs.fail("expected at least one segment");
  for (std::size_t i = 0; i < segs.size(); ++i) r.segments.push_back(segment(segs.at(i), robot));
  return r;
}

JointVector routine_targets(const RoutineSegment& s, double t, const JointVector& p0) {
  using K = RoutineSegment::Kind;
  if (s.kind == K::kSteps) {
    const double phase = std::fmod(t, s.period_s) / s.period_s;
    return p0 + (phase < 0.5 ? 1.0 : 0.0) * s.amplitude;
  }
  if (s.kind != K::kSweep) return p0;
  // a linear chirp, phase f0 t + (f1 − f0) t² / 2T, faded in and out
  const double T = s.duration_s;
  const double phase = s.f0_hz * t + (s.f1_hz - s.f0_hz) * t * t / (2.0 * T);
  const double fade = std::clamp(std::min(t, T - t) / kRampS, 0.0, 1.0);
  return p0 + fade * std::sin(2.0 * kPi * phase) * s.amplitude;
}

nlohmann::json routine_meta(const Routine& r) {
  nlohmann::json segs = nlohmann::json::array();
  for (const RoutineSegment& s : r.segments)
    segs.push_back({{"name", s.name}, {"duration_s", s.duration_s}});
  return {{"name", r.name}, {"hash", r.hash}, {"segments", segs}};
}

std::string segment_note(const RoutineSegment& s) { return "identify-routine segment " + s.name; }

bool run_routine(ControlLink& link, rec::SessionRecorder& recorder, const Routine& r,
                 const Gait& gait, const RoutineProgress& progress, std::string* why) {
  const JointVector& p0 = gait.postures[0];
  // stand in p0, then every segment from it
  if (!link.send_mode(wire::MODE_STAND, why) || !run_for(link, 0.5, {}, "stand", progress, why))
    return false;
  wire::ModeKind mode = wire::MODE_STAND;
  for (const RoutineSegment& s : r.segments) {
    const bool gait_seg = s.kind == RoutineSegment::Kind::kGait;
    const wire::ModeKind want = gait_seg ? wire::MODE_GAIT : wire::MODE_EXTERNAL;
    if (want != mode && !link.send_mode(want, why)) return false;
    mode = want;
    recorder.note(segment_note(s));
    std::function<JointVector(double)> target;
    if (!gait_seg) target = [&](double t) { return routine_targets(s, t, p0); };
    if (!run_for(link, s.duration_s, target, s.name, progress, why)) return false;
  }
  recorder.note("identify-routine end");
  return link.send_mode(wire::MODE_STAND, why) && run_for(link, 0.5, {}, "stand", progress, why);
}

}  // namespace bipedlab
