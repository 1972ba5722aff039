// feed: where the state stream crosses from the client's I/O thread to the GUI thread.
// The client's callback pushes every StateFrame here (push); the GUI's 20 ms timer takes
// what arrived since its last tick (drain). One mutex, mu_, guards it: this is the only place
// in the desktop app where data crosses threads (everything else lives on the GUI thread).
#pragma once

#include <chrono>
#include <cstdint>
#include <deque>
#include <mutex>
#include <vector>

#include "net/bipedlab.pb.h"

namespace bipedlab::ui {

using SteadyTime = std::chrono::steady_clock::time_point;

// figures of the link, as of the last drain
struct LinkStats {
  std::uint64_t frames = 0;          // received since the last reset
  std::uint64_t gaps = 0;            // frames missing in the cycle numbers
  std::uint64_t server_dropped = 0;  // the server's count of frames it dropped for us
  std::uint64_t overflowed = 0;      // frames the GUI never took (it stalled)
  double rate_hz = 0.0;              // frames received in the last second
  double latency_ms = 0.0;           // server send → receive, median of the last second
  bool any = false;                  // a frame arrived since the last reset
  SteadyTime last{};                 // arrival of the newest frame
};

class StateFeed {
 public:
  // keeps at most `capacity` undrained frames (the oldest are dropped beyond)
  explicit StateFeed(std::size_t capacity = 3000) : cap_(capacity) {}

  // client thread: one frame as it arrives
  void push(const wire::StateFrame& f, SteadyTime received);
  // GUI thread: append the frames since the last drain (oldest first) to `out`, copy the
  // link figures; returns how many frames were appended
  std::size_t drain(std::vector<wire::StateFrame>& out, LinkStats& stats);
  // a new connection: forget frames and figures
  void reset();

 private:
  std::mutex mu_;  // guards everything below
  std::size_t cap_;
  std::deque<wire::StateFrame> q_;
  std::deque<std::pair<SteadyTime, double>> recent_;  // arrival and latency, last second
  LinkStats st_;
  std::uint64_t last_cycle_ = 0;
};

}  // namespace bipedlab::ui
