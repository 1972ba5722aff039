// hardware_like_backend: the simulated robot as a client sees the real one
// (bipedlab-resident --backend sim --as-hardware). It refuses simulator controls and has no
// ground truth, exactly as the Dynamixel backend: sim_controls() is null, so the server
// refuses SimControl and ground-truth subscriptions and does not announce them. The fallen
// robot can only be put back by the operator's hands (hands()), which the resident reaches
// from its own process (a local signal, docs/operator.md), never through the protocol.
#pragma once

#include <cstdint>
#include <string>

#include "core/resident_loop.h"
#include "sim/sim_backend.h"

namespace bipedlab::sim {

class HardwareLikeBackend final : public RobotBackend {
 public:
  // the simulator must outlive this backend
  explicit HardwareLikeBackend(SimBackend& sim) : sim_(sim) {}
  Result configure() override { return sim_.configure(); }
  Result activate() override { return sim_.activate(); }
  Result deactivate() override { return sim_.deactivate(); }
  Result read(RawState& state) override { return sim_.read(state); }
  Result write(const ServoCommand& cmd) override { return sim_.write(cmd); }
  std::string last_error() const override { return sim_.last_error(); }
  std::string name() const override { return "sim-as-hardware"; }
  bool recover(int joint, std::string* why) override { return sim_.recover(joint, why); }
  // no sim_controls(): nullptr, as on the real robot
  // the operator's hands: stand the robot up (a reset of the simulator), for the resident only
  SimControls& hands() { return sim_; }

 private:
  SimBackend& sim_;
};

// the operator's hands, as a command the loop runs before its next step: the robot stood up in
// p0 at the start (a reset with `seed`: a new small variation of posture and sensor noise),
// holding still (stop mode); the estimate starts again from standing (a person's turning of the
// robot is no teleport: the gyro would have seen it)
void post_stand_up_by_hand(ResidentLoop& loop, HardwareLikeBackend& robot, std::uint64_t seed);

}  // namespace bipedlab::sim
