#include "rec/session_recorder.h"

#include <algorithm>
#include <cctype>

namespace bipedlab::rec {

namespace {
// invalid UTF-8 (a note typed in another encoding) is replaced, never thrown
std::string safe_dump(const nlohmann::json& j) {
  return j.dump(-1, ' ', false, nlohmann::json::error_handler_t::replace);
}
}  // namespace

SessionInfo SessionInfo::for_robot(const RobotDescription& robot, const std::string& program) {
  SessionInfo s;
  s.robot_name = robot.name();
  s.robot_hash = robot.hash();
  for (const Joint& j : robot.joints()) s.joints.push_back(j.name);
  s.program = program;
  return s;
}

nlohmann::json SessionInfo::to_json() const {
  nlohmann::json j = {{"robot_name", robot_name}, {"robot_hash", robot_hash}, {"joints", joints},
                      {"program", program},       {"source", source},         {"meta", meta}};
  return j;
}

nlohmann::json EpisodeMarker::to_json() const {
  nlohmann::json j = extra.is_object() ? extra : nlohmann::json::object();
  j["event"] = event == Event::kStart ? "start" : "end";
  j["episode"] = episode;
  if (std::isfinite(reward)) j["reward"] = reward;
  if (steps >= 0) j["steps"] = steps;
  if (event == Event::kEnd) j["fall"] = fall;
  if (std::isfinite(speed_cm_s)) j["speed_cm_s"] = speed_cm_s;
  return j;
}

bool EpisodeMarker::from_json(const nlohmann::json& j, EpisodeMarker& out, std::string* why) {
  auto bad = [&](const std::string& w) {
    if (why) *why = w;
    return false;
  };
  if (!j.is_object()) return bad("an episode marker is a JSON object");
  const auto ev = j.find("event");
  if (ev == j.end() || !ev->is_string() || (*ev != "start" && *ev != "end"))
    return bad("episode marker: \"event\" must be \"start\" or \"end\"");
  const auto ep = j.find("episode");
  if (ep == j.end() || !ep->is_number_integer()) return bad("episode marker: no \"episode\"");
  EpisodeMarker m;
  m.event = *ev == "start" ? Event::kStart : Event::kEnd;
  m.episode = ep->get<int>();
  for (auto it = j.begin(); it != j.end(); ++it) {
    const std::string& k = it.key();
    if (k == "event" || k == "episode") continue;
    if (k == "reward" && it->is_number())
      m.reward = it->get<double>();
    else if (k == "steps" && it->is_number_integer())
      m.steps = it->get<long long>();
    else if (k == "fall" && it->is_boolean())
      m.fall = it->get<bool>();
    else if (k == "speed_cm_s" && it->is_number())
      m.speed_cm_s = it->get<double>();
    else
      m.extra[k] = *it;
  }
  out = m;
  return true;
}

std::string mode_text(int mode) {
  if (!wire::ModeKind_IsValid(mode)) return "mode " + std::to_string(mode);
  std::string s = wire::ModeKind_Name(static_cast<wire::ModeKind>(mode));
  if (s.rfind("MODE_", 0) == 0) s = s.substr(5);
  std::transform(s.begin(), s.end(), s.begin(),
                 [](unsigned char c) { return static_cast<char>(std::tolower(c)); });
  return s;
}

SessionRecorder::SessionRecorder(const std::string& path, const SessionInfo& info,
                                 WriterOptions options)
    : writer_(std::make_unique<LogWriter>(path, info.to_json(), options)) {}

SessionRecorder::~SessionRecorder() { close(); }

bool SessionRecorder::add(RecordType type, const google::protobuf::MessageLite& msg) {
  std::string bytes;
  if (!msg.SerializeToString(&bytes)) return false;
  return writer_->append(type, robot_time(), bytes);
}

bool SessionRecorder::add_json(RecordType type, const nlohmann::json& j) {
  return writer_->append(type, robot_time(), safe_dump(j));
}

bool SessionRecorder::state(const wire::StateFrame& frame) {
  std::string bytes;
  if (!frame.SerializeToString(&bytes)) return false;
  nlohmann::json change;
  {
    std::lock_guard<std::mutex> lk(mu_);
    time_ = frame.time();
    ++frames_;
    const int m = static_cast<int>(frame.mode());
    if (!have_mode_ || m != mode_) {
      change = {{"from", have_mode_ ? nlohmann::json(mode_text(mode_)) : nlohmann::json()},
                {"to", mode_text(m)},
                {"status", frame.status()},
                {"cycle", frame.cycle()}};
      have_mode_ = true;
      mode_ = m;
    }
  }
  bool ok = writer_->append(RecordType::kState, frame.time(), bytes);
  if (!change.is_null())
    ok = writer_->append(RecordType::kModeChange, frame.time(), safe_dump(change)) && ok;
  return ok;
}

bool SessionRecorder::server_info(const wire::ServerInfo& info) {
  return add(RecordType::kServerInfo, info);
}

bool SessionRecorder::mode_command(wire::ModeKind mode) {
  wire::ModeCommand m;
  m.set_mode(mode);
  return add(RecordType::kModeCommand, m);
}

bool SessionRecorder::joint_targets(const wire::JointTargets& targets) {
  return add(RecordType::kJointTargets, targets);
}

bool SessionRecorder::joint_targets(const JointVector& q, double expiry) {
  wire::JointTargets t;
  for (int i = 0; i < kNumJoints; ++i) t.add_q_rad(q[i]);
  t.set_expiry(expiry);
  return joint_targets(t);
}

bool SessionRecorder::posture(const JointVector& q) {
  wire::PostureUpload p;
  for (int i = 0; i < kNumJoints; ++i) p.add_q_rad(q[i]);
  return add(RecordType::kPostureUpload, p);
}

bool SessionRecorder::gait_upload(const std::string& gait_json) {
  wire::GaitUpload g;
  g.set_json(gait_json);
  return add(RecordType::kGaitUpload, g);
}

bool SessionRecorder::servo_write(const wire::ServoWrite& write) {
  return add(RecordType::kServoWrite, write);
}

bool SessionRecorder::sim_control(const wire::SimControl& control) {
  return add(RecordType::kSimControl, control);
}

bool SessionRecorder::episode(const EpisodeMarker& marker) {
  return add_json(RecordType::kEpisode, marker.to_json());
}

bool SessionRecorder::note(const std::string& text) {
  return add_json(RecordType::kNote, {{"text", text}});
}

bool SessionRecorder::flush() { return writer_->flush(); }
bool SessionRecorder::close() { return writer_->close(); }
bool SessionRecorder::ok() const { return writer_->ok(); }
std::string SessionRecorder::error() const { return writer_->error(); }
WriterStats SessionRecorder::stats() const { return writer_->stats(); }
const std::string& SessionRecorder::path() const { return writer_->path(); }

std::uint64_t SessionRecorder::frames() const {
  std::lock_guard<std::mutex> lk(mu_);
  return frames_;
}

double SessionRecorder::robot_time() const {
  std::lock_guard<std::mutex> lk(mu_);
  return time_;
}

}  // namespace bipedlab::rec
