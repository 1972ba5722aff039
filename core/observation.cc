#include "core/observation.h"

#include <Eigen/Geometry>
#include <cmath>
#include <stdexcept>

namespace bipedlab {

Observation observe(const RobotDescription& robot, const RawState& raw, const Estimate& est,
                    const JointVector& targets) {
  Observation o;
  o.time = raw.time;
  o.q = joint_angles(robot, raw);
  o.qdot = joint_velocities(robot, raw);
  o.targets = targets;
  o.gravity = est.fused.gravity;
  o.lin_vel = est.fused.lin_vel;
  o.ang_vel = est.fused.ang_vel;
  o.force = est.force;
  o.phase = est.phase;
  o.touch = raw.touch;
  o.estimate_valid = est.valid;
  o.fallen = est.fallen;
  for (const auto& s : raw.servos) o.servos_ok = o.servos_ok && s.responding;
  return o;
}

namespace {
// the head frame's x axis made horizontal by the estimated gravity, normalised; false without a
// gravity estimate or with the axis vertical
bool horizontal_forward(const Observation& o, Eigen::Vector3d& x) {
  if (o.gravity.norm() < 1e-6) return false;
  const Eigen::Vector3d down = o.gravity.normalized();
  x = Eigen::Vector3d::UnitX() - down * down.x();
  if (x.norm() < 1e-6) return false;
  x.normalize();
  return true;
}
}  // namespace

double forward_speed(const Observation& o) {
  Eigen::Vector3d x;
  return horizontal_forward(o, x) ? o.lin_vel.dot(x) : o.lin_vel.x();
}

double lateral_speed(const Observation& o) {
  // up × the horizontal forward axis: horizontal and perpendicular to it however the head tilts
  Eigen::Vector3d x;
  return horizontal_forward(o, x) ? o.lin_vel.dot((-o.gravity.normalized()).cross(x))
                                  : o.lin_vel.y();
}

double yaw_rate(const Observation& o) {
  if (o.gravity.norm() < 1e-6) return o.ang_vel.z();
  return -o.ang_vel.dot(o.gravity.normalized());  // about "up"
}

const char* heading_method_name(HeadingMethod m) {
  return m == HeadingMethod::kAttitude ? "attitude" : "rate";
}

bool parse_heading_method(const std::string& name, HeadingMethod& out) {
  if (name == "rate")
    out = HeadingMethod::kRate;
  else if (name == "attitude")
    out = HeadingMethod::kAttitude;
  else
    return false;
  return true;
}

void HeadingTracker::reset() {
  heading = 0.0;
  attitude_ = Eigen::Vector4d(1, 0, 0, 0);
  azimuth_ = 0.0;
  started_ = false;
}

double HeadingTracker::step_attitude(const Observation& o, double dt) {
  Eigen::Quaterniond r(attitude_[0], attitude_[1], attitude_[2], attitude_[3]);
  const Eigen::Vector3d down_world(0, 0, -1);
  // the first step only levels: the attitude starts there, at heading 0
  const double angle = started_ ? o.ang_vel.norm() * dt : 0.0;
  if (angle > 0) r = r * Eigen::Quaterniond(Eigen::AngleAxisd(angle, o.ang_vel.normalized()));
  // levelled: the smallest turn that takes the estimated gravity, seen in the world, to down
  if (o.gravity.norm() > 1e-6)
    r = Eigen::Quaterniond::FromTwoVectors(r * o.gravity.normalized(), down_world) * r;
  r.normalize();
  attitude_ = Eigen::Vector4d(r.w(), r.x(), r.y(), r.z());
  const Eigen::Vector3d fwd = r * Eigen::Vector3d::UnitX();
  const double az = std::atan2(fwd.y(), fwd.x());
  const double change = started_ ? std::remainder(az - azimuth_, 2.0 * M_PI) : 0.0;  // unwrapped
  azimuth_ = az;
  started_ = true;
  return change;
}

double HeadingTracker::add(const Observation& o, double dt) {
  heading += method == HeadingMethod::kAttitude ? step_attitude(o, dt) : yaw_rate(o) * dt;
  // the head frame's forward and left axes turned by `heading` from the start's
  return std::cos(heading) * forward_speed(o) - std::sin(heading) * lateral_speed(o);
}

const char* state_set_name(StateSet s) { return s == StateSet::kReduced ? "reduced" : "full"; }

bool parse_state_set(const std::string& name, StateSet& out) {
  if (name == "reduced")
    out = StateSet::kReduced;
  else if (name == "full")
    out = StateSet::kFull;
  else
    return false;
  return true;
}

int state_dim(StateSet s) { return s == StateSet::kReduced ? 21 : 47; }

std::vector<std::string> state_names(StateSet s, const RobotDescription& robot) {
  std::vector<std::string> n;
  auto joints = [&](const std::string& prefix) {
    for (const Joint& j : robot.joints()) n.push_back(prefix + j.name);
  };
  if (s == StateSet::kReduced) {
    joints("q/");  // eq. 5.4: x_r = [q, F_r, t_s]
    n.insert(n.end(), {"force/left", "force/right", "phase"});
    return n;
  }
  for (const char* v : {"gravity", "lin_vel", "ang_vel"})
    for (const char* a : {"/x", "/y", "/z"}) n.push_back(std::string(v) + a);
  joints("q/");
  joints("qdot/");
  n.insert(n.end(), {"touch/left", "touch/right"});
  return n;
}

Eigen::VectorXd state_vector(StateSet s, const Observation& o) {
  Eigen::VectorXd x(state_dim(s));
  if (s == StateSet::kReduced) {
    x << o.q, o.force[0], o.force[1], o.phase;  // eq. 5.4
    return x;
  }
  x << o.gravity, o.lin_vel, o.ang_vel, o.q, o.qdot, double(o.touch[0]), double(o.touch[1]);
  return x;
}

const std::vector<std::string>& full_state_groups() {
  static const std::vector<std::string> g = {"gravity", "lin_vel", "ang_vel", "q", "qdot", "touch"};
  return g;
}

std::string full_state_group_list() {
  const std::vector<std::string>& g = full_state_groups();
  std::string s;
  for (std::size_t k = 0; k < g.size(); ++k)
    s += (k == 0 ? "" : k + 1 == g.size() ? " or " : ", ") + g[k];
  return s;
}

namespace {
constexpr int kGroupSize[] = {3, 3, 3, kNumJoints, kNumJoints, 2};  // full_state_groups()
constexpr int kQStart = 9, kQdotStart = 9 + kNumJoints;
}  // namespace

Eigen::MatrixXd own_joint_weight_mask(const std::vector<std::vector<int>>& output_joints,
                                      bool with_heading) {
  Eigen::MatrixXd m =
      Eigen::MatrixXd::Ones(Eigen::Index(output_joints.size()), learner_state_dim(with_heading));
  for (std::size_t k = 0; k < output_joints.size(); ++k) {
    const Eigen::Index r = Eigen::Index(k);
    m.row(r).segment(kQStart, 2 * kNumJoints).setZero();
    for (int j : output_joints[k]) {
      if (j < 0 || j >= kNumJoints)
        throw std::invalid_argument("output " + std::to_string(k) + ": joint index " +
                                    std::to_string(j) + " outside 0.." +
                                    std::to_string(kNumJoints - 1));
      m(r, kQStart + j) = m(r, kQdotStart + j) = 1.0;
    }
  }
  return m;
}

Eigen::VectorXd full_state_mask(const std::vector<std::string>& groups, bool with_heading) {
  Eigen::VectorXd m = Eigen::VectorXd::Zero(learner_state_dim(with_heading));
  for (const std::string& name : groups) {
    if (name == kHeadingGroup) {
      if (!with_heading)
        throw std::invalid_argument("state group 'heading' is not in a state without the heading");
      m[m.size() - 1] = 1.0;
      continue;
    }
    int start = 0;
    std::size_t k = 0;
    for (; k < full_state_groups().size() && full_state_groups()[k] != name; ++k)
      start += kGroupSize[k];
    if (k == full_state_groups().size())
      throw std::invalid_argument("unknown state group '" + name + "' (expected " +
                                  full_state_group_list() + ")");
    m.segment(start, kGroupSize[k]).setOnes();
  }
  return m;
}

int learner_state_dim(bool with_heading) {
  return state_dim(StateSet::kFull) + (with_heading ? 1 : 0);
}

Eigen::VectorXd learner_state(const Observation& o, const HeadingTracker* heading) {
  if (!heading) return state_vector(StateSet::kFull, o);
  Eigen::VectorXd x(learner_state_dim(true));
  x << state_vector(StateSet::kFull, o), heading->heading;
  return x;
}

}  // namespace bipedlab
