#include "jobs/control_link.h"

#include <stdexcept>

#include "net/convert.h"
#include "net/lockstep_client.h"

namespace bipedlab {

namespace {

class LockstepLink : public ControlLink {
 public:
  LockstepLink(const net::ClientOptions& opts, bool truth) : c_(with_truth(opts, truth)) {
    if (!c_.connect()) throw std::runtime_error(c_.error());
    truth_ = truth && has_capability(c_.server_info(), "ground_truth");
    sim_ = has_capability(c_.server_info(), "sim_controls");
  }
  bool send_mode(wire::ModeKind m, std::string* why) override {
    pending_ = c_.send_mode(m);
    if (pending_ == 0 && why) *why = "not connected";
    return pending_ != 0;
  }
  bool sim_control(const wire::SimControl& sc, std::string* why) override {
    pending_ = c_.send_sim_control(sc);
    if (pending_ == 0 && why) *why = "not connected";
    return pending_ != 0;
  }
  bool step(const JointVector* targets, wire::StateFrame& out, std::string* why) override {
    if (!c_.step(targets, last_time_ + 0.1, out)) {
      if (why) *why = c_.error();
      return false;
    }
    last_time_ = out.time();
    if (pending_ != 0) {
      std::string err;
      const std::uint32_t seq = pending_;
      pending_ = 0;
      if (!c_.reply(seq, &err) && !err.empty()) {
        if (why) *why = "the resident refused a command: " + err;
        return false;
      }
    }
    return true;
  }
  bool lockstep() const override { return true; }
  bool has_truth() const override { return truth_; }
  bool sim_resets() const override { return sim_; }

 private:
  static net::ClientOptions with_truth(net::ClientOptions o, bool truth) {
    o.ground_truth = truth;
    o.controller = true;
    return o;
  }
  static bool has_capability(const wire::ServerInfo& info, const std::string& cap) {
    for (const auto& c : info.capabilities())
      if (c == cap) return true;
    return false;
  }
  net::LockstepClient c_;
  std::uint32_t pending_ = 0;
  double last_time_ = 0.0;
  bool truth_ = false;
  bool sim_ = false;
};

class RealtimeLink : public ControlLink {
 public:
  RealtimeLink(const net::ClientOptions& opts, bool truth) {
    net::ClientOptions o = opts;
    o.controller = true;
    o.ground_truth = truth;
    c_ = std::make_shared<net::Client>(o);
    if (!c_->connect()) throw std::runtime_error(c_->error());
    init(truth);
  }
  // a client already connected (the app's session): it must hold the lease
  RealtimeLink(std::shared_ptr<net::Client> c, bool truth) : c_(std::move(c)) {
    if (!c_ || !c_->connected()) throw std::runtime_error("not connected");
    init(truth);
  }
  void init(bool truth) {
    if (!c_->is_controller())
      throw std::runtime_error(
          "another client holds the controller lease (take it over with "
          "the app's take-over, or stop that client)");
    const wire::ServerInfo info = c_->server_info();  // a copy: iterate a live object
    for (const auto& c : info.capabilities()) {
      truth_ = truth_ || c == "ground_truth";
      sim_ = sim_ || c == "sim_controls";
    }
    truth_ = truth_ && truth;
    wire::StateFrame f;
    if (c_->latest_state(f)) cycle_ = f.cycle();
  }
  bool send_mode(wire::ModeKind m, std::string* why) override {
    return wait(c_->send_mode(m), why);
  }
  bool sim_control(const wire::SimControl& sc, std::string* why) override {
    return wait(c_->send_sim_control(sc), why);
  }
  bool step(const JointVector* targets, wire::StateFrame& out, std::string* why) override {
    if (targets) c_->send_targets(*targets, last_time_ + 0.1);
    if (!c_->wait_state(cycle_, out, 1.0)) {
      if (why) *why = c_->connected() ? "no state from the robot for 1 s" : "connection lost";
      return false;
    }
    cycle_ = out.cycle();
    last_time_ = out.time();
    return true;
  }
  bool lockstep() const override { return false; }
  bool has_truth() const override { return truth_; }
  bool sim_resets() const override { return sim_; }

