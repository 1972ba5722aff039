// bench_net: the protocol's costs on loopback — stream jitter, command → state round trip, and
// lockstep control steps per second over TCP, over TLS 1.3 (forced on loopback) and stepping
// the same loop in-process, side by side.
#include <algorithm>
#include <chrono>
#include <iostream>
#include <thread>

#include "core/cli.h"
#include "jobs/embedded_robot.h"
#include "jobs/probe.h"
#include "net/client.h"
#include "net/lockstep_client.h"

using namespace bipedlab;
using Clk = std::chrono::steady_clock;

namespace {
double pct(std::vector<double> v, double p) {
  if (v.empty()) return 0;
  std::sort(v.begin(), v.end());
  return v[static_cast<std::size_t>(p * static_cast<double>(v.size() - 1))];
}

// lockstep control steps per second through the protocol, plain or TLS
double lockstep_rate(const std::string& key, int steps, net::TlsMode tls) {
  EmbeddedServing serving;
  serving.tls = tls;
  EmbeddedRobot robot(key, true, 1, 0, "", nlohmann::json::object(), nullptr, serving);
  net::ClientOptions o;
  o.port = robot.port();
  o.key = key;
  o.tls = tls;
  net::LockstepClient ctl(o);
  if (!ctl.connect()) throw std::runtime_error(ctl.error());
  ctl.send_mode(wire::MODE_GAIT);
  wire::StateFrame s;
  auto t0 = Clk::now();
  for (int k = 0; k < steps; ++k)
    if (!ctl.step(nullptr, 0, s)) throw std::runtime_error("step: " + ctl.error());
  return steps / std::chrono::duration<double>(Clk::now() - t0).count();
}

// the same loop stepped in-process: the baseline
double inprocess_rate(int steps) {
  RobotDescription robot = RobotDescription::load(RobotDescription::default_path());
  Gait gait = Gait::load(Gait::default_path(), robot);
  sim::SimBackend b(robot, sim::RobotModel::load(sim::RobotModel::default_path(), robot),
                    sim::SimConfig::load(sim::SimConfig::default_path()), 1, sim::Clock::kLockstep);
  b.set_standing_posture(gait.postures[0]);
  b.configure();
  ResidentLoop loop(b, robot, gait, SupervisorConfig{}, true);
  loop.start();
  loop.post([](LoopContext& c) { c.supervisor.request_mode(Mode::kGait, c.time); });
  LoopSnapshot snap;
  auto t0 = Clk::now();
  for (int k = 0; k < steps; ++k) loop.step(snap);
  const double rate = steps / std::chrono::duration<double>(Clk::now() - t0).count();
  loop.stop();
  return rate;
}
}  // namespace

int main(int argc, char** argv) {
  try {
    Args args(argc, argv, {"json"}, {"seconds", "steps", "report"});
    const double seconds = args.number("seconds", 10.0, 1.0, 3600.0);
    const auto steps = static_cast<int>(args.integer("steps", 3000, 100, 1000000));
    const std::string key(32, 'b');
    nlohmann::json report = {{"command", "bench_net"}};

    // 1. stream jitter of a real-time resident, seen by one observer
    {
      EmbeddedRobot robot(key, false);
      net::ClientOptions o;
      o.port = robot.port();
      o.key = key;
      ProbeResult p = probe(o, seconds);
      if (!p.ok) throw std::runtime_error("probe: " + p.error);
      for (const char* k : {"rate_hz", "jitter_p50_ms", "jitter_p99_ms", "jitter_max_ms", "dropped",
                            "latency_p50_ms", "latency_p99_ms"})
        report[std::string("stream_") + k] = p.report[k];
      // 2. command → state round trip: external targets until a frame reports them applied
      net::ClientOptions c = o;
      c.controller = true;
      net::Client ctl(c);
      if (!ctl.connect()) throw std::runtime_error(ctl.error());
      std::string why;
      if (!ctl.wait_reply(ctl.send_mode(wire::MODE_EXTERNAL), 2.0, &why))
        throw std::runtime_error("external mode: " + why);
      wire::StateFrame s;
      ctl.wait_state(0, s, 1.0);
      JointVector q;
      for (int i = 0; i < kNumJoints; ++i) q[i] = s.servos(i).angle_rad();
      std::vector<double> rtt;
      for (int k = 0; k < 300; ++k) {
        auto t0 = Clk::now();
        std::uint32_t seq = ctl.send_targets(q, s.time() + 1.0);
        while (ctl.wait_state(s.cycle(), s, 1.0) && s.last_command_seq() < seq) {
        }
        rtt.push_back(std::chrono::duration<double, std::milli>(Clk::now() - t0).count());
      }
      report["roundtrip_p50_ms"] = pct(rtt, 0.5);
      report["roundtrip_p99_ms"] = pct(rtt, 0.99);
    }
    // 3. lockstep steps per second: in-process, plain TCP, TLS, then in-process again (the
    // baseline on both sides of the protocol's runs, so that a drifting machine shows)
    const double local_a = inprocess_rate(steps);
    const double tcp_rate = lockstep_rate(key, steps, net::TlsMode::kOff);
    const double tls_rate = lockstep_rate(key, steps, net::TlsMode::kOn);
    const double local_rate = 0.5 * (local_a + inprocess_rate(steps));
    report["lockstep_tcp_steps_per_s"] = tcp_rate;
    report["lockstep_inprocess_steps_per_s"] = local_rate;
    report["lockstep_tls_steps_per_s"] = tls_rate;
    report["protocol_cost_fraction"] = 1.0 - tcp_rate / local_rate;
    report["protocol_cost_fraction_tls"] = 1.0 - tls_rate / local_rate;
    report["tls_over_plain"] = tls_rate / tcp_rate;
    std::cerr << "stream: " << report["stream_rate_hz"].get<double>() << " Hz, jitter p50 "
              << report["stream_jitter_p50_ms"].get<double>() << " ms, p99 "
              << report["stream_jitter_p99_ms"].get<double>() << " ms, max "
              << report["stream_jitter_max_ms"].get<double>() << " ms, dropped "
              << report["stream_dropped"] << "\n"
              << "command -> state round trip: p50 " << report["roundtrip_p50_ms"].get<double>()
              << " ms, p99 " << report["roundtrip_p99_ms"].get<double>()
              << " ms (includes the wait for the next 10 ms control step)\n"
              << "lockstep: " << local_rate << " steps/s in-process, " << tcp_rate << " over TCP, "
              << tls_rate << " over TLS 1.3\n"
              << "  ratio to in-process: TCP " << tcp_rate / local_rate << ", TLS "
              << tls_rate / local_rate << "; TLS / TCP " << tls_rate / tcp_rate << "\n"
              << "  the protocol costs " << 100.0 * (1.0 - tcp_rate / local_rate) << " % over TCP, "
              << 100.0 * (1.0 - tls_rate / local_rate) << " % over TLS (target <= 25 %)\n";
    emit_report(report, args);
    return 0;
  } catch (const UsageError& e) {
    std::cerr << "bench_net: " << e.what() << std::endl;
    return kExitBadInput;
  } catch (const std::exception& e) {
    std::cerr << "bench_net: " << e.what() << std::endl;
    return 1;
  }
}
