#include "jobs/policy_jobs.h"

#include <Eigen/Eigenvalues>
#include <cmath>
#include <deque>
#include <random>
#include <sstream>

#include "core/ax12.h"
#include "net/convert.h"

namespace bipedlab {

namespace {

constexpr double kRadPerUnit = ax12::kDegPerPositionUnit * M_PI / 180.0;

double yaw_of_quat(const wire::GroundTruth& t) {
  if (t.base_quat_size() != 4) return 0.0;
  const Eigen::Quaterniond q(t.base_quat(0), t.base_quat(1), t.base_quat(2), t.base_quat(3));
  const Eigen::Vector3d x = q.toRotationMatrix().col(0);
  return std::atan2(x.y(), x.x());
}

bool fell(const ControlLink& link, const wire::StateFrame& f) {
  return link.has_truth() && f.has_truth() ? f.truth().fallen() : f.estimate().falling();
}

// the servos' mechanical power Σ |τ·ω| (W): τ from the present load (a fraction of the stall
// torque at the frame's voltage), ω the present speed
double servo_power_w(const wire::StateFrame& f) {
  double p = 0.0;
  for (const wire::ServoFrame& s : f.servos()) {
    const double volts = s.voltage_dv() > 0 ? 0.1 * s.voltage_dv() : 12.0;
    const double tau = ax12::load_fraction_from_raw(std::uint16_t(s.present_load())) *
                       ax12::kStallTorqueNm * volts / 12.0;
    p += std::abs(tau * s.velocity_rad_s());
  }
  return p;
}

// RMS over the 12 leg joints (indices 6..17) of a − b, in degrees
double leg_gap_deg(const JointVector& a, const JointVector& b) {
  return std::sqrt((a - b).tail(12).squaredNorm() / 12.0) * 180.0 / M_PI;
}

// the common measurement of a walk, one frame at a time
struct WalkMeter {
  const ControlLink& link;
  const WalkConfig& cfg;
  WalkResult r;
  Eigen::Vector3d start = Eigen::Vector3d::Zero();
  double yaw0 = 0.0, yaw_turned = 0.0, est_dist = 0.0, est_total = 0.0;
  double gap_sum = 0.0, hold_sum = 0.0;
  long long gap_n = 0, hold_n = 0;
  HeadingTracker heading{}, attitude{HeadingMethod::kAttitude};
  std::deque<double> recent{};  // moved() over the last second of walking frames (Fall)

