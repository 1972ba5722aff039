#include "jobs/embedded_robot.h"

#include <stdexcept>

namespace bipedlab {

EmbeddedRobot::EmbeddedRobot(const std::string& key, bool lockstep, std::uint64_t seed,
                             std::uint16_t port, const std::string& estimator_path,
                             const nlohmann::json& sim_overlay,
                             const nlohmann::json& estimator_json, const EmbeddedServing& serving)
    : robot_(RobotDescription::load(RobotDescription::default_path())),
      gait_(Gait::load(Gait::default_path(), robot_)) {
  auto model = sim::RobotModel::load(sim::RobotModel::default_path(), robot_);
  backend_ = std::make_unique<sim::SimBackend>(
      robot_, model, sim::SimConfig::load(sim::SimConfig::default_path(), sim_overlay), seed,
      lockstep ? sim::Clock::kLockstep : sim::Clock::kRealTime);
  backend_->set_standing_posture(gait_.postures[0]);
  if (backend_->configure() != Result::kOk) throw std::runtime_error(backend_->last_error());
  seed_ = seed;
  if (serving.as_hardware) hardware_like_ = std::make_unique<sim::HardwareLikeBackend>(*backend_);
  RobotBackend& driven = hardware_like_ ? static_cast<RobotBackend&>(*hardware_like_) : *backend_;
  loop_ = std::make_unique<ResidentLoop>(driven, robot_, gait_, SupervisorConfig{}, lockstep);
  loop_->enable_estimator(
      !estimator_json.is_null()
          ? EstimatorConfig::parse(estimator_json.dump(), "the policy's estimator config")
          : EstimatorConfig::load(estimator_path.empty() ? EstimatorConfig::default_path()
                                                         : estimator_path));
  net::ServerConfig cfg;
  cfg.address = serving.address;
  cfg.tls = serving.tls;
  cfg.insecure = serving.insecure;
  cfg.port = port;
  cfg.key = key;
  cfg.lockstep = lockstep;
  cfg.backend = driven.name();
  server_ = std::make_unique<net::Server>(cfg, *loop_, robot_);
  loop_->set_publisher([this](const LoopSnapshot& s) { server_->publish(s); });
  server_->start();
  if (loop_->start() != Result::kOk) throw std::runtime_error(backend_->last_error());
}

bool EmbeddedRobot::operator_stand_up() {
  if (!hardware_like_) return false;
  ++stand_ups_;
  sim::post_stand_up_by_hand(*loop_, *hardware_like_,
                             seed_ + 1000003ULL * std::uint64_t(stand_ups_));
  return true;
}

EmbeddedRobot::~EmbeddedRobot() {
  server_->stop();
  loop_->stop();
}

}  // namespace bipedlab
