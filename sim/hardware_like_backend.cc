#include "sim/hardware_like_backend.h"

namespace bipedlab::sim {

void post_stand_up_by_hand(ResidentLoop& loop, HardwareLikeBackend& robot, std::uint64_t seed) {
  SimControls& hands = robot.hands();
  loop.post([&hands, seed](LoopContext& c) {
    hands.reset(seed, 0.5);
    c.supervisor.request_mode(Mode::kStop, c.time);
    if (c.estimator) c.estimator->reset();
    c.reread = true;
  });
}

}  // namespace bipedlab::sim