  void begin(const wire::StateFrame& f) {
    if (link.has_truth()) {
      start = net::from_vec(f.truth().base_pos());
      yaw0 = yaw_of_quat(f.truth());
      yaw_turned = 0.0;
    }
    est_dist = 0.0;
    heading.reset();
    attitude.reset();
    recent.clear();
  }
  double moved(const wire::StateFrame& f) const {
    return link.has_truth() ? (net::from_vec(f.truth().base_pos()) - start).x() : est_dist;
  }
  // one walking frame at walk time t with the command that produced it
  void frame(const wire::StateFrame& f, double t, const JointVector& cmd, const JointVector& q) {
    r.duration_s += kControlPeriod;
    r.mech_energy_j += servo_power_w(f) * kControlPeriod;
    // the fused velocity in the head frame: its forward component (x), for hardware
    Observation o;
    o.gravity = net::from_vec(f.estimate().gravity());
    o.lin_vel = net::from_vec(f.estimate().velocity());
    o.ang_vel = net::from_vec(f.estimate().angular_velocity());
    est_dist += forward_speed(o) * kControlPeriod;
    recent.push_back(moved(f));  // after est_dist: this frame's position in either measure
    if (recent.size() > std::size_t(std::lround(1.0 / kControlPeriod)) + 1) recent.pop_front();
    heading.add(o, kControlPeriod);
    r.heading_change_estimate_deg = heading.heading * 180.0 / M_PI;
    attitude.add(o, kControlPeriod);
    r.heading_change_attitude_deg = attitude.heading * 180.0 / M_PI;
    const bool holding = cfg.hold_at_s >= 0 && t >= cfg.hold_at_s && t < cfg.hold_at_s + cfg.hold_s;
    const double gap = leg_gap_deg(cmd, q);
    if (holding) {
      hold_sum += gap;
      ++hold_n;
    } else {
      gap_sum += gap;
      ++gap_n;
    }
    if (link.has_truth()) {  // unwrapped: each step's change wrapped to (−π, π], summed
      const double yaw = yaw_of_quat(f.truth());
      yaw_turned += std::remainder(yaw - yaw0, 2.0 * M_PI);
      yaw0 = yaw;
      r.heading_change_deg = yaw_turned * 180.0 / M_PI;
    }
    if (std::lround(t / kControlPeriod) % 10 == 0) {
      r.trace_t.push_back(r.duration_s);
      r.trace_x.push_back(r.distance_m + moved(f));
    }
  }
  void end_episode(const wire::StateFrame& f) {
    r.distance_m += moved(f);
    est_total += est_dist;
    if (link.has_truth()) {
      r.heading_turned_deg += std::abs(yaw_turned) * 180.0 / M_PI;
      r.lateral_m += std::abs((net::from_vec(f.truth().base_pos()) - start).y());
    }
  }
  void finish() {
    r.speed_cm_s = r.duration_s > 0 ? 100.0 * r.distance_m / r.duration_s : 0.0;
    if (r.falls == 0) r.distance_before_fall_m = r.distance_m;
    r.speed_until_fall_cm_s =
        r.duration_s > 0 ? 100.0 * r.distance_before_fall_m / r.duration_s : 0.0;
    r.speed_source = link.has_truth() ? "ground_truth" : "estimate";
    r.speed_estimate_cm_s = r.duration_s > 0 ? 100.0 * est_total / r.duration_s : 0.0;
    r.gap_deg = gap_n ? gap_sum / double(gap_n) : 0.0;
    r.hold_gap_deg = hold_n ? hold_sum / double(hold_n) : -1.0;
    r.ok = r.error.empty();
  }
};

// a walk under a controller: `start` enters the walking mode, `control` returns the targets
// of a step (nullptr: the resident's own gait) and the command to compare with the posture
template <typename Start, typename Control>
WalkResult run_walk(ControlLink& link, const WalkConfig& cfg, const JobProgress& progress,
                    Start start, Control control) {
  WalkMeter m{link, cfg, {}};
  wire::StateFrame f;
  std::string why;
  std::uint64_t episode = 0;
  auto fail = [&](const std::string& e) {
    m.r.error = e;
    m.finish();
    return m.r;
  };
  if (!stand_up(link, cfg.seed, cfg.stand_s, f, &why) || !start(f, &why))
    return fail("walk: " + why);
  m.begin(f);
  const long long steps = std::llround(cfg.duration_s / kControlPeriod);
  double t = 0.0;  // walking time of this episode
  bool held = false;
  std::size_t next_push = 0;
  for (long long k = 0; k < steps; ++k) {
    JointVector cmd;
    const bool own = control(f, cmd);
    // the pushes due by this walk time (the walk's, over its stretches)
    const std::size_t pushed = next_push;
    if (!apply_pushes(link, cfg.pushes, &next_push, m.r.duration_s, &why))
      return fail("walk: push: " + why);
    m.r.pushes += int(next_push - pushed);
    if (!held && cfg.hold_at_s >= 0 && t >= cfg.hold_at_s && !cfg.hold_body.empty()) {
      std::stringstream bodies(cfg.hold_body);  // comma-separated
      for (std::string body; std::getline(bodies, body, ',');)
        if (!body.empty() && !link.hold(body, cfg.hold_s, &why)) return fail("walk: hold: " + why);
      held = true;
    }
    if (!link.step(own ? &cmd : nullptr, f, &why)) {
      m.end_episode(f);
      return fail("walk: " + why);
    }
    JointVector q;
    for (int i = 0; i < kNumJoints; ++i) q[i] = f.servos(i).angle_rad();
    if (!own)
      for (int i = 0; i < kNumJoints; ++i) cmd[i] = f.targets_rad(i);
    m.frame(f, t, cmd, q);
    t += kControlPeriod;
    if (fell(link, f)) {
      ++m.r.falls;
      WalkResult::Fall ev;
      ev.t = t;
      const Eigen::Vector3d g = net::from_vec(f.estimate().gravity());
      ev.tilt_est_deg =
          std::acos(std::clamp(-g.z() / std::max(g.norm(), 1e-9), -1.0, 1.0)) * 180.0 / M_PI;
      ev.estimator_flag = f.estimate().falling();
      if (!m.recent.empty()) {
        ev.advance_last_s_m = m.moved(f) - m.recent.front();
        ev.advance_window_s = double(m.recent.size() - 1) * kControlPeriod;
      }
      if (link.has_truth() && f.has_truth()) {
        ev.base_z_m = f.truth().base_pos().z();
        ev.tilt_true_deg = f.truth().tilt_deg();
      }
      m.r.fall_events.push_back(ev);
      m.end_episode(f);
      if (m.r.falls == 1) m.r.distance_before_fall_m = m.r.distance_m;
      if (!link.lockstep()) {
        link.send_mode(wire::MODE_STOP, nullptr);
        return fail("walk: the robot fell at walk time " + std::to_string(m.r.duration_s) + " s");
      }
      if (!stand_up(link, cfg.seed + 1000 * ++episode, cfg.stand_s, f, &why) || !start(f, &why))
        return fail("walk: " + why);
      m.begin(f);
      t = 0.0;
      continue;
    }
    if (progress && (k + 1) % 1000 == 0) {
      std::ostringstream s;
      s.precision(3);
      s << "walk: " << (k + 1) / 100 << " / " << steps / 100 << " s, "
        << 100.0 * (m.r.distance_m + m.moved(f)) / m.r.duration_s << " cm/s, falls " << m.r.falls;
      progress(s.str());
    }
  }
  m.end_episode(f);
  m.finish();
  return m.r;
}

}  // namespace

bool stand_up(ControlLink& link, std::uint64_t seed, double stand_s, wire::StateFrame& f,
              std::string* why, const PhysicsVariation* physics) {
  if (!link.start_episode(seed, physics, why)) return false;
  if (!link.send_mode(wire::MODE_STAND, why)) return false;
  const int steps = int(std::lround(stand_s / kControlPeriod));
  for (int i = 0; i < std::max(steps, 1); ++i)
    if (!link.step(nullptr, f, why)) return false;
  return true;
}

bool apply_pushes(ControlLink& link, const std::vector<TorsoPush>& pushes, std::size_t* next,
                  double t_s, std::string* why) {
  for (; *next < pushes.size() && pushes[*next].t_s <= t_s; ++*next) {
    const TorsoPush& p = pushes[*next];
    if (!link.push("torso", p.force, p.duration_s, why)) return false;
  }
  return true;
}

bool calibrate_imu(ControlLink& link, std::uint64_t seed, std::string* text, std::string* why,
                   const std::function<bool(double)>& progress) {
  wire::StateFrame f;
  if (!stand_up(link, seed, 1.0, f, why) || !link.send_mode(wire::MODE_CALIBRATE, why))
    return false;
  for (int k = 0; k < 60000; ++k) {  // 10 min of robot time at most (a run takes ~54 s)
    if (!link.step(nullptr, f, why)) return false;
    if (f.mode() != wire::MODE_CALIBRATE && k > 0) break;
    if (k % 100 == 0 && progress && !progress(f.calibration().fraction())) {
      link.send_mode(wire::MODE_STOP, nullptr);
      *why = "stopped";
      return false;
    }
  }
  if (f.calibration().state() != wire::CAL_DONE) {
    *why = f.calibration().text().empty() ? std::string("did not finish") : f.calibration().text();
    return false;
  }
  if (text) *text = f.calibration().text();
  return true;
}

RecordResult record_gait(ControlLink& link, const RobotDescription& robot, const Gait& gait,
                         const RecordConfig& cfg, const JobProgress& progress) {
  RecordResult r;
  wire::StateFrame f;
  std::string why;
  const long long steps = std::llround(cfg.cycles * gait.cycle_s() / kControlPeriod);
  std::vector<Eigen::VectorXd> xs, us;
  std::vector<double> ts;
  std::vector<int> runs;
  for (int run = 0; run < std::max(cfg.runs, 1); ++run) {
    if (!stand_up(link, cfg.seed + std::uint64_t(run), cfg.stand_s, f, &why) ||
        !link.send_mode(wire::MODE_GAIT, &why)) {
      r.error = "record: " + why;
      return r;
    }
    Observation prev;
    bool have_prev = false;
    long long k = 0;
    for (int guard = 0; k < steps; ++guard) {
      if (!link.step(nullptr, f, &why)) {
        r.error = "record: " + why;
        return r;
      }
      if (fell(link, f)) {
        r.error = "record: the robot fell in run " + std::to_string(run + 1) + " at " +
                  std::to_string(double(k) * kControlPeriod) + " s; nothing recorded";
        return r;
      }
      if (f.status() != "gait") {  // still moving to p0
        if (guard > 1000) {
          r.error = "record: the robot did not reach p0 (" + f.status() + ")";
          return r;
        }
        continue;
      }
      const Observation o = observation_from(f, robot);
      if (have_prev) {
        // eq. 5.4: x_r at t with the command the gait gives at t + 1
        xs.push_back(state_vector(cfg.state, prev));
        us.push_back(o.targets);
        ts.push_back(prev.time);
        runs.push_back(run);
      }
      prev = o;
      have_prev = true;
      ++k;
      if (progress && k % 100 == 0)
        progress("record: run " + std::to_string(run + 1) + "/" + std::to_string(cfg.runs) + ", " +
                 std::to_string(k / 100) + " / " + std::to_string(steps / 100) + " s");
    }
  }
  r.data.state = cfg.state;
  r.data.x.resize(state_dim(cfg.state), Eigen::Index(xs.size()));
  r.data.u.resize(kNumJoints, Eigen::Index(us.size()));
  for (std::size_t i = 0; i < xs.size(); ++i) {
    r.data.x.col(Eigen::Index(i)) = xs[i];
    r.data.u.col(Eigen::Index(i)) = us[i];
  }
  r.data.time = ts;
  r.data.run = runs;
  r.data.meta = {{"seed", cfg.seed},          {"cycles", cfg.cycles},       {"runs", cfg.runs},
                 {"gait", gait.name},         {"gait_source", gait.source}, {"robot", robot.name()},
                 {"robot_hash", robot.hash()}};
  r.ok = true;
  return r;
}

FitArrays prepare_fit_arrays(const InverseDataset& data, const FitConfig& cfg) {
  FitArrays r;
  if (data.size() < 10) {
    r.error = "fit: the dataset has " + std::to_string(data.size()) + " samples (need ≥ 10)";
    return r;
  }
  if (!data.x.allFinite() || !data.u.allFinite()) {
    r.error = "fit: the dataset holds non-finite values";
    return r;
  }
  // u_{t+τ} = g(x_t) (§3.2): the dataset pairs x_t with u_{t+1}; pair x_t with the command
  // τ − 1 samples later, within the same run
  const Eigen::Index shift = std::max(cfg.horizon, 1) - 1;
  std::vector<Eigen::Index> keep;
  for (Eigen::Index i = 0; i + shift < data.size(); ++i)
    if (data.run.empty() || data.run[size_t(i)] == data.run[size_t(i + shift)]) keep.push_back(i);
  if (keep.size() < 10) {
    r.error = "fit: the horizon " + std::to_string(cfg.horizon) + " leaves too few samples";
    return r;
  }
  Eigen::MatrixXd X(data.x.rows(), Eigen::Index(keep.size())), U(kNumJoints, X.cols());
  for (std::size_t k = 0; k < keep.size(); ++k) {
    X.col(Eigen::Index(k)) = data.x.col(keep[k]);
    U.col(Eigen::Index(k)) = data.u.col(keep[k] + shift);
  }
  // §5.3: inputs divided by their std; the outputs scaled back to the commands' range
  r.input = Standardizer::fit(X, 1e-3);
  r.output = Standardizer::fit(U, kRadPerUnit);
  // the MSE in servo units²: error of the standardised output × std / (rad per unit)
  r.unit = r.output.scale / kRadPerUnit;
  Eigen::MatrixXd Xs = r.input.apply(X), Us = r.output.apply(U);
  if (cfg.augment > 0) {
    std::mt19937_64 rng(cfg.train.seed ^ 0x5eedULL);
    std::normal_distribution<double> n01;
    const Eigen::Index n = Xs.cols();
    Eigen::MatrixXd Xa(Xs.rows(), n * (cfg.augment + 1)), Ua(Us.rows(), Xa.cols());
    for (int c = 0; c <= cfg.augment; ++c) {
      Xa.middleCols(c * n, n) = Xs;
      Ua.middleCols(c * n, n) = Us;
      if (c > 0)
        Xa.middleCols(c * n, n) +=
            cfg.noise * Eigen::MatrixXd::NullaryExpr(Xs.rows(), n, [&] { return n01(rng); });
    }
    Xs.swap(Xa);
    Us.swap(Ua);
  }
  r.X.swap(Xs);
  r.Y.swap(Us);
  r.ok = true;
  return r;
}

FitResult fit_inverse_policy(const InverseDataset& data, const RobotDescription& robot,
                             const FitConfig& cfg, const TrainProgress& progress) {
  (void)robot;
  FitResult r;
  FitArrays a = prepare_fit_arrays(data, cfg);
  if (!a.ok) {
    r.error = a.error;
    return r;
  }
  InversePolicy& p = r.policy;
  p.state = data.state;
  p.input = a.input;
  p.output = a.output;
  p.net = Mlp({state_dim(data.state), cfg.hidden, kNumJoints}, Activation::kSigmoid);
  p.net.init(cfg.train.seed);
  p.pd = cfg.pd;
  r.train = train_mse(p.net, a.X, a.Y, a.unit, cfg.train, progress);
  if (!r.train.ok) {
    r.error = "fit: " + r.train.message;
    return r;
  }
  p.meta = {{"mse_servo_units2", r.train.mse},
            {"epochs", r.train.epochs},
            {"samples", data.size()},
            {"hidden", cfg.hidden},
            {"horizon_steps", cfg.horizon},
            {"augment", cfg.augment},
            {"augment_noise", cfg.noise},
            {"method", cfg.train.method},
            {"dataset", data.meta}};
  r.ok = true;
  return r;
}

WalkResult walk_policy(ControlLink& link, const RobotDescription& robot, const Gait& gait,
                       const InversePolicy& policy, const WalkConfig& cfg,
                       const JobProgress& progress, const ResidualFactory& residuals) {
  (void)gait;
  PolicyController controller(robot, policy);
  Residual residual;
  auto start = [&](const wire::StateFrame& f, std::string* why) {
    controller.reset(observation_from(f, robot).q);
    if (residuals) residual = residuals();
    return link.send_mode(wire::MODE_EXTERNAL, why);
  };
  auto control = [&](const wire::StateFrame& f, JointVector& cmd) {
    const Observation o = observation_from(f, robot);
    if (!residual) {
      cmd = controller.command(o);
      return true;
    }
    const JointVector du = residual(o);
    cmd = controller.command(o, &du);
    return true;
  };
  return run_walk(link, cfg, progress, start, control);
}

WalkResult walk_gait(ControlLink& link, const RobotDescription& robot, const Gait& gait,
                     const WalkConfig& cfg, const JobProgress& progress) {
  (void)robot;
  (void)gait;
  auto start = [&](const wire::StateFrame&, std::string* why) {
    return link.send_mode(wire::MODE_GAIT, why);
  };
  auto control = [](const wire::StateFrame&, JointVector&) { return false; };
  return run_walk(link, cfg, progress, start, control);
}

nlohmann::json WalkResult::to_json() const {
  nlohmann::json j = {{"duration_s", duration_s},
                      {"distance_m", distance_m},
                      {"speed_cm_s", speed_cm_s},
                      {"distance_before_fall_m", distance_before_fall_m},
                      {"speed_until_fall_cm_s", speed_until_fall_cm_s},
                      {"speed_source", speed_source},
                      {"speed_estimate_cm_s", speed_estimate_cm_s},
                      {"falls", falls},
                      {"heading_change_deg", heading_change_deg},
                      {"heading_change_estimate_deg", heading_change_estimate_deg},
                      {"heading_change_attitude_deg", heading_change_attitude_deg},
                      {"heading_turned_deg", heading_turned_deg},
                      {"lateral_m", lateral_m},
                      {"mech_energy_j", mech_energy_j},
                      {"pushes", pushes},
                      {"command_gap_deg", gap_deg}};
  if (hold_gap_deg >= 0) j["hold_command_gap_deg"] = hold_gap_deg;
  nlohmann::json falls_j = nlohmann::json::array();
  for (const Fall& e : fall_events)
    falls_j.push_back({{"t_s", e.t},
                       {"base_z_m", e.base_z_m},
                       {"tilt_true_deg", e.tilt_true_deg},
                       {"tilt_estimate_deg", e.tilt_est_deg},
                       {"estimator_flag", e.estimator_flag},
                       {"advance_last_s_m", e.advance_last_s_m},
                       {"advance_window_s", e.advance_window_s}});
  j["fall_events"] = falls_j;
  if (!error.empty()) j["error"] = error;
  return j;
}

PcaResult pca_of(const InverseDataset& data) {
  PcaResult r;
  auto pcs = [](const Eigen::MatrixXd& m, int k, double& frac) {
    // standardised features (joint angles and forces have different units)
    Standardizer s = Standardizer::fit(m, 1e-9);
    const Eigen::MatrixXd z = s.apply(m);
    const Eigen::MatrixXd cov = z * z.transpose() / double(std::max<Eigen::Index>(z.cols() - 1, 1));
    Eigen::SelfAdjointEigenSolver<Eigen::MatrixXd> es(cov);
    const Eigen::VectorXd ev = es.eigenvalues().reverse();
    const Eigen::MatrixXd V = es.eigenvectors().rowwise().reverse().leftCols(k);
    frac = ev.head(k).sum() / std::max(ev.sum(), 1e-300);
    return Eigen::MatrixXd(z.transpose() * V);
  };
  r.state_pc = pcs(data.x, 2, r.state_var2);
  r.action_pc = pcs(data.u, 1, r.action_var1).col(0);
  return r;
}

}  // namespace bipedlab
