#include "app/fall_commands.h"

#include <cstdio>
#include <iostream>
#include <vector>

#include "app/command_output.h"
#include "app/fall_trials.h"
#include "core/config.h"

namespace bipedlab {

namespace {

void no_extra_arguments(const Args& args, const std::string& cmd) {
  if (args.positional().size() > 1)
    throw UsageError(cmd + ": unexpected argument '" + args.positional()[1] + "'");
}

// --motions DIR: getup_front.json and getup_back.json from DIR (default resources/motions/)
SupervisorConfig supervisor_config(const Args& args, bool protection) {
  SupervisorConfig cfg;
  cfg.protection.enabled = protection;
  if (args.has("motions")) {
    const RobotDescription robot = RobotDescription::load(RobotDescription::default_path());
    const std::string dir = args.str("motions", "");
    cfg.getup_front = Motion::load(dir + "/getup_front.json", robot);
    cfg.getup_back = Motion::load(dir + "/getup_back.json", robot);
  }
  return cfg;
}

nlohmann::json fall_json(const FallResult& r) {
  return {{"walking", r.spec.walking},
          {"direction_deg", r.spec.direction_deg},
          {"force_n", r.spec.force_n},
          {"push_s", r.spec.push_s},
          {"fell", r.fell},
          {"protected", r.protected_},
          {"engaged_s", r.engaged_s},
          {"detected_s", r.detected_s},
          {"peak_load", r.peak_load},
          {"mean_peak_load", r.mean_peak_load},
          {"window_peak_load", r.window_peak_load},
          {"peak_speed_rad_s", r.peak_speed},
          {"mean_peak_speed_rad_s", r.mean_peak_speed}};
}

// the means over the falls of one setting
nlohmann::json fall_summary(const std::vector<FallResult>& rs) {
  double load = 0, mload = 0, speed = 0, mspeed = 0, lead = 0;
  int falls = 0, prot = 0, leads = 0;
  for (const FallResult& r : rs) {
    if (!r.fell) continue;
    ++falls;
    load += r.peak_load;
    mload += r.mean_peak_load;
    speed += r.peak_speed;
    mspeed += r.mean_peak_speed;
    if (r.protected_) ++prot;
    if (r.protected_ && r.detected_s >= 0.0) {
      lead += r.detected_s - r.engaged_s;
      ++leads;
    }
  }
  const double n = falls > 0 ? falls : 1;
  return {{"runs", rs.size()},
          {"falls", falls},
          {"protected", prot},
          {"peak_load", load / n},
          {"mean_peak_load", mload / n},
          {"peak_speed_rad_s", speed / n},
          {"mean_peak_speed_rad_s", mspeed / n},
          {"protection_lead_s", leads > 0 ? lead / leads : 0.0}};
}

void print_fall_row(const char* setting, int k, const FallResult& r) {
  std::printf("%-4s %3d %-5s %6.0f %5.1f  %-4s %-4s %6.2f %6.3f %6.3f %6.2f %6.2f\n", setting, k,
              r.spec.walking ? "walk" : "stand", r.spec.direction_deg, r.spec.force_n,
              r.fell ? "yes" : "no", r.protected_ ? "yes" : "no", r.engaged_s, r.peak_load,
              r.mean_peak_load, r.peak_speed, r.mean_peak_speed);
}

}  // namespace

int cmd_falls(const Args& args) {
  no_extra_arguments(args, "falls");
  const int runs = static_cast<int>(args.integer("runs", 10, 1, 1000));
  const auto seed = static_cast<std::uint64_t>(args.integer("seed", 1, 0, 1LL << 62));
  const std::string which = args.choice("protection", "both", {"on", "off", "both"});
  nlohmann::json report = {{"command", "falls"}, {"runs", runs}, {"seed", seed}};
  std::printf("%-4s %3s %-5s %6s %5s  %-4s %-4s %6s %6s %6s %6s %6s\n", "prot", "run", "start",
              "dir", "N", "fell", "prot", "eng_s", "load", "mload", "qd_max", "qd_mean");
  for (const bool on : {true, false}) {
    if ((on && which == "off") || (!on && which == "on")) continue;
    FallRig rig(seed, supervisor_config(args, on));
    std::vector<FallResult> rs;
    nlohmann::json list = nlohmann::json::array();
    for (int k = 0; k < runs; ++k) {
      rs.push_back(run_fall(rig, fall_spec(seed, k), seed * 1000 + static_cast<std::uint64_t>(k)));
      print_fall_row(on ? "on" : "off", k, rs.back());
      list.push_back(fall_json(rs.back()));
    }
    const nlohmann::json sum = fall_summary(rs);
    report[on ? "protection_on" : "protection_off"] = {{"summary", sum}, {"runs", list}};
    say(args, std::string("falls: protection ") + (on ? "on" : "off") + ": " +
                  std::to_string(sum["falls"].get<int>()) + " falls, peak load " +
                  fmt(sum["peak_load"].get<double>()) + " (mean over joints " +
                  fmt(sum["mean_peak_load"].get<double>()) + "), peak joint speed " +
                  fmt(sum["peak_speed_rad_s"].get<double>(), 2) + " rad/s");
  }
  std::fflush(stdout);
  emit_report(report, args);
  return 0;
}

int cmd_getup(const Args& args) {
  no_extra_arguments(args, "getup");
  const int runs = static_cast<int>(args.integer("runs", 10, 1, 1000));
  const auto seed = static_cast<std::uint64_t>(args.integer("seed", 1, 0, 1LL << 62));
  const std::string side = args.choice("side", "both", {"front", "back", "both"});
  FallRig rig(seed, supervisor_config(args, true));
  nlohmann::json report = {{"command", "getup"}, {"runs", runs}, {"seed", seed}};
  std::printf("%-5s %3s %5s %5s  %-4s %-10s %-5s %6s %6s  %s\n", "side", "run", "N", "lat", "fell",
              "lying", "ok", "tilt", "time_s", "status");
  for (const bool front : {true, false}) {
    if ((front && side == "back") || (!front && side == "front")) continue;
    int ok = 0, counted = 0;
    nlohmann::json list = nlohmann::json::array();
    for (int k = 0; k < runs; ++k) {
      const GetupSpec spec = getup_spec(seed, k, front);
      const GetupResult r =
          run_getup(rig, spec, seed * 1000 + static_cast<std::uint64_t>(k) + (front ? 0 : 500));
      if (r.fell) ++counted;
      if (r.fell && r.success) ++ok;
      std::printf("%-5s %3d %5.1f %5.1f  %-4s %-10s %-5s %6.1f %6.1f  %s\n",
                  front ? "front" : "back", k, spec.force_n, spec.lateral_n, r.fell ? "yes" : "no",
                  r.lying.c_str(), r.success ? "yes" : "no", r.final_tilt_deg, r.duration_s,
                  r.status.c_str());
      list.push_back({{"force_n", spec.force_n},
                      {"lateral_n", spec.lateral_n},
                      {"settle_s", spec.settle_s},
                      {"fell", r.fell},
                      {"lying", r.lying},
                      {"accepted", r.accepted},
                      {"success", r.success},
                      {"final_tilt_deg", r.final_tilt_deg},
                      {"min_tilt_deg", r.min_tilt_deg},
                      {"max_upright_z_m", r.max_upright_z},
                      {"min_com_offset_m", r.min_com_offset_m},
                      {"duration_s", r.duration_s},
                      {"status", r.status}});
    }
    report[front ? "front" : "back"] = {{"tries", counted}, {"successes", ok}, {"runs", list}};
    say(args, std::string("getup: ") + (front ? "front" : "back") + ": " + std::to_string(ok) +
                  " of " + std::to_string(counted) + " falls stood up");
  }
  std::fflush(stdout);
  emit_report(report, args);
  return 0;
}

}  // namespace bipedlab
