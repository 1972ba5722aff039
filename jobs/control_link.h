// control_link: a controller's view of a robot through the client library, one control step
// at a time — in lockstep with a simulated resident (the sim advances by the protocol's
// lockstep step, reproducible) or in real time with any resident (targets sent as the state
// stream arrives). The learning jobs (record, walk, learn) are written against it, so the same
// code drives the embedded simulator, a remote simulator and the real robot.
#pragma once

#include <memory>
#include <string>

#include "core/observation.h"
#include "core/robot.h"
#include "core/sim_controls.h"
#include "net/bipedlab.pb.h"
#include "net/client.h"

namespace bipedlab {

class ControlLink {
 public:
  virtual ~ControlLink() = default;
  // a mode change, applied before the next step; false with the reason
  virtual bool send_mode(wire::ModeKind m, std::string* why) = 0;
  // sim only: a simulator control (reset, push, hold, fault, bias), applied before the next
  // step; false with the reason (a real robot refuses)
  virtual bool sim_control(const wire::SimControl& c, std::string* why) = 0;
  // sim only: reset the robot standing on the floor (with other physics until the next reset:
  // domain randomisation; null: the sim config's)
  bool reset(std::uint64_t seed, std::string* why, const PhysicsVariation* physics = nullptr);
  // sim only: hold a body in place for a while (tests of time-independence)
  bool hold(const std::string& body, double duration_s, std::string* why);
  // sim only: push a body with a world-frame force (N) for a while (the evaluation's pushes)
  bool push(const std::string& body, const Eigen::Vector3d& force, double duration_s,
            std::string* why);
  // one control step: external targets (if given) for this step, then the frame after it
  virtual bool step(const JointVector* targets, wire::StateFrame& out, std::string* why) = 0;
  virtual bool lockstep() const = 0;
  // the frames carry the simulator's ground truth (evaluation only)
  virtual bool has_truth() const = 0;
  // the robot takes simulator controls (a simulated resident); false on a real robot and on a
  // hardware-like simulator (bipedlab-resident --as-hardware), where a person stands it up
  virtual bool sim_resets() const { return lockstep(); }
  // before an episode (a walk, a test, a learning episode) from standing: in lockstep a sim
  // reset with `seed` (and `physics`); in real time nothing (the caller stands the robot).
  // OperatedLink asks the operator instead (jobs/operated_link.h). False with the reason
  virtual bool start_episode(std::uint64_t seed, const PhysicsVariation* physics,
                             std::string* why) {
    return !lockstep() || reset(seed, why, physics);
  }
};

// connect to a resident: lockstep if it runs in lockstep, else real time. `truth`: subscribe to
// the ground truth where the resident has one. Throws std::runtime_error when it cannot connect.
std::unique_ptr<ControlLink> connect_link(const net::ClientOptions& opts, bool truth);

// a real-time link on a client that is connected and holds the controller lease (the app's own
// session: its STOP and the link's targets go through one client). The ground truth only if the
// client subscribed to it. Throws std::runtime_error when the client is not the controller.
std::unique_ptr<ControlLink> realtime_link(std::shared_ptr<net::Client> client, bool truth);

// the controller's observation from a StateFrame (raw sensors and the estimator only)
Observation observation_from(const wire::StateFrame& f, const RobotDescription& robot);

}  // namespace bipedlab
