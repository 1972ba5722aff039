// open_robot: the one way the headless jobs, the sweeps and the desktop app open the robot they
// run on — an embedded simulated robot (an in-process resident on a free loopback port) or a
// resident at HOST:PORT — with its key, its estimator and its seed, and a control link to it.
#pragma once

#include <cstdint>
#include <memory>
#include <string>

#include "jobs/control_link.h"
#include "jobs/embedded_robot.h"
#include "net/client.h"

namespace bipedlab {

// what robot to open, and how
struct RobotSpec {
  std::string connect;  // HOST:PORT of a resident; empty: the embedded simulated robot
  std::string key;      // the shared key (empty: the default key file, created if missing)
  // TLS to a resident (net/tls.h): kAuto unless its address is loopback, kOn for one started
  // with --tls on (the embedded robot is always plain, on loopback)
  net::TlsMode tls = net::TlsMode::kAuto;
  std::string client_name = "bipedlab-learner";  // how the link introduces itself
  bool ground_truth = true;  // subscribe to the simulator's truth where the robot has one
  // the embedded robot only (a resident keeps its own clock, estimator and calibration)
  bool lockstep = true;    // false: the robot keeps its own 100 Hz clock
  std::uint64_t seed = 1;  // its start, servo strengths and IMU biases
  std::string estimator;   // its estimator config file (empty: resources/robot/estimator.json)
  nlohmann::json estimator_json;  // or the config itself (a policy's own; null: the file)
  // a merge patch on its sim config (resources/robot/sim.json): friction, masses, servos ...
  nlohmann::json sim_overlay = nlohmann::json::object();
  // calibrate its IMU before the link is handed over (a job whose config calibrates in its own
  // stage leaves this false)
  bool calibrate = false;
};

// an opened robot; the link is declared last, so it closes before the robot it talks to
struct RobotHandle {
  std::unique_ptr<EmbeddedRobot> embedded;  // null for a resident
  net::ClientOptions client;                // how to reach it (the embedded robot's port set)
  std::string source;      // "embedded sim (lockstep, seed 3)" or the resident's HOST:PORT
  std::string calibrated;  // the embedded IMU calibration's summary (empty: none ran)
  std::unique_ptr<ControlLink> link;
};

// 32 random bytes: the shared key of an in-process robot and its own client (never stored, so
// jobs running at once never race to create a key file, and no other local process can guess it)
std::string private_key();

// starts the embedded robot (spec.connect empty) or checks the address; no link yet. Throws
// UsageError on a bad address, ConfigError on a bad estimator file, std::runtime_error when the
// embedded robot does not start
RobotHandle start_robot(const RobotSpec& spec);
// connects h.link (throws std::runtime_error naming the address when it cannot) and runs the
// embedded robot's IMU calibration when spec.calibrate
void open_link(RobotHandle& h, const RobotSpec& spec);
// the embedded robot's IMU calibration through h.link (nothing for a resident, which loads its
// own calibration file); throws std::runtime_error when it fails
void calibrate_embedded(RobotHandle& h, std::uint64_t seed);
// both
RobotHandle open_robot(const RobotSpec& spec);
// a twin of the embedded robot `spec` describes: a second simulated robot of the same seed,
// estimator and physics, in lockstep, its IMU calibrated as the experiment's stage calibrates
// (from spec.seed); the link owns its robot (what learn.tests_beside's tests walk). Throws
// UsageError for a resident (spec.connect set): a real robot has no twin
std::shared_ptr<ControlLink> open_twin(RobotSpec spec);
// open_twin's refusal of a resident, which a command also gives before it starts anything
extern const char* const kNoTwinOfAResident;

}  // namespace bipedlab
