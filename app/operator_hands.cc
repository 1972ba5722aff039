#include "app/operator_hands.h"

#include <atomic>
#include <csignal>
#include <iostream>

namespace bipedlab {

namespace {
std::atomic<int> g_requests{0};
extern "C" void on_operator_signal(int) { g_requests.fetch_add(1); }
}  // namespace

OperatorHands::OperatorHands(sim::HardwareLikeBackend* robot, std::uint64_t seed, bool quiet)
    : robot_(robot), seed_(seed), quiet_(quiet) {
  std::signal(SIGUSR1, robot_ ? on_operator_signal : SIG_IGN);
}

void OperatorHands::poll(ResidentLoop& loop) {
  if (!robot_ || g_requests.exchange(0) == 0) return;  // signals between polls are one action
  ++actions_;
  const std::uint64_t seed = seed_ + 1000003ULL * std::uint64_t(actions_);
  sim::post_stand_up_by_hand(loop, *robot_, seed);
  if (!quiet_)
    std::cerr << "resident: operator: the robot stood up in p0 (action " << actions_ << ")"
              << std::endl;
}

}  // namespace bipedlab
