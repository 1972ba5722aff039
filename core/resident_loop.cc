#include "core/resident_loop.h"

#include <algorithm>
#include <chrono>
#include <utility>

namespace bipedlab {

std::string recover_faults(LoopContext& c, int joint) {
  const Mode m = c.supervisor.mode();
  if (m != Mode::kRelax && m != Mode::kStop)
    return std::string("fault recovery refused: the robot is in ") + mode_name(m) +
           " mode (request relax or stop first)";
  if (joint < -1 || joint >= kNumJoints)
    return "fault recovery refused: joint " + std::to_string(joint) + " (expected 0.." +
           std::to_string(kNumJoints - 1) + ", or -1 for every servo)";
  std::string why;
  if (!c.backend.recover(joint, &why)) return "fault recovery refused: " + why;
  // hold where the robot is now: a servo that hung limp gets its torque back at its own angle
  if (m == Mode::kStop) c.supervisor.request_mode(Mode::kStop, c.time);
  return "";
}

namespace {
// the get-up motions of resources/motions/ unless the config brings its own
SupervisorConfig with_getup_motions(SupervisorConfig cfg, const RobotDescription& robot) {
  if (cfg.getup_front.empty() && cfg.getup_back.empty()) {
    cfg.getup_front = Motion::load(Motion::resource("getup_front"), robot);
    cfg.getup_back = Motion::load(Motion::resource("getup_back"), robot);
  }
  return cfg;
}
}  // namespace

ResidentLoop::ResidentLoop(RobotBackend& backend, const RobotDescription& robot, const Gait& gait,
                           SupervisorConfig cfg, bool lockstep)
    : backend_(backend),
      robot_(robot),
      supervisor_(robot, gait, with_getup_motions(std::move(cfg), robot)),
      lockstep_(lockstep) {}

ResidentLoop::~ResidentLoop() { stop(); }

Result ResidentLoop::start() {
  if (running_) return Result::kOk;
  Result r = backend_.activate();
  if (r != Result::kOk) return r;
  if (!calib_) make_calibration();
  running_ = true;
  stop_ = false;
  if (!lockstep_)
    thread_ = std::thread([this] {
      if (on_thread_start_) on_thread_start_();
      run();
    });
  return Result::kOk;
}

void ResidentLoop::stop() {
  if (!running_) return;
  stop_ = true;
  if (thread_.joinable()) thread_.join();
  std::lock_guard<std::mutex> lk(step_mu_);
  // never leave the servos driving on a stale command
  backend_.write(ServoCommand::relaxed());
  backend_.deactivate();
  running_ = false;
}

void ResidentLoop::enable_estimator(const EstimatorConfig& cfg, const ImuCalibration& cal) {
  estimator_ = std::make_unique<Estimator>(robot_, cfg, cal);
  calib_cfg_ = cfg.calibration;
  active_cal_ = cal;
  calib_.reset();
}

void ResidentLoop::set_calibration_config(const CalibrationConfig& cfg,
                                          const CalibrationProcedureOptions& options) {
  calib_cfg_ = cfg;
  calib_opt_ = options;
  calib_.reset();
}

void ResidentLoop::make_calibration() {
  CalibrationProcedureOptions o = calib_opt_;
  // the moves stay below the supervisor's ramp cap, so that the ramp follows them exactly
  o.max_speed_rad_s =
      std::min(o.max_speed_rad_s, 0.8 * supervisor_.config().transition_speed_rad_s);
  calib_ = std::make_unique<CalibrationProcedure>(robot_, calib_cfg_, o);
  // the postures' DH solves (a few ms) now, not in a control step (redone there only if the
  // gait's p0 changes)
  calib_->prepare(supervisor_.standing());
}

void ResidentLoop::note_calibration(const std::string& note) {
  post([this, note](LoopContext&) {
    if (calib_progress_.state != CalibrationState::kIdle) calib_progress_.text += "; " + note;
  });
}

void ResidentLoop::run_calibration(double t, const RawState& raw, const JointVector& measured) {
  const bool calibrating = supervisor_.mode() == Mode::kCalibrate;
  if (calibrating && supervisor_.calibration_epoch() != calib_epoch_) {
    // a new request (a request while running starts again)
    calib_epoch_ = supervisor_.calibration_epoch();
    if (!calib_) make_calibration();
    if (!calib_->start(supervisor_.standing(), measured)) {
      calib_progress_ = calib_->progress();
      supervisor_.request_mode(Mode::kStop, t);
      return;
    }
  } else if (!calibrating && calib_ && calib_->running()) {
    // any other mode (STOP, relax, ...) ends the run at once
    calib_->abort(std::string("calibration aborted: ") + mode_name(supervisor_.mode()) +
                  " requested");
    calib_progress_ = calib_->progress();
    return;
  }
  if (!calibrating || !calib_ || !calib_->running()) return;
  supervisor_.set_calibration_goal(calib_->step(raw, measured));
  calib_progress_ = calib_->progress();
  if (calib_->running()) return;
  if (calib_->state() == CalibrationState::kDone) {
    // the estimator applies the new biases at once (it re-initialises, the robot standing)
    active_cal_ = calib_->result();
    if (estimator_) estimator_->set_calibration(active_cal_);
    if (calib_handler_) calib_handler_(active_cal_);
    supervisor_.request_mode(Mode::kStand, t);
  } else {
    // the robot moved (or the fit failed): hold where it is, the operator decides
    supervisor_.request_mode(Mode::kStop, t);
  }
}

void ResidentLoop::post(Command cmd, std::uint32_t seq) {
  std::lock_guard<std::mutex> lk(queue_mu_);
  queue_.emplace_back(std::move(cmd), seq);
}

std::string ResidentLoop::failure() const {
  std::lock_guard<std::mutex> lk(fail_mu_);
  return failure_;
}

void ResidentLoop::run() {
  LoopSnapshot snap;
  while (!stop_) {
    std::lock_guard<std::mutex> lk(step_mu_);
    if (!one_step(snap)) break;
  }
}

bool ResidentLoop::step(LoopSnapshot& out) {
  if (!running_ || !lockstep_) return false;
  std::lock_guard<std::mutex> lk(step_mu_);
  return one_step(out);
}

bool ResidentLoop::read_backend(LoopSnapshot& out) {
  const Result r = backend_.read(out.raw);
  if (r == Result::kOk) return true;
  {
    std::lock_guard<std::mutex> lk(fail_mu_);
    failure_ = std::string("backend ") + result_name(r) + ": " + backend_.last_error();
  }
  // stop driving: torque off is the only safe command left
  backend_.write(ServoCommand::relaxed());
  out.ok = false;
  out.status = failure();
  if (publisher_) publisher_(out);
  return false;
}

bool ResidentLoop::one_step(LoopSnapshot& out) {
  // read: the backend waits for the next 10 ms tick (or steps the sim in lockstep)
  if (!read_backend(out)) return false;
  const double t = out.raw.time;
  // the estimator sees the raw state only, before any command of this step
  if (estimator_) estimator_->update(out.raw);
  if (last_time_ > 0 && t - last_time_ > 1.5 * kControlPeriod) ++overruns_;
  last_time_ = t;
  // commands queued since the last step, in order
  std::deque<std::pair<Command, std::uint32_t>> cmds;
  {
    std::lock_guard<std::mutex> lk(queue_mu_);
    cmds.swap(queue_);
  }
  LoopContext ctx{supervisor_, overrides_, backend_, backend_.sim_controls(), t, estimator_.get()};
  for (auto& [cmd, seq] : cmds) {
    cmd(ctx);
    if (seq) last_seq_ = seq;
  }
  if (ctx.reread) {
    // the robot was replaced (sim reset): one more tick with the backend's own (new) goals,
    // then the supervisor starts from what is measured now
    if (!read_backend(out)) return false;
    if (estimator_) estimator_->update(out.raw);
    last_time_ = out.raw.time;
  }
  const double t_update = out.raw.time;
  // update → write
  const JointVector measured = joint_angles(robot_, out.raw);
  run_calibration(t_update, out.raw, measured);
  // the supervisor sees the estimate's tilt (fall protection, getup); none without an estimator
  last_cmd_ = supervisor_.update(t_update, measured,
                                 estimator_ ? fall_signals(estimator_->estimate()) : FallSignals{});
  for (std::size_t k = 0; k < static_cast<std::size_t>(kNumJoints); ++k) {
    // an operator's torque-off is kept whatever the mode; a torque limit is rewritten as set
    if (overrides_.torque_enable[k] == 0) last_cmd_.torque_enable[k] = false;
    if (overrides_.torque_limit[k] >= 0)
      last_cmd_.torque_limit[k] = static_cast<std::uint16_t>(overrides_.torque_limit[k]);
  }
  backend_.write(last_cmd_);
  ++cycles_;
  out.mode = supervisor_.mode();
  out.status = supervisor_.status();
  if (out.mode == Mode::kCalibrate && calib_progress_.state == CalibrationState::kRunning)
    out.status = calib_progress_.text;
  out.calibration = calib_progress_;
  out.imu_calibration = active_cal_;
  out.targets = supervisor_.targets();
  out.overruns = overruns_;
  out.protections = supervisor_.protections();
  out.bus = backend_.bus_counters();
  out.last_command_seq = last_seq_;
  out.ok = true;
  out.has_estimate = estimator_ != nullptr;
  if (estimator_) out.estimate = estimator_->estimate();
  if (SimControls* sim = backend_.sim_controls()) {
    out.has_truth = true;
    out.truth = sim->ground_truth();
  }
  if (publisher_) publisher_(out);
  return true;
}

}  // namespace bipedlab
