#include "core/calibration_procedure.h"

#include <algorithm>
#include <cmath>
#include <filesystem>
#include <sstream>
#include <stdexcept>

namespace bipedlab {

namespace {
constexpr double kPi = 3.14159265358979323846;
constexpr double kDeg = kPi / 180.0;

std::string fmt(double v, int precision) {
  std::ostringstream s;
  s.setf(std::ios::fixed);
  s.precision(precision);
  s << v;
  return s.str();
}

std::string vec(const Eigen::Vector3d& v, double scale, int precision) {
  return "(" + fmt(v.x() * scale, precision) + ", " + fmt(v.y() * scale, precision) + ", " +
         fmt(v.z() * scale, precision) + ")";
}

int steps_of(double seconds) {
  return std::max(0, static_cast<int>(std::lround(seconds / kControlPeriod)));
}
}  // namespace

const char* calibration_state_name(CalibrationState s) {
  switch (s) {
    case CalibrationState::kIdle:
      return "idle";
    case CalibrationState::kRunning:
      return "running";
    case CalibrationState::kDone:
      return "done";
    case CalibrationState::kFailed:
      return "failed";
  }
  return "?";
}

const char* calibration_stage_name(CalibrationStage s) {
  switch (s) {
    case CalibrationStage::kNone:
      return "none";
    case CalibrationStage::kMoving:
      return "moving";
    case CalibrationStage::kSettling:
      return "settling";
    case CalibrationStage::kGyro:
      return "gyro";
    case CalibrationStage::kCollecting:
      return "collecting";
    case CalibrationStage::kReturning:
      return "returning";
    case CalibrationStage::kFinished:
      return "finished";
  }
  return "?";
}

CalibrationProcedure::CalibrationProcedure(const RobotDescription& robot,
                                           const CalibrationConfig& config,
                                           const CalibrationProcedureOptions& options)
    : robot_(robot), cfg_(config), opt_(options), gyro_(config), accel_(config) {}

void CalibrationProcedure::add_move(const JointVector& from, const JointVector& to, int posture,
                                    bool returning) {
  // linear in joint space (every joint arrives together: the soles stay flat on the way), at
  // least transition_s long and no joint faster than max_speed_rad_s
  const double delta = (to - from).cwiseAbs().maxCoeff();
  const double speed = std::max(opt_.max_speed_rad_s, 1e-3);
  const int n = std::max({1, steps_of(opt_.transition_s),
                          static_cast<int>(std::ceil(delta / (speed * kControlPeriod)))});
  plan_.push_back({Kind::kMove, posture, from, to, n, returning});
  plan_.push_back(
      {Kind::kSettle, posture, to, to, std::max(1, steps_of(opt_.settle_s)), returning});
}

bool CalibrationProcedure::start(const JointVector& standing, const JointVector& measured) {
  standing_ = robot_.clamp(standing);
  goal_ = measured;
  plan_.clear();
  result_ = ImuCalibration{};
  moved_ = false;
  steps_ = done_steps_ = planned_steps_ = 0;
  seg_ = 0;
  seg_step_ = 0;
  gyro_.restart();
  accel_.restart();
  progress_ = CalibrationProgress{};
  progress_.state = CalibrationState::kRunning;
  if (!opt_.gyro && !opt_.accel) {
    fail("calibration failed: neither the gyro nor the accelerometer stage was asked for", false);
    return false;
  }
  if (opt_.accel) {
    std::string why;
    if (!prepare(standing_, &why)) {
      fail("calibration failed: " + why, false);
      return false;
    }
    progress_.postures = static_cast<int>(postures_.size());
  }
  // first to standing, slowly, from wherever the robot is
  add_move(measured, standing_, -1, false);
  JointVector at = standing_;
  if (opt_.gyro) plan_.push_back({Kind::kGyro, -1, at, at, steps_of(cfg_.gyro_duration_s), false});
  if (opt_.accel) {
    for (std::size_t k = 0; k < postures_.size(); ++k) {
      const JointVector& q = postures_[k].q;
      // the standing posture right after standing needs no move
      if ((q - at).cwiseAbs().maxCoeff() > 1e-9) add_move(at, q, static_cast<int>(k), false);
      plan_.push_back({Kind::kCollect, static_cast<int>(k), q, q,
                       std::max(1, steps_of(cfg_.posture_duration_s)), false});
      at = q;
    }
    if ((standing_ - at).cwiseAbs().maxCoeff() > 1e-9) add_move(at, standing_, -1, true);
  }
  plan_.push_back({Kind::kSolve, -1, standing_, standing_, 0, false});
  for (const Segment& s : plan_) planned_steps_ += s.steps;
  enter(0);
  return true;
}

bool CalibrationProcedure::prepare(const JointVector& standing, std::string* why) {
  const JointVector q = robot_.clamp(standing);
  if (have_postures_ && q == postures_for_) return true;
  have_postures_ = false;
  postures_.clear();
  try {
    postures_ = accel_calibration_postures(robot_, q, cfg_.posture_tilt_deg);
  } catch (const std::runtime_error& e) {
    if (why) *why = e.what();
    return false;
  }
  postures_for_ = q;
  have_postures_ = true;
  return true;
}

double CalibrationProcedure::planned_s() const {
  return static_cast<double>(planned_steps_) * kControlPeriod;
}

void CalibrationProcedure::enter(std::size_t i) {
  seg_ = i;
  seg_step_ = 0;
  const Segment& s = plan_[i];
  progress_.posture = s.posture >= 0 ? s.posture + 1 : 0;
  progress_.posture_name =
      s.posture >= 0 ? postures_[static_cast<std::size_t>(s.posture)].name : std::string();
  switch (s.kind) {
    case Kind::kMove:
      progress_.stage = s.returning ? CalibrationStage::kReturning : CalibrationStage::kMoving;
      break;
    case Kind::kSettle:
      progress_.stage = s.returning ? CalibrationStage::kReturning : CalibrationStage::kSettling;
      break;
    case Kind::kGyro:
      gyro_.restart();
      progress_.stage = CalibrationStage::kGyro;
      break;
    case Kind::kCollect:
      accel_.begin_posture(postures_[static_cast<std::size_t>(s.posture)].name);
      progress_.stage = CalibrationStage::kCollecting;
      break;
    case Kind::kSolve:
      progress_.stage = CalibrationStage::kReturning;
      break;
  }
}

const JointVector& CalibrationProcedure::step(const RawState& raw, const JointVector& measured) {
  (void)measured;  // the stillness checks read the servos' present positions from the raw state
  if (!running()) return goal_;
  ++steps_;
  progress_.elapsed_s = static_cast<double>(steps_) * kControlPeriod;
  Segment& s = plan_[seg_];
  bool next = false;
  switch (s.kind) {
    case Kind::kMove: {
      ++seg_step_;
      const double a = static_cast<double>(seg_step_) / static_cast<double>(s.steps);
      goal_ = s.from + (s.to - s.from) * a;
      next = seg_step_ >= s.steps;
      break;
    }
    case Kind::kSettle:
      goal_ = s.to;
      next = ++seg_step_ >= s.steps;
      break;
    case Kind::kGyro: {
      goal_ = s.to;
      ++seg_step_;
      const auto st = gyro_.add(raw);
      if (st == GyroBiasCalibration::Status::kRejected) {
        const bool moved = !gyro_.motion().empty();
        fail(moved ? "calibration aborted: the robot moved during " + where() + " (" +
                         gyro_.motion() + ")"
                   : "calibration aborted: " + gyro_.message(),
             moved);
        return goal_;
      }
      if (st == GyroBiasCalibration::Status::kDone) {
        result_.has_gyro = true;
        result_.gyro_bias = gyro_.bias();
        result_.gyro_duration_s = gyro_.samples() * kControlPeriod;
        next = true;
      }
      break;
    }
    case Kind::kCollect: {
      goal_ = s.to;
      ++seg_step_;
      const auto st = accel_.add(raw);
      if (st == AccelBiasCalibration::Status::kRejected) {
        const bool moved = !accel_.motion().empty();
        fail(moved ? "calibration aborted: the robot moved during " + where() + " (" +
                         accel_.motion() + ")"
                   : "calibration failed: " + accel_.message(),
             moved);
        return goal_;
      }
      next = st == AccelBiasCalibration::Status::kPostureDone;
      break;
    }
    case Kind::kSolve:
      goal_ = s.to;
      finish_ok();
      return goal_;
  }
  if (next) {
    done_steps_ += s.steps;
    enter(seg_ + 1);
    // the solve needs no step of its own: finish on the step the return ended
    if (plan_[seg_].kind == Kind::kSolve) {
      finish_ok();
      return goal_;
    }
  }
  update_text();
  return goal_;
}

void CalibrationProcedure::finish_ok() {
  if (opt_.accel) {
    if (!accel_.solve()) {  // eq 4.4 by Levenberg-Marquardt (fit_accel_bias)
      fail("calibration failed: " + accel_.message(), false);
      return;
    }
    result_.has_accel = true;
    result_.accel_bias = accel_.fit().bias;
    result_.accel_postures = accel_.postures();
    result_.accel_residual_m_s2 = accel_.fit().residual_rms;
  }
  progress_.state = CalibrationState::kDone;
  progress_.stage = CalibrationStage::kFinished;
  progress_.fraction = 1.0;
  progress_.posture = 0;
  progress_.posture_name.clear();
  std::string t = "calibration done:";
  if (result_.has_gyro) t += " gyro bias " + vec(result_.gyro_bias, 1.0 / kDeg, 3) + " °/s";
  if (result_.has_accel)
    t += std::string(result_.has_gyro ? "," : "") + " accelerometer bias " +
         vec(result_.accel_bias, 1.0, 3) + " m/s² (residual " +
         fmt(result_.accel_residual_m_s2, 4) + " m/s², " + std::to_string(result_.accel_postures) +
         " postures)";
  t += " in " + fmt(progress_.elapsed_s, 1) + " s";
  progress_.text = t;
}

void CalibrationProcedure::fail(const std::string& text, bool moved) {
  progress_.state = CalibrationState::kFailed;
  progress_.stage = CalibrationStage::kFinished;
  progress_.text = text;
  moved_ = moved;
}

void CalibrationProcedure::abort(const std::string& why) {
  if (!running()) return;
  fail(why, false);
}

std::string CalibrationProcedure::where() const {
  if (progress_.stage == CalibrationStage::kGyro) return "the gyro calibration";
  if (progress_.posture > 0)
    return "posture " + std::to_string(progress_.posture) + "/" +
           std::to_string(progress_.postures) + " (" + progress_.posture_name + ")";
  return "the calibration";
}

void CalibrationProcedure::update_text() {
  const Segment& s = plan_[seg_];
  const long long in_seg =
      s.kind == Kind::kGyro ? gyro_.samples() : static_cast<long long>(seg_step_);
  progress_.fraction =
      planned_steps_ > 0
          ? std::clamp(static_cast<double>(done_steps_ + std::min<long long>(in_seg, s.steps)) /
                           static_cast<double>(planned_steps_),
                       0.0, 1.0)
          : 0.0;
  std::string t = "calibrate " + std::to_string(std::lround(progress_.fraction * 100.0)) + " %: ";
  const std::string posture = progress_.posture > 0 ? where() + ": " : std::string();
  switch (progress_.stage) {
    case CalibrationStage::kMoving:
      t += posture.empty() ? "moving to standing" : posture + "moving";
      break;
    case CalibrationStage::kSettling:
      t += posture.empty() ? "standing, settling" : posture + "settling";
      break;
    case CalibrationStage::kGyro:
      t += "gyro bias, hold still " + fmt(gyro_.samples() * kControlPeriod, 1) + " / " +
           fmt(cfg_.gyro_duration_s, 1) + " s";
      break;
    case CalibrationStage::kCollecting:
      t += posture + "collecting " + fmt(seg_step_ * kControlPeriod, 1) + " / " +
           fmt(cfg_.posture_duration_s, 1) + " s";
      break;
    case CalibrationStage::kReturning:
      t += "returning to standing";
      break;
    default:
      break;
  }
  progress_.text = t;
}

CalibrationSaver::CalibrationSaver(std::string path, Done done)
    : path_(std::move(path)), done_(std::move(done)) {
  thread_ = std::thread([this] { run(); });
}

CalibrationSaver::~CalibrationSaver() {
  {
    std::lock_guard<std::mutex> lk(mu_);
    stop_ = true;
  }
  cv_.notify_all();
  if (thread_.joinable()) thread_.join();
}

void CalibrationSaver::save(const ImuCalibration& calibration) {
  {
    std::lock_guard<std::mutex> lk(mu_);
    pending_ = std::make_unique<ImuCalibration>(calibration);
  }
  cv_.notify_all();
}

void CalibrationSaver::run() {
  std::unique_lock<std::mutex> lk(mu_);
  for (;;) {
    cv_.wait(lk, [this] { return stop_ || pending_; });
    if (!pending_) return;  // stopping with nothing left to write
    std::unique_ptr<ImuCalibration> c = std::move(pending_);
    lk.unlock();
    bool ok = true;
    std::string msg = "calibration saved to " + path_;
    try {
      // the resident's own place (e.g. ~/.config/bipedlab) may not exist yet
      std::error_code ec;
      const std::filesystem::path parent = std::filesystem::path(path_).parent_path();
      if (!parent.empty()) std::filesystem::create_directories(parent, ec);
      c->save(path_);
    } catch (const std::exception& e) {
      ok = false;
      msg = std::string("calibration not saved: ") + e.what();
    }
    if (done_) done_(ok, msg);
    lk.lock();
  }
}

}  // namespace bipedlab
