// policy_commands: `bipedlab --headless fit-ip` and `bipedlab --headless walk` (usage in
// bipedlab_main.cc), and the robot session every learning command opens: the embedded
// lockstep simulator, or a resident given by --connect HOST:PORT.
#pragma once

#include <memory>
#include <string>

#include "core/cli.h"
#include "core/gait.h"
#include "core/robot.h"
#include "jobs/control_link.h"
#include "jobs/learned_policy.h"
#include "jobs/open_robot.h"
#include "jobs/operated_link.h"
#include "rec/session_recorder.h"

namespace bipedlab {

class EmbeddedRobot;

// the shared key from --key FILE (or the default key file); UsageError when unreadable
std::string load_key_arg(const Args& args);
// --tls auto|on|off: how a command reaches the resident of --connect (net/tls.h)
net::TlsMode tls_arg(const Args& args);
// --estimator FILE of a command whose embedded robot it configures: the file made absolute and
// checked (ConfigError); "" without it. UsageError with --connect (a resident reads its own)
std::string estimator_arg(const Args& args);
// --sim-config FILE: the embedded robot's sim.json or a merge patch on resources/robot/sim.json
// (e.g. identify's --overlay), checked whole (ConfigError: exit 2); none: an empty patch
nlohmann::json sim_overlay_arg(const Args& args);

struct RobotSession {
  // --connect HOST:PORT, else an embedded simulated robot in lockstep with `seed`, whose IMU is
  // calibrated first unless the job calibrates it itself (a resident loads its own calibration
  // file); --gait FILE; --record FILE records the session (docs/session-log.md) as `program`
  // estimator: the embedded robot's estimator config (nullptr: --estimator, else the default)
  // estimator_json: the estimator config itself (a policy's own), before `estimator`
  RobotSession(const Args& args, std::uint64_t seed, bool truth, const std::string& program,
               bool calibrate_embedded = true, const std::string* estimator = nullptr,
               const nlohmann::json* estimator_json = nullptr);
  ~RobotSession();
  // ends the recording; false (and the reason on stderr) if the log could not be written
  bool finish_recording();
  RobotDescription robot;
  Gait gait;
  RobotSpec spec;  // what was opened (an experiment's twin, learn.tests_beside, is its like)
  std::unique_ptr<EmbeddedRobot> embedded;
  std::unique_ptr<rec::SessionRecorder> recorder;  // declared before the link that uses it
  std::unique_ptr<ControlLink> link;
  // the link's operator where the robot has no simulator resets (a real robot, a resident
  // --as-hardware): --operator-command CMD, else the terminal (docs/operator.md); else null
  OperatedLink* operated = nullptr;

 private:
  void add_operator(const Args& args);
};

// the estimator a policy walks with on the embedded robot: the policy's own by default; an
// --estimator FILE whose config differs from it is refused (UsageError) unless
// --override-estimator; a policy without one takes --estimator or the default
struct PolicyEstimator {
  std::string file;       // what the report names
  nlohmann::json config;  // the config itself (null: the file)
};
PolicyEstimator policy_estimator(const Args& args, const LearnedPolicy& lp);

int cmd_fit_ip(const Args& args);
int cmd_evaluate(const Args& args);
int cmd_walk(const Args& args);
int cmd_experiment(const Args& args);

}  // namespace bipedlab
