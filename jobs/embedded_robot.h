// embedded_robot: a resident with the simulated backend, in-process, on a free loopback port —
// the robot the app connects to when no address is given.
#pragma once

#include <memory>
#include <nlohmann/json.hpp>
#include <string>

#include "core/gait.h"
#include "core/resident_loop.h"
#include "net/server.h"
#include "sim/hardware_like_backend.h"
#include "sim/sim_backend.h"

namespace bipedlab {

// how an embedded robot serves: loopback and plain unless told otherwise (the tests of TLS
// and of a non-loopback address)
struct EmbeddedServing {
  std::string address = "127.0.0.1";
  net::TlsMode tls = net::TlsMode::kAuto;
  bool insecure = false;
  // as the real robot at every interface: no simulator controls, no ground truth
  // (bipedlab-resident --as-hardware); only operator_stand_up() puts the fallen robot back
  bool as_hardware = false;
};

class EmbeddedRobot {
 public:
  // starts at once; throws ConfigError / std::runtime_error on bad files or a failed start;
  // estimator_path: the resident's estimator config (empty: resources/robot/estimator.json);
  // sim_overlay: a merge patch on resources/robot/sim.json (sim::SimConfig::load), e.g. a
  // condition of the evaluation suite; estimator_json: the estimator config itself (a policy's
  // own), instead of estimator_path (null: the file)
  EmbeddedRobot(const std::string& key, bool lockstep, std::uint64_t seed = 1,
                std::uint16_t port = 0, const std::string& estimator_path = "",
                const nlohmann::json& sim_overlay = nlohmann::json::object(),
                const nlohmann::json& estimator_json = nullptr,
                const EmbeddedServing& serving = {});
  ~EmbeddedRobot();
  std::uint16_t port() const { return server_->port(); }
  sim::SimBackend& backend() { return *backend_; }
  ResidentLoop& loop() { return *loop_; }
  net::Server& server() { return *server_; }
  const RobotDescription& robot() const { return robot_; }
  const Gait& gait() const { return gait_; }
  // as_hardware: the operator's hands stand the robot up in p0, before the loop's next step
  // (sim::post_stand_up_by_hand); false without as_hardware
  bool operator_stand_up();

 private:
  RobotDescription robot_;
  Gait gait_;
  std::unique_ptr<sim::SimBackend> backend_;
  std::unique_ptr<sim::HardwareLikeBackend> hardware_like_;  // as_hardware only
  std::uint64_t seed_ = 1;
  int stand_ups_ = 0;
  std::unique_ptr<ResidentLoop> loop_;
  std::unique_ptr<net::Server> server_;
};

}  // namespace bipedlab
