// calibration_procedure: the whole IMU calibration of thesis §4.4.1 as one procedure the robot
// runs by itself — the gyro bias standing still, then the five static postures of the
// accelerometer calibration (eq 4.4), then back to standing — a state machine fed once per
// control step with the raw state and the measured joint angles, which returns the joint goal
// of that step. Pure logic on the robot's clock, for any backend: the resident loop runs it under
// the supervisor's calibrate mode (whose capped ramp follows the goals), sim::calibrate_imu
// drives the simulated robot with it directly. See docs/estimator.md.
#pragma once

#include <Eigen/Core>
#include <condition_variable>
#include <functional>
#include <memory>
#include <mutex>
#include <string>
#include <thread>
#include <vector>

#include "core/backend.h"
#include "core/calibration.h"
#include "core/robot.h"

namespace bipedlab {

struct CalibrationProcedureOptions {
  bool gyro = true;              // the gyro-bias stage (standing still, gyro_duration_s)
  bool accel = true;             // the five-posture accelerometer stage
  double transition_s = 1.0;     // the shortest move between two postures
  double max_speed_rad_s = 0.5;  // joint speed cap of the moves (a long move takes longer)
  double settle_s = 1.0;         // hold still this long after a move before collecting
};

enum class CalibrationState { kIdle, kRunning, kDone, kFailed };
enum class CalibrationStage {
  kNone,        // not running
  kMoving,      // moving slowly to the next posture (standing first)
  kSettling,    // holding the posture until the robot is still
  kGyro,        // collecting the gyro bias, standing still
  kCollecting,  // collecting one posture's accelerometer mean
  kReturning,   // moving back to standing (then solving eq 4.4)
  kFinished,    // done or failed
};
const char* calibration_state_name(CalibrationState s);
const char* calibration_stage_name(CalibrationStage s);

// what the operator sees of a run
struct CalibrationProgress {
  CalibrationState state = CalibrationState::kIdle;
  CalibrationStage stage = CalibrationStage::kNone;
  int posture = 0;   // 1..postures during the accelerometer stage, else 0
  int postures = 0;  // the accelerometer postures of the run (5), 0 without that stage
  std::string posture_name;
  double fraction = 0.0;  // of the whole run, 0..1
  double elapsed_s = 0.0;
  // one line: the stage and its progress, the result, or why it failed ("calibration aborted:
  // the robot moved during ... (gyro std X °/s > limit Y °/s)")
  std::string text;
};

class CalibrationProcedure {
 public:
  CalibrationProcedure(const RobotDescription& robot, const CalibrationConfig& config,
                       const CalibrationProcedureOptions& options = {});

  // start (again) from the measured posture; the robot stands in `standing` (the gait's p0) for
  // the gyro stage, the accelerometer postures are built from it. False (state kFailed, the
  // reason in progress().text) if the postures cannot be built
  bool start(const JointVector& standing, const JointVector& measured);
  // build the accelerometer postures for `standing` ahead of start() (a few ms of DH solves,
  // kept while `standing` stays the same); false (with the reason in *why) if out of reach
  bool prepare(const JointVector& standing, std::string* why = nullptr);
  // one control step: the raw state and the measured joint angles in, the joint goal of this
  // step out (hold it; the last goal once finished). Motion while collecting aborts the run
  const JointVector& step(const RawState& raw, const JointVector& measured);
  // stop a running procedure (e.g. the operator's STOP); `why` becomes the text
  void abort(const std::string& why);

  bool running() const { return progress_.state == CalibrationState::kRunning; }
  CalibrationState state() const { return progress_.state; }
  const CalibrationProgress& progress() const { return progress_; }
  const JointVector& goal() const { return goal_; }
  // the result (kDone): the gyro and/or the accelerometer bias as the options asked
  const ImuCalibration& result() const { return result_; }
  // failed because the robot moved while a stage collected
  bool moved() const { return moved_; }
  // the accelerometer postures of this run and the accelerometer's mean in each collected one
  const std::vector<CalibrationPosture>& postures() const { return postures_; }
  const std::vector<Eigen::Vector3d>& posture_means() const { return accel_.posture_means(); }
  const AccelBiasFit& fit() const { return accel_.fit(); }
  // the planned length of the whole run (s of robot time), known after start()
  double planned_s() const;

 private:
  enum class Kind { kMove, kSettle, kGyro, kCollect, kSolve };
  struct Segment {
    Kind kind;
    int posture = -1;  // index into postures_ (kMove/kSettle/kCollect of a posture), -1 none
    JointVector from = JointVector::Zero(), to = JointVector::Zero();
    int steps = 0;  // planned steps (kGyro/kCollect: the samples needed)
    bool returning = false;
  };

  void add_move(const JointVector& from, const JointVector& to, int posture, bool returning);
  void enter(std::size_t i);
  void finish_ok();
  void fail(const std::string& text, bool moved);
  void update_text();
  std::string where() const;  // "the gyro calibration", "posture 2/5 (forward)"

  RobotDescription robot_;
  CalibrationConfig cfg_;
  CalibrationProcedureOptions opt_;
  GyroBiasCalibration gyro_;
  AccelBiasCalibration accel_;
  std::vector<CalibrationPosture> postures_;
  JointVector postures_for_ = JointVector::Zero();  // the standing posture postures_ are for
  bool have_postures_ = false;
  std::vector<Segment> plan_;
  std::size_t seg_ = 0;
  int seg_step_ = 0;                              // steps done in the current segment
  long long steps_ = 0;                           // steps since start
  long long planned_steps_ = 0, done_steps_ = 0;  // of the finished segments
  JointVector standing_ = JointVector::Zero();
  JointVector goal_ = JointVector::Zero();
  CalibrationProgress progress_;
  ImuCalibration result_;
  bool moved_ = false;
};

// writes calibrations to the resident's calibration file on a thread of its own, so that the
// control loop never waits for the disk; each save is atomic (ImuCalibration::save: a temporary
// file, flushed, renamed over the old one). `done` runs on that thread after every save with
// true and "calibration saved to FILE", or false and why not
class CalibrationSaver {
 public:
  using Done = std::function<void(bool ok, const std::string& message)>;
  CalibrationSaver(std::string path, Done done);
  ~CalibrationSaver();  // finishes a pending save
  CalibrationSaver(const CalibrationSaver&) = delete;
  CalibrationSaver& operator=(const CalibrationSaver&) = delete;
  // thread-safe, returns at once (a save still pending is replaced by the newer calibration)
  void save(const ImuCalibration& calibration);
  const std::string& path() const { return path_; }

 private:
  void run();
  std::string path_;
  Done done_;
  std::mutex mu_;
  std::condition_variable cv_;
  std::unique_ptr<ImuCalibration> pending_;
  bool stop_ = false;
  std::thread thread_;
};

}  // namespace bipedlab
