#include "hw/dynamixel_backend.h"

#include <pthread.h>
#include <sched.h>

#include <algorithm>
#include <cmath>
#include <cstdio>

#include "core/ax12.h"
#include "core/config.h"

namespace bipedlab::hw {

using Clock = std::chrono::steady_clock;

namespace {
constexpr std::uint8_t kStateAddress = ax12::kPresentPosition;  // 36
constexpr std::uint8_t kStateLength = 8;                        // 36..43
constexpr int kRetries = 3;                                     // configure/activate only
constexpr int kBusThreadPriority = 20;                          // SCHED_FIFO, where allowed
std::string servo_name(const Joint& j) {
  return "servo ID " + std::to_string(j.id) + " (" + j.name + ")";
}
std::string bus_name(int bus, const std::string& device) {
  return "bus " + std::to_string(bus) + " (" + device + ")";
}
}  // namespace

DynamixelBackend::DynamixelBackend(const RobotDescription& robot, HardwareConfig cfg)
    : robot_(robot), cfg_(std::move(cfg)) {
  cfg_.check(robot_);
  cfg_.check_devices();
  imu_ = open_imu(cfg_.imu, cfg_.source);
  touch_[0] = open_touch(cfg_.touch[0], cfg_.source, "left");
  touch_[1] = open_touch(cfg_.touch[1], cfg_.source, "right");
  // one worker per configured bus that carries servos of the robot description
  for (const auto& bc : cfg_.buses) {
    auto w = std::make_unique<Worker>();
    w->bus = bc.bus;
    w->port = std::make_unique<Bus>(bc.port);
    for (const Joint& j : robot_.joints())
      if (j.bus == bc.bus) w->slots.push_back({j.index, static_cast<std::uint8_t>(j.id)});
    if (w->slots.empty()) continue;
    w->readings.resize(w->slots.size());
    workers_.push_back(std::move(w));
  }
  shutdown_mask_.fill(ax12::kErrOverheating | ax12::kErrOverload);  // register 18's default
  servo_limit_.fill(ax12::kMagnitudeMax);
}

DynamixelBackend::~DynamixelBackend() {
  if (active_) deactivate();
  {
    std::lock_guard<std::mutex> lk(mu_);
    quit_ = true;
  }
  cv_go_.notify_all();
  for (auto& w : workers_)
    if (w->thread.joinable()) w->thread.join();
}

std::string DynamixelBackend::last_error() const {
  std::lock_guard<std::mutex> lk(text_mu_);
  return error_;
}
std::string DynamixelBackend::fault() const {
  std::lock_guard<std::mutex> lk(text_mu_);
  return fault_;
}
std::vector<int> DynamixelBackend::torque_off_servos() const {
  std::lock_guard<std::mutex> lk(text_mu_);
  std::vector<int> out;
  for (int j = 0; j < kNumJoints; ++j)
    if (torque_off_[static_cast<std::size_t>(j)]) out.push_back(j);
  return out;
}
void DynamixelBackend::recover_torque(int joint) { recover_request_ = joint < 0 ? -1 : joint; }
void DynamixelBackend::clear_fault() { clear_request_ = true; }

bool DynamixelBackend::recover(int joint, std::string* why) {
  auto refuse = [&](const std::string& w) {
    if (why) *why = w;
    return false;
  };
  if (!active_) return refuse("dynamixel: not active");
  if (joint < -1 || joint >= kNumJoints)
    return refuse("dynamixel: no joint " + std::to_string(joint));
  // last_ is the newest cycle's state: read() runs on this (the loop's) thread
  for (const auto& w : workers_) {
    const std::string bn = bus_name(w->bus, w->port->options().device);
    if (w->port->dead())
      return refuse(bn + ": the port failed (closed or hung up); restart the resident");
    for (const auto& s : w->slots) {
      const auto j = static_cast<std::size_t>(s.joint);
      const bool concerned = joint < 0 || joint == s.joint;
      const ServoState& st = last_.servos[j];
      // the fault state is left for every servo at once: all of them must answer again
      if ((faulted_ || concerned) && !st.responding)
        return refuse(servo_name(robot_.joint(s.joint)) + " on " + bn + " still does not answer");
      const std::uint8_t bad = st.error & (cfg_.servo.error_mask | shutdown_mask_[j]);
      if (concerned && bad)
        return refuse(servo_name(robot_.joint(s.joint)) + " still reports " + error_text(bad) +
                      " (" + std::to_string(st.temperature) + " °C, " +
                      std::to_string(st.voltage / 10) + "." + std::to_string(st.voltage % 10) +
                      " V)");
    }
  }
  if (faulted_) clear_fault();
  recover_torque(joint);
  return true;
}

DynamixelBackend::Worker* DynamixelBackend::worker_of(int joint) {
  for (auto& w : workers_)
    for (const auto& s : w->slots)
      if (s.joint == joint) return w.get();
  return nullptr;
}

Result DynamixelBackend::configure() {
  auto fail = [&](const std::string& why) {
    std::lock_guard<std::mutex> lk(text_mu_);
    error_ = why;
    return Result::kError;
  };
  for (auto& w : workers_) {
    std::string err;
    if (!w->port->open(&err)) return fail(bus_name(w->bus, w->port->options().device) + ": " + err);
    w->port->set_return_delay(250);  // unknown until read: the factory default's deadline
  }
  for (auto& w : workers_) {
    Bus& b = *w->port;
    const std::string bn = bus_name(w->bus, b.options().device);
    for (const auto& s : w->slots) {
      const Joint& j = robot_.joint(s.joint);
      Comm c = Comm::kRxTimeout;
      std::uint8_t err = 0;
      // retries wait longer (1, 2, 4 × the deadline), then a late reply still counts: a loaded
      // host must not turn a present servo into a missing one
      for (int k = 0; k < kRetries && c != Comm::kSuccess && !b.dead(); ++k)
        c = b.ping(s.id, &err, static_cast<double>(1 << k));
      if (c != Comm::kSuccess && !b.dead()) {
        b.collect_late(std::chrono::milliseconds(250));
        for (const Packet& p : b.take_late())
          if (p.id == s.id) {
            c = Comm::kSuccess;
            err = p.code;
          }
      }
      if (c != Comm::kSuccess) {
        if (b.dead()) return fail(bn + ": the port failed (" + comm_name(c) + ")");
        // on another bus? the robot description is the one source of the assignment
        for (auto& o : workers_) {
          if (o.get() == w.get()) continue;
          std::uint8_t e2 = 0;
          Comm oc = Comm::kRxTimeout;
          for (int k = 0; k < kRetries && oc != Comm::kSuccess && !o->port->dead(); ++k)
            oc = o->port->ping(s.id, &e2, static_cast<double>(1 << k));
          if (oc == Comm::kSuccess)
            return fail(servo_name(j) + " answers on " +
                        bus_name(o->bus, o->port->options().device) +
                        ", but the robot description puts it on bus " + std::to_string(j.bus));
        }
        return fail(servo_name(j) + " on " + bn + " does not answer (" + comm_name(c) + ")");
      }
      // return delay (5), status return level (16), shutdown (18): written only if they differ
      // (EEPROM wears), so the deadlines can assume the configured return delay
      // the servo answered: an exchange that fails now is retried with a longer deadline (1, 2,
      // 4 ×: a reply lost or late on a loaded host is not a missing servo); writes are idempotent
      auto retry = [&](auto&& exchange) {
        Comm r = Comm::kRxTimeout;
        for (int k = 0; k < kRetries && r != Comm::kSuccess && !b.dead(); ++k)
          r = exchange(static_cast<double>(1 << k));
        return r;
      };
      Bytes d5, d16;
      c = retry([&](double scale) {
        Comm r = b.read(s.id, ax12::kReturnDelay, 1, d5, &err, scale);
        return r == Comm::kSuccess && d5.size() != 1 ? Comm::kRxCorrupt : r;
      });
      if (c == Comm::kSuccess)
        c = retry([&](double scale) {
          Comm r = b.read(s.id, ax12::kStatusReturnLevel, 3, d16, &err, scale);
          return r == Comm::kSuccess && d16.size() != 3 ? Comm::kRxCorrupt : r;
        });
      if (c != Comm::kSuccess)
        return fail(servo_name(j) + " on " + bn + ": reading its settings: " + comm_name(c));
      shutdown_mask_[static_cast<std::size_t>(s.joint)] = d16[2];
      if (d16[0] != 2) {
        c = retry([&](double scale) {
          return b.write(s.id, ax12::kStatusReturnLevel, {2}, &err, scale);
        });
        if (c != Comm::kSuccess)
          return fail(servo_name(j) + " on " + bn +
                      ": setting status return level: " + comm_name(c));
      }
      if (d5[0] != cfg_.servo.return_delay) {
        c = retry([&](double scale) {
          return b.write(s.id, ax12::kReturnDelay,
                         {static_cast<std::uint8_t>(cfg_.servo.return_delay)}, &err, scale);
        });
        if (c != Comm::kSuccess)
          return fail(servo_name(j) + " on " + bn + ": lowering the return delay: " + comm_name(c));
      }
    }
    b.set_return_delay(cfg_.servo.return_delay);
  }
  // the bus threads, idle until the first cycle
  for (auto& w : workers_)
    if (!w->thread.joinable()) {
      Worker* p = w.get();
      w->thread = std::thread([this, p] { worker_loop(*p); });
    }
  configured_ = true;
  return Result::kOk;
}

Result DynamixelBackend::activate() {
  auto fail = [&](const std::string& why) {
    std::lock_guard<std::mutex> lk(text_mu_);
    error_ = why;
    return Result::kError;
  };
  if (!configured_) return fail("dynamixel: activate before configure");
  // 1. where is the robot? read every servo before commanding anything
  for (auto& w : workers_) {
    Bus& b = *w->port;
    for (std::size_t k = 0; k < w->slots.size(); ++k) {
      const auto& s = w->slots[k];
      Comm c = Comm::kRxTimeout;
      Bytes d;
      std::uint8_t err = 0;
      for (int r = 0; r < kRetries && c != Comm::kSuccess; ++r)
        c = b.read(s.id, kStateAddress, kStateLength, d, &err);
      if (c != Comm::kSuccess)
        return fail(servo_name(robot_.joint(s.joint)) + " on " +
                    bus_name(w->bus, b.options().device) + ": no position at activation (" +
                    comm_name(c) + ")");
      w->readings[k] = {c, err, d};
    }
  }
  t0_ = next_tick_ = Clock::now();
  cycle_ = 0;
  for (auto& w : workers_) decode(*w, last_, 0.0);
  // 2. command them (no jump), torque limit 0, torque off until the first command enables it
  for (auto& w : workers_) {
    std::vector<std::pair<std::uint8_t, Bytes>> goal, limit, enable;
    for (const auto& s : w->slots) {
      const auto j = static_cast<std::size_t>(s.joint);
      const std::uint16_t p = last_.servos[j].present_position;
      sent_goal_[j] = p;
      sent_speed_[j] = 0;
      goal.push_back({s.id, {lo(p), hi(p), 0, 0}});
      limit.push_back({s.id, {0, 0}});
      servo_limit_[j] = 0;
      hold_goal_[j] = p;
      speed_known_[j] = true;
      enable_known_[j] = false;  // the first command writes torque enable
    }
    Bus& b = *w->port;
    if (b.sync_write(ax12::kGoalPosition, 4, goal) != Comm::kSuccess ||
        b.sync_write(ax12::kTorqueLimit, 2, limit) != Comm::kSuccess)
      return fail(bus_name(w->bus, b.options().device) + ": cannot write at activation");
  }
  hold_q_ = joint_angles(robot_, last_);
  cmd_ = ServoCommand::hold(robot_, hold_q_);
  cmd_.torque_enable.fill(false);
  prev_cmd_ = cmd_;
  have_cmd_ = false;
  fade_t0_ = 0.0;
  failures_.fill(0);
  limit_locked_.fill(false);
  {
    std::lock_guard<std::mutex> lk(text_mu_);
    torque_off_.fill(false);
    fault_.clear();
  }
  faulted_ = false;
  relax_all_ = false;
  active_ = true;
  return Result::kOk;
}

Result DynamixelBackend::deactivate() {
  if (!active_) return Result::kOk;
  active_ = false;
  // torque off on every bus (best effort: a dead port just fails)
  for (auto& w : workers_) {
    std::vector<std::pair<std::uint8_t, Bytes>> off;
    for (const auto& s : w->slots) off.push_back({s.id, {0}});
    w->port->sync_write(ax12::kTorqueEnable, 1, off);
    for (const auto& s : w->slots) sent_enable_[static_cast<std::size_t>(s.joint)] = false;
  }
  return Result::kOk;
}

Result DynamixelBackend::write(const ServoCommand& cmd) {
  if (!active_) return Result::kOk;
  prev_cmd_ = have_cmd_ ? cmd_ : cmd;
  cmd_ = cmd;
  have_cmd_ = true;
  return Result::kOk;
}

void DynamixelBackend::worker_loop(Worker& w) {
  // a bus thread waits on the servos, not on the CPU: real-time priority where allowed (root or
  // CAP_SYS_NICE / an rtprio limit), else the default policy
  sched_param sp{};
  sp.sched_priority = kBusThreadPriority;
  rt_threads_ += pthread_setschedparam(pthread_self(), SCHED_FIFO, &sp) == 0 ? 1 : 0;
  for (;;) {
    {
      std::unique_lock<std::mutex> lk(mu_);
      cv_go_.wait(lk, [&] { return quit_ || gen_ != w.seen_gen; });
      if (quit_) return;
      w.seen_gen = gen_;
    }
    const auto t = Clock::now();
    run_job(w);
    w.port->record_cycle(std::chrono::duration<double, std::milli>(Clock::now() - t).count());
    {
      std::lock_guard<std::mutex> lk(mu_);
      ++done_;
    }
    cv_done_.notify_all();
  }
}

// one bus's cycle: SYNC_WRITE the goals (+ moving speeds when they changed), torque limits
// and torque enables that changed, then READ 36-43 from every servo
void DynamixelBackend::run_job(Worker& w) {
  Bus& b = *w.port;
  const Job& job = w.job;
  if (job.write_goal) {
    std::vector<std::pair<std::uint8_t, Bytes>> e;
    for (const auto& s : w.slots) {
      const auto j = static_cast<std::size_t>(s.joint);
      const std::uint16_t g = sent_goal_[j], v = sent_speed_[j];
      if (job.with_speed)
        e.push_back({s.id, {lo(g), hi(g), lo(v), hi(v)}});
      else
        e.push_back({s.id, {lo(g), hi(g)}});
    }
    b.sync_write(ax12::kGoalPosition, job.with_speed ? 4 : 2, e);
  }
  if (!job.limit_slots.empty()) {
    std::vector<std::pair<std::uint8_t, Bytes>> e;
    for (std::size_t k : job.limit_slots) {
      const auto j = static_cast<std::size_t>(w.slots[k].joint);
      e.push_back({w.slots[k].id, {lo(servo_limit_[j]), hi(servo_limit_[j])}});
    }
    b.sync_write(ax12::kTorqueLimit, 2, e);
  }
  if (job.write_enable) {
    std::vector<std::pair<std::uint8_t, Bytes>> e;
    for (const auto& s : w.slots)
      e.push_back(
          {s.id, {static_cast<std::uint8_t>(sent_enable_[static_cast<std::size_t>(s.joint)])}});
    b.sync_write(ax12::kTorqueEnable, 1, e);
  }
  for (std::size_t k = 0; k < w.slots.size(); ++k) {
    Reading& r = w.readings[k];
    if (b.dead()) {
      r.comm = Comm::kPortError;
      continue;
    }
    r.comm = b.read(w.slots[k].id, kStateAddress, kStateLength, r.data, &r.error);
  }
}

void DynamixelBackend::start_cycle() {
  {
    std::lock_guard<std::mutex> lk(mu_);
    done_ = 0;
    ++gen_;
  }
  cv_go_.notify_all();
}

bool DynamixelBackend::wait_cycle() {
  std::unique_lock<std::mutex> lk(mu_);
  // every transaction has its deadline, so the buses always come back; 2 s is a last guard
  return cv_done_.wait_for(lk, std::chrono::seconds(2), [&] { return done_ == workers_.size(); });
}

void DynamixelBackend::decode(const Worker& w, RawState& st, double /*t*/) {
  for (std::size_t k = 0; k < w.slots.size(); ++k) {
    const auto j = static_cast<std::size_t>(w.slots[k].joint);
    const Reading& r = w.readings[k];
    ServoState& s = st.servos[j];
    if (r.comm == Comm::kSuccess && r.data.size() == kStateLength) {
      s.present_position = word(r.data[0], r.data[1]);
      s.present_speed = word(r.data[2], r.data[3]);
      s.present_load = word(r.data[4], r.data[5]);
      s.voltage = r.data[6];
      s.temperature = r.data[7];
      s.error = r.error;
      s.responding = true;
      failures_[j] = 0;
    } else {
      s.responding = false;  // the rest is the last valid reading
      ++failures_[j];
    }
  }
}

void DynamixelBackend::enter_fault(const std::string& why, double t) {
  if (faulted_) return;
  {
    std::lock_guard<std::mutex> lk(text_mu_);
    fault_ = why;
  }
  faulted_ = true;
  fault_t0_ = t;
  // hold the last measured posture: never the supervisor's command computed from stale data
  for (int j = 0; j < kNumJoints; ++j)
    hold_goal_[static_cast<std::size_t>(j)] =
        last_.servos[static_cast<std::size_t>(j)].present_position;
}

// the 10 ms tick; a late cycle is counted and the schedule restarts from now. The robot time
double DynamixelBackend::tick() {
  std::this_thread::sleep_until(next_tick_);
  const auto now = Clock::now();
  if (now - next_tick_ > std::chrono::duration<double>(kControlPeriod)) {
    ++overruns_;
    next_tick_ = now;
  }
  next_tick_ +=
      std::chrono::duration_cast<Clock::duration>(std::chrono::duration<double>(kControlPeriod));
  return std::chrono::duration<double>(now - t0_).count();
}

// the operator's requests: leave the fault state, lift latched error actions
void DynamixelBackend::take_requests(double t) {
  if (clear_request_.exchange(false) && faulted_) leave_fault(t);
  const int rec = recover_request_.exchange(-2);
  if (rec != -2) {
    std::lock_guard<std::mutex> lk(text_mu_);
    for (int j = 0; j < kNumJoints; ++j)
      if (rec == -1 || rec == j) {
        limit_locked_[static_cast<std::size_t>(j)] = false;
        torque_off_[static_cast<std::size_t>(j)] = false;
      }
    if (rec == -1) relax_all_ = false;
  }
}

void DynamixelBackend::leave_fault(double t) {
  faulted_ = false;
  {
    std::lock_guard<std::mutex> lk(text_mu_);
    fault_.clear();
  }
  failures_.fill(0);
  fade_t0_ = t;  // fade the torque in again from where the robot is
  for (std::size_t j = 0; j < static_cast<std::size_t>(kNumJoints); ++j) servo_limit_[j] = 0;
  // the measured posture, never a goal computed while faulted; torque enable and limits stay
  // as the newest command has them (relax: off)
  const ServoCommand newest = cmd_;
  cmd_ = ServoCommand::hold(robot_, joint_angles(robot_, last_));
  if (have_cmd_) {
    cmd_.torque_enable = newest.torque_enable;
    cmd_.torque_limit = newest.torque_limit;
  }
  prev_cmd_ = cmd_;
}

// the command of this cycle, after the safety rules: faulted, hold the last measured posture,
// then the fault action
ServoCommand DynamixelBackend::safe_command(double t) const {
  ServoCommand eff = cmd_;
  if (!faulted_) return eff;
  for (std::size_t j = 0; j < static_cast<std::size_t>(kNumJoints); ++j) {
    eff.goal_position[j] = hold_goal_[j];
    eff.moving_speed[j] = sent_speed_[j];
    eff.torque_enable[j] = sent_enable_[j];
  }
  if (t - fault_t0_ >= cfg_.servo.fault_hold_s && cfg_.servo.fault_action == FaultAction::kRelax)
    eff.torque_enable.fill(false);
  return eff;
}

// each bus's job for this cycle: what changed of the goals, speeds, enables and (faded in)
// torque limits
void DynamixelBackend::prepare_jobs(const ServoCommand& eff, bool relax_all, double t) {
  const double fade = cfg_.servo.torque_fade_s > 0
                          ? std::clamp((t - fade_t0_) / cfg_.servo.torque_fade_s, 0.0, 1.0)
                          : 1.0;
  for (auto& w : workers_) {
    Job& job = w->job;
    job = Job{};
    for (std::size_t k = 0; k < w->slots.size(); ++k) {
      const auto j = static_cast<std::size_t>(w->slots[k].joint);
      bool enable = eff.torque_enable[j];
      {
        std::lock_guard<std::mutex> lk(text_mu_);
        if (torque_off_[j] || relax_all) enable = false;
      }
      if (!enable_known_[j] || enable != sent_enable_[j]) job.write_enable = true;
      sent_enable_[j] = enable;
      enable_known_[j] = true;
      sent_goal_[j] = eff.goal_position[j];
      if (!speed_known_[j] || eff.moving_speed[j] != sent_speed_[j]) job.with_speed = true;
      sent_speed_[j] = eff.moving_speed[j];
      speed_known_[j] = true;
      // an operator's new torque limit for this servo is the operator's request, too
      if (eff.torque_limit[j] != prev_cmd_.torque_limit[j]) limit_locked_[j] = false;
      if (limit_locked_[j]) continue;  // a shutdown zeroed it: wait for the operator
      const auto want = static_cast<std::uint16_t>(std::lround(fade * eff.torque_limit[j]));
      if (want != servo_limit_[j]) {
        servo_limit_[j] = want;
        job.limit_slots.push_back(k);
      }
    }
  }
}

// the IMU and the touch sensors into st; a failed read keeps the previous sample (counted)
void DynamixelBackend::read_sensors(RawState& st) {
  if (imu_) {
    Eigen::Vector3d g, a;
    if (imu_->read(g, a, nullptr)) {
      st.gyro = g;
      st.accel = a;
    } else {
      ++imu_errors_;  // the previous sample stays
    }
  }
  for (std::size_t k = 0; k < 2; ++k) {
    bool touched = false;
    if (!touch_[k]) continue;
    if (touch_[k]->read(touched, nullptr))
      st.touch[k] = touched;
    else
      ++touch_errors_;
  }
}

// the buses' readings into st, with the safety rules on what they say; the reason to enter the
// fault state, or ""
std::string DynamixelBackend::check_buses(RawState& st, double t) {
  std::string why;
  for (auto& w : workers_) {
    decode(*w, st, t);
    const std::string bn = bus_name(w->bus, w->port->options().device);
    if (w->port->dead() && why.empty())
      why = bn + ": the port failed (closed or hung up); servos not answering";
    for (std::size_t k = 0; k < w->slots.size(); ++k) {
      const auto j = static_cast<std::size_t>(w->slots[k].joint);
      ServoState& s = st.servos[j];
      if (s.responding && (s.error & shutdown_mask_[j])) {
        // the servo shut itself down: torque off, torque limit 0 until rewritten (facts §2)
        servo_limit_[j] = 0;
        limit_locked_[j] = true;
        sent_enable_[j] = false;
      }
      if (s.responding && (s.error & cfg_.servo.error_mask)) {
        std::lock_guard<std::mutex> lk(text_mu_);
        if (cfg_.servo.error_action == ErrorAction::kTorqueOffServo) torque_off_[j] = true;
        if (cfg_.servo.error_action == ErrorAction::kRelaxAll) relax_all_ = true;
      }
      s.goal_position = sent_goal_[j];
      s.torque_enabled = sent_enable_[j];
      s.torque_limit = servo_limit_[j];
      if (failures_[j] >= cfg_.servo.timeout_limit && why.empty())
        why = servo_name(robot_.joint(static_cast<int>(j))) + " on " + bn + ": " +
              std::to_string(failures_[j]) +
              " consecutive failed exchanges (last: " + comm_name(w->readings[k].comm) + ")";
    }
  }
  return why;
}

Result DynamixelBackend::read(RawState& state) {
  if (!active_) {
    std::lock_guard<std::mutex> lk(text_mu_);
    error_ = "dynamixel: read while not active";
    return Result::kError;
  }
  const double t = tick();
  take_requests(t);
  // the command of this cycle, after the safety rules, becomes the buses' jobs
  const ServoCommand eff = safe_command(t);
  prepare_jobs(eff, relax_all_, t);
  prev_cmd_ = cmd_;
  // the buses run their cycle while this thread reads the IMU and the touch sensors
  start_cycle();
  RawState st = last_;
  read_sensors(st);
  if (!wait_cycle()) {
    std::lock_guard<std::mutex> lk(text_mu_);
    error_ = "dynamixel: a bus thread did not finish its cycle within 2 s";
    return Result::kError;
  }
  const std::string why = check_buses(st, t);
  st.time = t;
  st.cycle = cycle_++;
  last_ = st;
  if (!why.empty()) enter_fault(why, t);
  state = st;
  if (faulted_ && cfg_.servo.deactivate_on_fault) {
    std::lock_guard<std::mutex> lk(text_mu_);
    error_ = fault_;
    return Result::kDeactivate;
  }
  return Result::kOk;
}

// the cycle's byte count on one bus (docs/hardware.md): SYNC_WRITE of L = 2 to n servos, then
// n READs of 8 bytes, each 8 + 14 bytes plus the return delay
double DynamixelBackend::cycle_budget_ms(const Worker& w) const {
  const std::size_t n = w.slots.size();
  const double bt = w.port->byte_time_us();
  const double bytes = static_cast<double>(sync_write_bytes(2, n) +
                                           n * (instruction_bytes(2) + status_bytes(kStateLength)));
  return (bytes * bt + static_cast<double>(n) * 2.0 * cfg_.servo.return_delay) / 1000.0;
}

std::vector<BusReport> DynamixelBackend::bus_reports() const {
  std::vector<BusReport> out;
  for (const auto& w : workers_)
    out.push_back({w->bus, w->port->options().device, w->port->stats(), cycle_budget_ms(*w)});
  return out;
}

BusCounters DynamixelBackend::bus_counters() const {
  BusCounters c;
  for (const auto& r : bus_reports()) {
    c.timeouts += r.stats.timeouts;
    c.checksum_errors += r.stats.checksum_errors;
    c.device_errors += r.stats.device_errors;
    c.cycle_ms_max = std::max(c.cycle_ms_max, r.stats.cycle_ms_max);
  }
  c.fault = fault();
  return c;
}

std::vector<std::string> DynamixelBackend::health_summary() const {
  std::vector<std::string> out;
  char line[512];
  for (const auto& r : bus_reports()) {
    const BusStats& b = r.stats;
    std::snprintf(line, sizeof line,
                  "%s: %llu cycles, %.2f ms mean / %.2f ms max (%.2f on the wire); %llu timeouts, "
                  "%llu checksum errors, %llu device errors, %llu late replies, %llu tx failures, "
                  "%llu port errors",
                  bus_name(r.bus, r.device).c_str(), static_cast<unsigned long long>(b.cycles),
                  b.cycle_ms_mean, b.cycle_ms_max, r.budget_ms,
                  static_cast<unsigned long long>(b.timeouts),
                  static_cast<unsigned long long>(b.checksum_errors),
                  static_cast<unsigned long long>(b.device_errors),
                  static_cast<unsigned long long>(b.late_replies),
                  static_cast<unsigned long long>(b.tx_failures),
                  static_cast<unsigned long long>(b.port_errors));
    out.emplace_back(line);
  }
  std::string off;
  for (int j : torque_off_servos()) off += (off.empty() ? "" : ", ") + robot_.joint(j).name;
  const std::string f = fault();
  std::string s = "servos: " + (f.empty() ? std::string("no fault") : "FAULT: " + f);
  if (relax_all_) s += "; relax all latched";
  if (!off.empty()) s += "; torque off: " + off;
  s += "; " + std::to_string(imu_errors_.load()) + " IMU errors, " +
       std::to_string(touch_errors_.load()) + " touch errors, " + std::to_string(overruns_.load()) +
       " overruns";
  out.push_back(s);
  return out;
}

nlohmann::json DynamixelBackend::stats_json() const {
  nlohmann::json buses = nlohmann::json::array();
  for (const auto& r : bus_reports())
    buses.push_back({{"bus", r.bus},
                     {"device", r.device},
                     {"cycles", r.stats.cycles},
                     {"transactions", r.stats.transactions},
                     {"timeouts", r.stats.timeouts},
                     {"checksum_errors", r.stats.checksum_errors},
                     {"device_errors", r.stats.device_errors},
                     {"tx_failures", r.stats.tx_failures},
                     {"port_errors", r.stats.port_errors},
                     {"late_replies", r.stats.late_replies},
                     {"cycle_ms_mean", r.stats.cycle_ms_mean},
                     {"cycle_ms_max", r.stats.cycle_ms_max},
                     {"cycle_ms_computed", r.budget_ms}});
  nlohmann::json off = nlohmann::json::array();
  for (int j : torque_off_servos()) off.push_back(j);
  // raw spidev: the samples whose EA flag was set (DIAG_STAT has the reason)
  const auto* spi = dynamic_cast<const SpidevImu*>(imu_.get());
  return {{"buses", buses},
          {"imu_alarms", spi ? spi->alarms() : 0},
          {"fault", fault()},
          {"faulted", faulted()},
          {"relax_all", relax_all_.load()},
          {"torque_off_joints", off},
          {"imu_errors", imu_errors_.load()},
          {"touch_errors", touch_errors_.load()},
          {"overruns", overruns_.load()},
          {"realtime_bus_threads", rt_threads_.load()}};
}

}  // namespace bipedlab::hw
