// session_recorder: the hook the app, the headless jobs and the experiments record a session
// with — StateFrames, the commands sent, mode changes, episode markers and notes, into a
// crash-safe session log (rec/session_log.h, docs/session-log.md). Every method is thread-safe
// and cheap (a serialization and a buffer append; the disk is written by the log's own thread),
// so it can be called from a control loop, a client's I/O thread or a GUI thread.
#pragma once

#include <cmath>
#include <limits>
#include <memory>
#include <mutex>
#include <nlohmann/json.hpp>
#include <string>
#include <vector>

#include "core/robot.h"
#include "net/bipedlab.pb.h"
#include "rec/session_log.h"

namespace bipedlab::rec {

// what the log's header says about the session
struct SessionInfo {
  std::string robot_name;
  std::string robot_hash;           // RobotDescription::hash() / ServerInfo.robot_hash
  std::vector<std::string> joints;  // joint names, thesis order
  std::string program;              // who recorded, e.g. "bipedlab record"
  std::string source;               // the robot: "embedded sim (lockstep, seed 1)", "HOST:PORT"
  nlohmann::json meta = nlohmann::json::object();  // free: an experiment's config, seed, ...

  // name, hash and joint names of a robot description
  static SessionInfo for_robot(const RobotDescription& robot, const std::string& program);
  nlohmann::json to_json() const;
};

// an episode boundary of a learning run (the experiment database's episodes, in the log)
struct EpisodeMarker {
  enum class Event { kStart, kEnd };
  Event event = Event::kEnd;
  int episode = 0;
  double reward = std::numeric_limits<double>::quiet_NaN();      // end: the return
  long long steps = -1;                                          // end: control steps
  bool fall = false;                                             // end: it ended in a fall
  double speed_cm_s = std::numeric_limits<double>::quiet_NaN();  // end: forward speed
  nlohmann::json extra = nlohmann::json::object();               // anything else

  // {"event": "start"|"end", "episode", "reward", "steps", "fall", "speed_cm_s", ...extra};
  // NaN / negative fields are left out
  nlohmann::json to_json() const;
  // false with the reason for a payload that is not a marker
  static bool from_json(const nlohmann::json& j, EpisodeMarker& out, std::string* why);
};

// "gait" for MODE_GAIT, ... (lower case, without the prefix)
std::string mode_text(int mode);

class SessionRecorder {
 public:
  // creates (truncates) the log and writes its header; throws LogError with a one-line reason
  SessionRecorder(const std::string& path, const SessionInfo& info, WriterOptions options = {});
  ~SessionRecorder();  // close()

  // a StateFrame from the robot (stamped with its robot time); a change of its mode also
  // writes a mode-change record
  bool state(const wire::StateFrame& frame);
  // who the session connected to
  bool server_info(const wire::ServerInfo& info);
  // the commands sent, stamped with the robot time of the newest frame recorded
  bool mode_command(wire::ModeKind mode);
  bool joint_targets(const wire::JointTargets& targets);
  bool joint_targets(const JointVector& q, double expiry);
  bool posture(const JointVector& q);
  bool gait_upload(const std::string& gait_json);
  bool servo_write(const wire::ServoWrite& write);
  bool sim_control(const wire::SimControl& control);
  // episode markers and notes
  bool episode(const EpisodeMarker& marker);
  bool note(const std::string& text);

  // hand what is buffered to the kernel now (the log's thread does it every 50 ms anyway)
  bool flush();
  // flush, sync and close; false if anything failed since the start (error() says what)
  bool close();
  bool ok() const;
  std::string error() const;
  WriterStats stats() const;
  std::uint64_t frames() const;
  const std::string& path() const;
  // the robot time of the newest frame recorded (NaN before the first)
  double robot_time() const;
  LogWriter& writer() { return *writer_; }

 private:
  bool add(RecordType type, const google::protobuf::MessageLite& msg);
  bool add_json(RecordType type, const nlohmann::json& j);
  std::unique_ptr<LogWriter> writer_;
  mutable std::mutex mu_;  // the mode tracking and the robot time
  bool have_mode_ = false;
  int mode_ = 0;
  double time_ = std::numeric_limits<double>::quiet_NaN();
  std::uint64_t frames_ = 0;
};

}  // namespace bipedlab::rec
