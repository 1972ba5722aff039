#include "ui/feed.h"

#include <algorithm>

namespace bipedlab::ui {

void StateFeed::push(const wire::StateFrame& f, SteadyTime received) {
  // latency: the server's wall clock at send against ours now (same machine or synced)
  const auto now_us = std::chrono::duration_cast<std::chrono::microseconds>(
                          std::chrono::system_clock::now().time_since_epoch())
                          .count();
  const double lat_ms =
      f.server_time_us()
          ? (static_cast<double>(now_us) - static_cast<double>(f.server_time_us())) / 1000.0
          : 0.0;
  wire::StateFrame copy(f);  // copy outside the lock
  std::lock_guard<std::mutex> lk(mu_);
  // gaps in the cycle numbers (a restart of the robot goes backwards: not a gap)
  if (st_.any && f.cycle() > last_cycle_ + 1) st_.gaps += f.cycle() - last_cycle_ - 1;
  last_cycle_ = f.cycle();
  st_.any = true;
  ++st_.frames;
  st_.last = received;
  st_.server_dropped = f.counters().frames_dropped();
  recent_.emplace_back(received, lat_ms);
  while (!recent_.empty() && received - recent_.front().first > std::chrono::seconds(1))
    recent_.pop_front();
  q_.push_back(std::move(copy));
  if (q_.size() > cap_) {
    q_.pop_front();
    ++st_.overflowed;
  }
}

std::size_t StateFeed::drain(std::vector<wire::StateFrame>& out, LinkStats& stats) {
  std::vector<double> lat;
  std::size_t n;
  {
    std::lock_guard<std::mutex> lk(mu_);
    n = q_.size();
    for (auto& f : q_) out.push_back(std::move(f));
    q_.clear();
    // rate over the last second as of now (frames that stopped count down to 0)
    const auto now = std::chrono::steady_clock::now();
    while (!recent_.empty() && now - recent_.front().first > std::chrono::seconds(1))
      recent_.pop_front();
    lat.reserve(recent_.size());
    for (const auto& r : recent_) lat.push_back(r.second);
    stats = st_;
  }
  stats.rate_hz = static_cast<double>(lat.size());
  if (!lat.empty()) {
    auto mid = lat.begin() + static_cast<std::ptrdiff_t>(lat.size() / 2);
    std::nth_element(lat.begin(), mid, lat.end());
    stats.latency_ms = *mid;
  }
  return n;
}

void StateFeed::reset() {
  std::lock_guard<std::mutex> lk(mu_);
  q_.clear();
  recent_.clear();
  st_ = LinkStats{};
  last_cycle_ = 0;
}

}  // namespace bipedlab::ui
