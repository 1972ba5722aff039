#include "jobs/identify_log.h"

#include <algorithm>
#include <cmath>
#include <nlohmann/json.hpp>

#include "core/ax12.h"
#include "core/cli.h"
#include "rec/replay.h"

namespace bipedlab {

namespace {

constexpr double kMinShare = 0.3;  // a segment moves each commanded joint ≥ 30 % of its command

// the log's header must name this robot and this routine
void check_header(const rec::LogReader& log, const RobotDescription& robot, const Routine& r) {
  const std::string hash = log.header().robot_hash();
  if (hash != robot.hash())
    throw UsageError(log.path() + ": recorded with robot description " +
                     (hash.empty() ? std::string("(none)") : hash) + ", not this robot's " +
                     robot.hash() + " (" + robot.source() + ")");
  const nlohmann::json& meta = log.header().info.value("meta", nlohmann::json::object());
  if (!meta.is_object() || !meta.contains("identify_routine"))
    throw UsageError(log.path() +
                     ": no identification routine in this log (record one with "
                     "identify-routine)");
  const std::string h = meta["identify_routine"].value("hash", "");
  if (h != r.hash)
    throw UsageError(log.path() + ": recorded with routine " + h + ", not " + r.path + " (" +
                     r.hash + ")");
}

// the segment a note opens, or -1
int segment_of(const std::string& payload, const Routine& r) {
  const nlohmann::json j = nlohmann::json::parse(payload, nullptr, false);
  if (!j.is_object()) return -1;
  const std::string text = j.value("text", "");
  for (std::size_t i = 0; i < r.segments.size(); ++i)
    if (text == segment_note(r.segments[i])) return static_cast<int>(i);
  if (text == "identify-routine end") return static_cast<int>(r.segments.size());
  return -1;
}

double median_voltage(const std::vector<RawState>& f, std::size_t a, std::size_t b) {
  std::vector<double> v;
  for (std::size_t k = a; k < b; ++k) v.push_back(ax12::volts_from_raw(f[k].servos[0].voltage));
  if (v.empty()) return 12.0;
  std::nth_element(v.begin(), v.begin() + static_cast<long>(v.size() / 2), v.end());
  return v[v.size() / 2];
}

}  // namespace

Excitation excitation(const std::vector<RawState>& frames, std::size_t a, std::size_t b,
                      const RoutineSegment& s, const RobotDescription& robot) {
  Excitation e;
  for (int j = 0; j < kNumJoints; ++j) {
    const double cmd = std::fabs(s.amplitude[j]) * (s.kind == RoutineSegment::Kind::kSweep ? 2 : 1);
    if (cmd < 1e-6) continue;
    double lo = 1e9, hi = -1e9;
    for (std::size_t k = a; k < b; ++k) {
      const double q = joint_angles(robot, frames[k])[j];
      lo = std::min(lo, q);
      hi = std::max(hi, q);
    }
    const double share = b > a ? (hi - lo) / cmd : 0.0;
    if (share < e.share) e = {j, share};
  }
  return e;
}

IdentifyLog read_identify_log(const std::string& path, const RobotDescription& robot,
                              const Routine& routine) {
  std::unique_ptr<rec::LogReader> log;
  try {
    log = std::make_unique<rec::LogReader>(path);
  } catch (const rec::LogError& e) {
    throw UsageError(e.what());
  }
  check_header(*log, robot, routine);
  IdentifyLog out;
  out.path = path;
  const std::size_t nseg = routine.segments.size();
  std::vector<long> start(nseg + 1, -1);
  rec::LogRecord r;
  wire::StateFrame f;
  while (log->next(r)) {
    if (r.kind() == rec::RecordType::kNote) {
      const int s = segment_of(r.payload, routine);
      if (s >= 0 && start[static_cast<std::size_t>(s)] < 0)
        start[static_cast<std::size_t>(s)] = static_cast<long>(out.frames.size());
    }
    if (r.kind() != rec::RecordType::kState || !f.ParseFromString(r.payload)) continue;
    if (!out.frames.empty() && f.time() < out.frames.back().time)
      throw UsageError(path + ": the robot was reset at t = " + std::to_string(f.time()) +
                       " s; identify replays one run without resets");
    out.frames.push_back(rec::raw_from_frame(f));
  }
  out.stop = log->stop();
  if (start[nseg] < 0) start[nseg] = static_cast<long>(out.frames.size());  // a cut log
  for (std::size_t i = 0; i < nseg; ++i)
    if (start[i] < 0 || (start[i + 1] >= 0 && start[i + 1] - start[i] < 10))
      throw UsageError(path + ": segment " + routine.segments[i].name +
                       " of the routine is missing (the log stops before it or was cut)");
  for (std::size_t i = 0; i <= nseg; ++i)
    out.seg_start.push_back(static_cast<std::size_t>(start[i]));
  out.routine_end = out.seg_start.back();
  out.seg_start.pop_back();
  for (std::size_t i = 0; i < nseg; ++i) {
    const std::size_t b = i + 1 < nseg ? out.seg_start[i + 1] : out.routine_end;
    const Excitation e = excitation(out.frames, out.seg_start[i], b, routine.segments[i], robot);
    if (e.share < kMinShare)
      throw UsageError(path + ": segment " + routine.segments[i].name +
                       " lacks its excitation: " + robot.joint(e.joint).name + " moved " +
                       std::to_string(static_cast<int>(std::lround(100 * e.share))) +
                       " % of its command (a robot held or relaxed?)");
  }
  out.voltage = median_voltage(out.frames, out.seg_start[0], out.routine_end);
  return out;
}

}  // namespace bipedlab
