// operator_hands: the person's hands beside a hardware-like simulated robot
// (bipedlab-resident --backend sim --as-hardware). A controller cannot stand that robot up —
// it refuses simulator controls as the real robot does — so the operator does, through a
// channel of this machine that no protocol message reaches: SIGUSR1 to the resident (only its
// user or root may send it). Each signal stands the robot up in p0 at the start, holding
// still (stop mode), as a person who sets it on its feet (docs/operator.md).
#pragma once

#include <cstdint>

#include "core/resident_loop.h"
#include "sim/hardware_like_backend.h"

namespace bipedlab {

class OperatorHands {
 public:
  // installs the SIGUSR1 handler; `robot` null: no hardware-like robot (signals are ignored)
  OperatorHands(sim::HardwareLikeBackend* robot, std::uint64_t seed, bool quiet);
  // on the resident's main thread: a signal since the last poll stands the robot up, applied by
  // the loop before its next step
  void poll(ResidentLoop& loop);
  // the operator's actions so far
  int actions() const { return actions_; }

 private:
  sim::HardwareLikeBackend* robot_;
  std::uint64_t seed_;
  bool quiet_;
  int actions_ = 0;
};

}  // namespace bipedlab