 private:
  bool wait(std::uint32_t seq, std::string* why) {
    if (seq == 0) {
      if (why) *why = "not connected";
      return false;
    }
    std::string err;
    if (!c_->wait_reply(seq, 2.0, &err)) {
      if (why) *why = err.empty() ? "no reply from the robot" : err;
      return false;
    }
    return true;
  }
  std::shared_ptr<net::Client> c_;
  std::uint64_t cycle_ = 0;
  double last_time_ = 0.0;
  bool truth_ = false;
  bool sim_ = false;
};

}  // namespace

bool ControlLink::reset(std::uint64_t seed, std::string* why, const PhysicsVariation* physics) {
  wire::SimControl sc;
  sc.mutable_reset()->set_seed(seed);
  if (physics) {
    const std::string bad = physics->invalid();
    if (!bad.empty()) {
      if (why) *why = "reset: physics." + bad + " out of its range";
      return false;
    }
    wire::SimPhysics* p = sc.mutable_reset()->mutable_physics();
    p->set_friction_scale(physics->friction_scale);
    p->set_mass_scale(physics->mass_scale);
    p->set_strength_scale(physics->strength_scale);
    p->set_voltage(physics->voltage);
  }
  return sim_control(sc, why);
}

bool ControlLink::hold(const std::string& body, double duration_s, std::string* why) {
  wire::SimControl sc;
  sc.mutable_hold()->set_body(body);
  sc.mutable_hold()->set_duration_s(duration_s);
  return sim_control(sc, why);
}

bool ControlLink::push(const std::string& body, const Eigen::Vector3d& force, double duration_s,
                       std::string* why) {
  wire::SimControl sc;
  sc.mutable_force()->set_body(body);
  net::set_vec(sc.mutable_force()->mutable_force(), force);
  sc.mutable_force()->set_duration_s(duration_s);
  return sim_control(sc, why);
}

std::unique_ptr<ControlLink> connect_link(const net::ClientOptions& opts, bool truth) {
  // ask the resident what it is: a short observer connection
  net::ClientOptions probe = opts;
  probe.controller = false;
  probe.state_stream = false;
  net::Client c(probe);
  if (!c.connect()) throw std::runtime_error(c.error());
  const bool lockstep = c.server_info().lockstep();
  c.close();
  if (lockstep) return std::make_unique<LockstepLink>(opts, truth);
  return std::make_unique<RealtimeLink>(opts, truth);
}

std::unique_ptr<ControlLink> realtime_link(std::shared_ptr<net::Client> client, bool truth) {
  return std::make_unique<RealtimeLink>(std::move(client), truth);
}

Observation observation_from(const wire::StateFrame& f, const RobotDescription& robot) {
  (void)robot;
  Observation o;
  o.time = f.time();
  for (int i = 0; i < kNumJoints && i < f.servos_size(); ++i) {
    o.q[i] = f.servos(i).angle_rad();
    o.qdot[i] = f.servos(i).velocity_rad_s();
    o.servos_ok = o.servos_ok && f.servos(i).responding();
  }
  if (f.servos_size() < kNumJoints) o.servos_ok = false;
  for (int i = 0; i < kNumJoints && i < f.targets_rad_size(); ++i) o.targets[i] = f.targets_rad(i);
  const wire::Estimate& e = f.estimate();
  o.gravity = net::from_vec(e.gravity());
  o.lin_vel = net::from_vec(e.velocity());
  o.ang_vel = net::from_vec(e.angular_velocity());
  o.force = {e.force_left(), e.force_right()};
  o.phase = e.phase();
  o.touch = {f.touch_left(), f.touch_right()};
  o.estimate_valid = e.valid();
  // a protected robot (the supervisor's fall protection: a fall predicted or detected) is a
  // fallen one for every job
  o.fallen = e.falling() || f.mode() == wire::MODE_PROTECT;
  return o;
}

}  // namespace bipedlab
