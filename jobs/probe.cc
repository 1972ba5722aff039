#include "jobs/probe.h"

#include <algorithm>
#include <chrono>
#include <cmath>
#include <mutex>
#include <thread>
#include <vector>

namespace bipedlab {

namespace {
double percentile(std::vector<double> v, double p) {
  if (v.empty()) return 0.0;
  std::sort(v.begin(), v.end());
  const double pos = p * static_cast<double>(v.size() - 1);
  const auto i = static_cast<std::size_t>(pos);
  const double f = pos - static_cast<double>(i);
  return i + 1 < v.size() ? v[i] * (1 - f) + v[i + 1] * f : v[i];
}

double wall_us() {
  return static_cast<double>(std::chrono::duration_cast<std::chrono::microseconds>(
                                 std::chrono::system_clock::now().time_since_epoch())
                                 .count());
}
}  // namespace

ProbeResult probe(const net::ClientOptions& opts, double seconds) {
  ProbeResult r;
  std::mutex mu;
  std::vector<double> arrival_ms, latency_ms, sent_ms;
  std::uint64_t frames = 0, gaps = 0, last_cycle = 0, server_dropped = 0;
  net::Client c(opts);
  c.on_state([&](const wire::StateFrame& s, net::Clock::time_point t) {
    const double lat = (wall_us() - static_cast<double>(s.server_time_us())) / 1000.0;
    std::lock_guard<std::mutex> lk(mu);
    arrival_ms.push_back(std::chrono::duration<double, std::milli>(t.time_since_epoch()).count());
    latency_ms.push_back(lat);
    sent_ms.push_back(static_cast<double>(s.server_time_us()) / 1000.0);
    if (frames > 0 && s.cycle() > last_cycle + 1) gaps += s.cycle() - last_cycle - 1;
    last_cycle = s.cycle();
    server_dropped = s.counters().frames_dropped();
    ++frames;
  });
  if (!c.connect(5.0)) {
    r.error = c.error();
    return r;
  }
  std::this_thread::sleep_for(std::chrono::duration<double>(seconds));
  c.close();
  std::lock_guard<std::mutex> lk(mu);
  // |period - 10 ms| of the arrival times, and of the server's send times (its own timing)
  auto jitter_of = [](const std::vector<double>& t) {
    std::vector<double> j;
    for (std::size_t i = 1; i < t.size(); ++i) j.push_back(std::fabs(t[i] - t[i - 1] - 10.0));
    return j;
  };
  const std::vector<double> jitter = jitter_of(arrival_ms), send_jitter = jitter_of(sent_ms);
  auto max_of = [](const std::vector<double>& v) {
    return v.empty() ? 0.0 : *std::max_element(v.begin(), v.end());
  };
  const double span_s =
      arrival_ms.size() > 1 ? (arrival_ms.back() - arrival_ms.front()) / 1000.0 : 0.0;
  r.report = {{"command", "probe"},
              {"host", opts.host},
              {"port", opts.port},
              {"seconds", seconds},
              {"frames", frames},
              {"rate_hz", span_s > 0 ? static_cast<double>(frames - 1) / span_s : 0.0},
              {"jitter_p50_ms", percentile(jitter, 0.5)},
              {"jitter_p99_ms", percentile(jitter, 0.99)},
              {"jitter_max_ms", max_of(jitter)},
              {"send_jitter_p50_ms", percentile(send_jitter, 0.5)},
              {"send_jitter_p99_ms", percentile(send_jitter, 0.99)},
              {"send_jitter_max_ms", max_of(send_jitter)},
              {"dropped", gaps},
              {"server_dropped", server_dropped},
              {"latency_p50_ms", percentile(latency_ms, 0.5)},
              {"latency_p99_ms", percentile(latency_ms, 0.99)}};
  r.ok = frames > 0;
  if (!r.ok) r.error = "no state frames received";
  return r;
}

}  // namespace bipedlab
