#include "app/fall_trials.h"

#include <algorithm>
#include <cmath>
#include <random>
#include <stdexcept>

#include "core/ax12.h"
#include "core/estimator.h"
#include "sim/mj_model.h"

namespace bipedlab {

namespace {
constexpr double kDeg = 3.14159265358979323846 / 180.0;

// a seeded generator per (seed, run, purpose)
std::mt19937_64 rng_for(std::uint64_t seed, int run, std::uint64_t salt) {
  std::seed_seq s{seed, static_cast<std::uint64_t>(run), salt};
  return std::mt19937_64(s);
}
double uniform(std::mt19937_64& g, double lo, double hi) {
  return std::uniform_real_distribution<double>(lo, hi)(g);
}
// the horizontal distance of the robot's centre of mass from the midpoint of its soles
double com_offset(const sim::SimBackend& b) {
  const mjModel* m = b.mj_model();
  const mjData* d = b.mj_data();
  const int torso = mj_name2id(m, mjOBJ_BODY, "torso");
  const int l = mj_name2id(m, mjOBJ_SITE, "l_sole"), r = mj_name2id(m, mjOBJ_SITE, "r_sole");
  const auto at = [](const mjtNum* v, int i) { return Eigen::Vector2d(v[3 * i], v[3 * i + 1]); };
  return (at(d->subtree_com, torso) - 0.5 * (at(d->site_xpos, l) + at(d->site_xpos, r))).norm();
}
}  // namespace

FallRig::FallRig(std::uint64_t seed, const SupervisorConfig& cfg)
    : robot_(RobotDescription::load(RobotDescription::default_path())),
      gait_(Gait::load(Gait::default_path(), robot_)) {
  auto model = sim::RobotModel::load(sim::RobotModel::default_path(), robot_);
  backend_ = std::make_unique<sim::SimBackend>(robot_, model,
                                               sim::SimConfig::load(sim::SimConfig::default_path()),
                                               seed, sim::Clock::kLockstep);
  backend_->set_standing_posture(gait_.postures[0]);
  if (backend_->configure() != Result::kOk) throw std::runtime_error(backend_->last_error());
  loop_ = std::make_unique<ResidentLoop>(*backend_, robot_, gait_, cfg, true);
  loop_->enable_estimator(EstimatorConfig::load(EstimatorConfig::default_path()));
  if (loop_->start() != Result::kOk) throw std::runtime_error(backend_->last_error());
}

FallRig::~FallRig() { loop_->stop(); }

void FallRig::reset(std::uint64_t seed, Mode mode) {
  loop_->post([seed, mode](LoopContext& c) {
    c.sim->reset(seed, 0.5);
    if (c.estimator) c.estimator->reset();
    c.reread = true;
    c.supervisor.request_mode(mode, c.time);
  });
  step();
}

void FallRig::post(const std::function<void(LoopContext&)>& f) { loop_->post(f); }

bool FallRig::request(Mode m, std::string* why) {
  bool ok = false;
  loop_->post([&](LoopContext& c) { ok = c.supervisor.request_mode(m, c.time, why); });
  step();
  return ok;
}

const LoopSnapshot& FallRig::step() {
  if (!loop_->step(snap_)) throw std::runtime_error("the simulated robot failed: " + snap_.status);
  return snap_;
}

void FallRig::run(double seconds) {
  const int n = static_cast<int>(std::lround(seconds / kControlPeriod));
  for (int k = 0; k < n; ++k) step();
}

FallSpec fall_spec(std::uint64_t seed, int run, double lo_n, double hi_n) {
  std::mt19937_64 g = rng_for(seed, run, 1);
  FallSpec s;
  s.walking = run % 2 == 1;
  s.direction_deg = 90.0 * ((run / 2) % 4) + uniform(g, -20.0, 20.0);
  s.force_n = uniform(g, lo_n, hi_n);
  return s;
}

FallResult run_fall(FallRig& rig, const FallSpec& spec, std::uint64_t seed, double window_s) {
  FallResult r;
  r.spec = spec;
  rig.reset(seed, Mode::kStand);
  rig.run(1.0);
  if (spec.walking) {
    rig.request(Mode::kGait);
    rig.run(2.0);
  }
  const double a = spec.direction_deg * kDeg;
  rig.backend().apply_force("torso", spec.force_n * Eigen::Vector3d(std::cos(a), std::sin(a), 0),
                            spec.push_s);
  const double t0 = rig.snap().raw.time;
  JointVector peak_load = JointVector::Zero(), peak_speed = JointVector::Zero();
  bool impact = false;
  const int n = static_cast<int>(std::lround(window_s / kControlPeriod));
  for (int k = 0; k < n; ++k) {
    const LoopSnapshot& s = rig.step();
    const double t = s.raw.time - t0;
    impact = impact || s.truth.tilt_deg > 30.0;
    for (int i = 0; i < kNumJoints; ++i) {
      const auto u = static_cast<std::size_t>(i);
      const double load = std::fabs(ax12::load_fraction_from_raw(s.raw.servos[u].present_load));
      r.window_peak_load = std::max(r.window_peak_load, load);
      if (!impact) continue;
      peak_load[i] = std::max(peak_load[i], load);
      peak_speed[i] = std::max(peak_speed[i], std::fabs(s.truth.qdot[i]));
    }
    if (s.truth.fallen) r.fell = true;
    if (s.mode == Mode::kProtect && r.engaged_s < 0.0) r.engaged_s = t;
    if (s.estimate.fallen && r.detected_s < 0.0) r.detected_s = t;
  }
  r.protected_ = r.engaged_s >= 0.0;
  r.peak_load = peak_load.maxCoeff();
  r.mean_peak_load = peak_load.mean();
  r.peak_speed = peak_speed.maxCoeff();
  r.mean_peak_speed = peak_speed.mean();
  r.protections = rig.snap().protections;
  return r;
}

GetupSpec getup_spec(std::uint64_t seed, int run, bool front) {
  std::mt19937_64 g = rng_for(seed, run, front ? 2 : 3);
  GetupSpec s;
  s.front = front;
  s.force_n = uniform(g, 12.0, 22.0);
  s.lateral_n = uniform(g, -4.0, 4.0);
  s.settle_s = uniform(g, 1.5, 3.0);
  return s;
}

GetupResult run_getup(FallRig& rig, const GetupSpec& spec, std::uint64_t seed, double upright_deg) {
  GetupResult r;
  r.spec = spec;
  rig.reset(seed, Mode::kStand);
  rig.run(1.0);
  const double fx = spec.front ? spec.force_n : -spec.force_n;
  rig.backend().apply_force("torso", Eigen::Vector3d(fx, spec.lateral_n, 0), 0.1);
  rig.run(spec.settle_s);
  r.fell = rig.snap().truth.fallen;
  r.lying = lying_name(classify_lying(rig.snap().estimate.fused.gravity));
  std::string why;
  r.accepted = rig.request(Mode::kGetup, &why);
  if (!r.accepted) {
    r.status = why;
    return r;
  }
  const double t0 = rig.snap().raw.time;
  // until the verdict (or 20 s), then 1 s more in p0 in which both feet must stay down
  while (rig.snap().raw.time - t0 < 20.0 && rig.snap().status.find("done") == std::string::npos &&
         rig.snap().status.find("failed") == std::string::npos) {
    rig.step();
    const GroundTruth& truth = rig.snap().truth;
    r.min_tilt_deg = std::min(r.min_tilt_deg, truth.tilt_deg);
    if (truth.tilt_deg < 30.0) r.max_upright_z = std::max(r.max_upright_z, truth.base_pos.z());
    if (truth.foot_force[0] > 0.5 && truth.foot_force[1] > 0.5)
      r.min_com_offset_m = std::min(r.min_com_offset_m, com_offset(rig.backend()));
  }
  r.duration_s = rig.snap().raw.time - t0;
  bool feet = true;
  for (int k = 0; k < 100; ++k) {
    const LoopSnapshot& s = rig.step();
    feet = feet && s.truth.foot_force[0] > 0.5 && s.truth.foot_force[1] > 0.5 &&
           s.truth.tilt_deg < upright_deg;
  }
  r.status = rig.snap().status;
  r.final_tilt_deg = rig.snap().truth.tilt_deg;
  r.success = feet && r.final_tilt_deg < upright_deg;
  return r;
}

}  // namespace bipedlab
