#include "jobs/open_robot.h"

#include <random>
#include <stdexcept>

#include "core/cli.h"
#include "jobs/policy_jobs.h"
#include "net/auth.h"

namespace bipedlab {

std::string private_key() {
  std::random_device rd;
  std::string k(32, '\0');
  for (char& c : k) c = static_cast<char>(rd() & 0xff);
  return k;
}

RobotHandle start_robot(const RobotSpec& spec) {
  RobotHandle h;
  h.client.key = spec.key.empty() ? net::load_or_create_key(net::default_key_path()) : spec.key;
  h.client.name = spec.client_name;
  if (!spec.connect.empty()) {
    if (!net::parse_host_port(spec.connect, h.client.host, h.client.port))
      throw UsageError("--connect: expected HOST:PORT, got '" + spec.connect + "'");
    h.client.tls = spec.tls;
    h.source = spec.connect;
    return h;
  }
  h.embedded =
      std::make_unique<EmbeddedRobot>(h.client.key, spec.lockstep, spec.seed, 0, spec.estimator,
                                      spec.sim_overlay, spec.estimator_json);
  h.client.port = h.embedded->port();
  h.source = std::string("embedded sim (") + (spec.lockstep ? "lockstep" : "real time") +
             ", seed " + std::to_string(spec.seed) + ")";
  return h;
}

void open_link(RobotHandle& h, const RobotSpec& spec) {
  try {
    h.link = connect_link(h.client, spec.ground_truth);
  } catch (const std::exception& e) {
    throw std::runtime_error(std::string("cannot connect to the robot at ") + h.client.host + ":" +
                             std::to_string(h.client.port) + ": " + e.what());
  }
  if (spec.calibrate) calibrate_embedded(h, spec.seed);
}

void calibrate_embedded(RobotHandle& h, std::uint64_t seed) {
  if (!h.embedded) return;
  std::string why;
  if (!calibrate_imu(*h.link, seed, &h.calibrated, &why))
    throw std::runtime_error("the embedded robot's IMU calibration failed: " + why);
}

RobotHandle open_robot(const RobotSpec& spec) {
  RobotHandle h = start_robot(spec);
  open_link(h, spec);
  return h;
}

const char* const kNoTwinOfAResident =
    "learn.tests_beside: the tests walk a simulated twin of the robot, and a resident "
    "(--connect) has none: leave the key false on a real robot";

std::shared_ptr<ControlLink> open_twin(RobotSpec spec) {
  if (!spec.connect.empty()) throw UsageError(kNoTwinOfAResident);
  spec.key = private_key();
  spec.client_name = "bipedlab-twin";
  spec.lockstep = true;  // the tests' walks are the twin's only clock
  spec.calibrate = true;
  auto h = std::make_shared<RobotHandle>(open_robot(spec));
  return std::shared_ptr<ControlLink>(h, h->link.get());  // the link owns its robot
}

}  // namespace bipedlab
