// bench_bus: the Dynamixel cycle per bus — computed from byte counts (docs/hardware.md) and
// measured against the servo-bus emulator (wire time emulated at 1 Mbps) — for the thesis robot's
// two buses of 9 servos, run by the DynamixelBackend at 100 Hz.
//   bench_bus [--seconds S] [--turnaround-us N] [--return-delay R] [--json]
#include <sys/stat.h>
#include <unistd.h>

#include <chrono>
#include <cstdio>
#include <cstdlib>
#include <fstream>
#include <iostream>
#include <memory>
#include <nlohmann/json.hpp>
#include <string>

#include "core/robot.h"
#include "hw/dynamixel_backend.h"
#include "hw/emulator/bus_emulator.h"

using namespace bipedlab;
using namespace bipedlab::hw;

int main(int argc, char** argv) {
  double seconds = 5, turnaround_us = 0;
  int return_delay = 2;
  bool json = false;
  for (int i = 1; i < argc; ++i) {
    const std::string a = argv[i];
    if (a == "--seconds" && i + 1 < argc)
      seconds = std::atof(argv[++i]);
    else if (a == "--turnaround-us" && i + 1 < argc)
      turnaround_us = std::atof(argv[++i]);
    else if (a == "--return-delay" && i + 1 < argc)
      return_delay = std::atoi(argv[++i]);
    else if (a == "--json")
      json = true;
    else {
      std::cerr << "bench_bus: unknown argument '" << a << "'" << std::endl;
      return 2;
    }
  }
  try {
    RobotDescription robot = RobotDescription::load(RobotDescription::default_path());
    EmulatorOptions o;
    o.turnaround_us = turnaround_us;
    o.ids = {1, 3, 5, 7, 9, 11, 13, 15, 17};
    BusEmulator e1(o);
    o.ids = {2, 4, 6, 8, 10, 12, 14, 16, 18};
    BusEmulator e2(o);
    std::string err;
    if (!e1.start(&err) || !e2.start(&err)) throw std::runtime_error(err);
    HardwareConfig cfg;
    cfg.source = "bench_bus";
    for (int b = 1; b <= 2; ++b) {
      BusConfig bc;
      bc.bus = b;
      bc.port.device = b == 1 ? e1.path() : e2.path();
      bc.port.latency_margin_ms = 10.0;
      cfg.buses.push_back(bc);
    }
    cfg.servo.return_delay = return_delay;
    DynamixelBackend be(robot, cfg);
    if (be.configure() != Result::kOk || be.activate() != Result::kOk)
      throw std::runtime_error(be.last_error());
    RawState st;
    const ServoCommand cmd = ServoCommand::hold(robot, JointVector::Zero());
    const auto n = static_cast<long>(seconds / kControlPeriod);
    for (long i = 0; i < n; ++i) {
      if (be.read(st) != Result::kOk) throw std::runtime_error(be.last_error());
      be.write(cmd);
    }
    be.deactivate();
    nlohmann::json out = {{"seconds", seconds},
                          {"turnaround_us", turnaround_us},
                          {"return_delay", return_delay},
                          {"overruns", be.overruns()},
                          {"buses", nlohmann::json::array()}};
    for (const auto& r : be.bus_reports()) {
      out["buses"].push_back({{"bus", r.bus},
                              {"computed_ms", r.budget_ms},
                              {"measured_mean_ms", r.stats.cycle_ms_mean},
                              {"measured_max_ms", r.stats.cycle_ms_max},
                              {"cycles", r.stats.cycles},
                              {"timeouts", r.stats.timeouts},
                              {"checksum_errors", r.stats.checksum_errors}});
      std::printf(
          "bus %d: 9 servos, computed %.2f ms (byte counts at 1 Mbps + return delay %d), "
          "measured mean %.2f ms, max %.2f ms over %llu cycles (timeouts %llu) of the 10 ms "
          "cycle\n",
          r.bus, r.budget_ms, return_delay, r.stats.cycle_ms_mean, r.stats.cycle_ms_max,
          static_cast<unsigned long long>(r.stats.cycles),
          static_cast<unsigned long long>(r.stats.timeouts));
    }
    if (json) std::cout << out.dump() << std::endl;
  } catch (const std::exception& e) {
    std::cerr << "bench_bus: " << e.what() << std::endl;
    return 1;
  }
  return 0;
}
