// resident_loop: the robot's 100 Hz control loop — read → supervisor update → write — on its
// own thread, so that network I/O never delays it. Commands cross into the loop through one
// queue (post); the state leaves it through one callback (the publisher) after every step.
// In lockstep, there is no thread: step() runs one control step on the caller's request.
#pragma once

#include <array>
#include <atomic>
#include <cstdint>
#include <deque>
#include <functional>
#include <memory>
#include <mutex>
#include <string>
#include <thread>

#include "core/backend.h"
#include "core/calibration_procedure.h"
#include "core/estimator.h"
#include "core/gait.h"
#include "core/sim_controls.h"
#include "core/supervisor.h"

namespace bipedlab {

// what the loop publishes after each control step
struct LoopSnapshot {
  RawState raw;
  Mode mode = Mode::kStop;
  std::string status;
  JointVector targets = JointVector::Zero();
  std::uint64_t overruns = 0;
  std::uint64_t protections = 0;       // fall protections engaged since the start
  std::uint32_t last_command_seq = 0;  // sequence number of the newest applied command
  bool has_truth = false;              // sim only
  GroundTruth truth;
  BusCounters bus;            // the backend's bus health (real robot)
  bool has_estimate = false;  // the estimator runs in this loop
  Estimate estimate;
  // the IMU calibration: the last run's progress (kIdle: none since the start) and the
  // calibration the estimator applies now (loaded at start or the last successful run)
  CalibrationProgress calibration;
  ImuCalibration imu_calibration;
  bool ok = true;  // false: the backend failed (error text in status)
};

// per-servo writes from the operator that override the supervisor's command (-1: none)
struct ServoOverrides {
  std::array<int, kNumJoints> torque_enable;  // 0 off, 1 on
  std::array<int, kNumJoints> torque_limit;   // 0..1023
  ServoOverrides() {
    torque_enable.fill(-1);
    torque_limit.fill(-1);
  }
};

// what a queued command may touch, on the loop thread, between read and update
struct LoopContext {
  Supervisor& supervisor;
  ServoOverrides& overrides;
  RobotBackend& backend;
  SimControls* sim;      // nullptr on a real robot
  double time;           // robot time of the current step
  Estimator* estimator;  // nullptr when the loop runs none
  // set by a command that replaced the robot's state (a sim reset): the loop reads the robot
  // again before the supervisor's update, so no mode ramps from the state before the reset
  bool reread = false;
};

// the operator's fault recovery, as a queued command on the loop thread: allowed only while
// the robot is in a safe mode — relax (torque off) or stop (holding still; the stop is entered
// again, so that its targets are the posture measured now and no servo jumps when its torque
// comes back) — then handed to the backend (RobotBackend::recover; joint -1: every servo).
// "" when the backend took it, else the one-line reason it was refused
std::string recover_faults(LoopContext& c, int joint);

class ResidentLoop {
 public:
  using Command = std::function<void(LoopContext&)>;
  using Publisher = std::function<void(const LoopSnapshot&)>;

  // the backend must be configured; the loop activates it. A config without get-up motions
  // gets resources/motions/getup_front.json and getup_back.json (ConfigError if bad)
  ResidentLoop(RobotBackend& backend, const RobotDescription& robot, const Gait& gait,
               SupervisorConfig cfg, bool lockstep);
  ~ResidentLoop();

  // activate the backend and, unless lockstep, start the loop thread
  Result start();
  // stop the thread, relax the servos (torque off) and deactivate the backend
  void stop();

  // thread-safe: run `cmd` on the loop thread before the next update; `seq` is reported back
  // in LoopSnapshot::last_command_seq once applied (0: not tracked)
  void post(Command cmd, std::uint32_t seq = 0);
  // set before start(); called on the loop thread after every step
  void set_publisher(Publisher p) { publisher_ = std::move(p); }
  // set before start(): run first on the loop thread (e.g. its real-time scheduling,
  // core/realtime.h); never called in lockstep, which has no thread
  void set_thread_start(std::function<void()> f) { on_thread_start_ = std::move(f); }
  // set before start(): run the estimator on every step's raw state (thesis §4.4); its
  // calibration section configures the calibration procedure too
  void enable_estimator(const EstimatorConfig& cfg, const ImuCalibration& cal = {});
  // set before start(): the calibration procedure's thresholds and options (calibrate mode)
  void set_calibration_config(const CalibrationConfig& cfg,
                              const CalibrationProcedureOptions& options = {});
  // set before start(): called on the loop thread when a calibration run succeeded, after the
  // estimator took the new calibration (e.g. to save it: hand the file I/O to another thread)
  void set_calibration_handler(std::function<void(const ImuCalibration&)> h) {
    calib_handler_ = std::move(h);
  }
  // thread-safe: a note appended to the last run's text (e.g. "saved to FILE")
  void note_calibration(const std::string& note);

  // lockstep only: apply the queued commands, run one control step, return its snapshot;
  // thread-safe (serialised)
  bool step(LoopSnapshot& out);

  bool lockstep() const { return lockstep_; }
  bool running() const { return running_; }
  std::uint64_t cycles() const { return cycles_; }
  std::uint64_t overruns() const { return overruns_; }
  // the backend failed: the loop stopped driving the servos (error text)
  std::string failure() const;

 private:
  void run();
  bool one_step(LoopSnapshot& out);
  // read the robot into out.raw; on a failure stop driving it, publish and return false
  bool read_backend(LoopSnapshot& out);
  // calibrate mode: start, step or abort the procedure before the supervisor's update
  void run_calibration(double t, const RawState& raw, const JointVector& measured);
  void make_calibration();

  RobotBackend& backend_;
  const RobotDescription& robot_;
  Supervisor supervisor_;
  bool lockstep_;
  Publisher publisher_;
  std::function<void()> on_thread_start_;
  std::mutex queue_mu_, step_mu_;
  mutable std::mutex fail_mu_;
  std::deque<std::pair<Command, std::uint32_t>> queue_;
  std::thread thread_;
  std::atomic<bool> running_{false}, stop_{false};
  std::atomic<std::uint64_t> cycles_{0}, overruns_{0};
  std::uint32_t last_seq_ = 0;
  ServoCommand last_cmd_ = ServoCommand::relaxed();
  ServoOverrides overrides_;
  double last_time_ = 0.0;
  std::string failure_;
  std::unique_ptr<Estimator> estimator_;
  // the calibration procedure (calibrate mode)
  CalibrationConfig calib_cfg_;
  CalibrationProcedureOptions calib_opt_;
  std::unique_ptr<CalibrationProcedure> calib_;
  std::uint64_t calib_epoch_ = 0;
  CalibrationProgress calib_progress_;
  ImuCalibration active_cal_;
  std::function<void(const ImuCalibration&)> calib_handler_;
};

}  // namespace bipedlab
