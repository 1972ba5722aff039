#include "app/identify_commands.h"

#include <chrono>
#include <cmath>
#include <fstream>
#include <iostream>
#include <thread>

#include "app/command_output.h"
#include "app/policy_commands.h"
#include "core/config.h"
#include "jobs/identify.h"
#include "jobs/identify_output.h"
#include "jobs/identify_recording.h"
#include "jobs/identify_routine.h"
#include "jobs/open_robot.h"
#include "rec/session_recorder.h"
#include "sim/mj_model.h"

namespace bipedlab {

namespace {

double seconds_since(std::chrono::steady_clock::time_point t0) {
  return std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
}

Routine routine_arg(const Args& args, const RobotDescription& robot) {
  return Routine::load(args.str("routine", Routine::default_path()), robot);
}

void check_output(const std::string& opt, const std::string& path) {
  if (path.empty()) throw UsageError("--" + opt + ": expected a file name");
  std::ofstream f(path, std::ios::binary | std::ios::app);
  if (!f) throw UsageError("--" + opt + ": cannot create " + path);
}

}  // namespace

int cmd_identify_routine(const Args& args) {
  const std::string out = args.str("out", "");
  if (out.empty()) throw UsageError("identify-routine: --out FILE.blog is required");
  if (args.positional().size() > 1)
    throw UsageError("identify-routine: unexpected argument '" + args.positional()[1] + "'");
  const RobotDescription robot = RobotDescription::load(RobotDescription::default_path());
  const Routine routine = routine_arg(args, robot);
  const Gait gait = Gait::load(args.str("gait", Gait::default_path()), robot);
  RobotSpec spec;
  spec.connect = args.str("connect", "");
  if (!spec.connect.empty() && (args.has("sim-config") || args.has("seed")))
    throw UsageError("--sim-config, --seed: only for the embedded robot");
  spec.key = load_key_arg(args);
  spec.tls = tls_arg(args);
  spec.client_name = "bipedlab-identify-routine";
  spec.lockstep = !args.flag("realtime");
  spec.seed = static_cast<std::uint64_t>(args.integer("seed", 1, 0, 1LL << 62));
  spec.sim_overlay = sim_overlay_arg(args);
  const auto wall0 = std::chrono::steady_clock::now();
  RobotHandle h = open_robot(spec);
  say(args, "identify-routine: " + routine.name + " (" + fmt(routine.duration_s(), 1) + " s) on " +
                h.source + " to " + out);
  RoutineRecording rr;
  try {
    rr = record_routine(std::move(h.link), h.source, out, robot, routine, gait,
                        [&](const std::string& seg, double t) {
                          if (t == 0.0) say(args, "identify-routine: segment " + seg);
                        });
  } catch (const rec::LogError& e) {
    throw UsageError(std::string("--out: ") + e.what());
  }
  nlohmann::json report = {
      {"command", "identify-routine"},        {"out", out},         {"routine", routine.name},
      {"routine_hash", routine.hash},         {"source", h.source}, {"frames", rr.frames},
      {"wall_seconds", seconds_since(wall0)}, {"ok", rr.ok()}};
  if (!rr.ran) report["failure"] = rr.why;
  if (!rr.closed) report["error"] = rr.error;
  emit_report(report, args);
  if (!rr.ran) std::cerr << "bipedlab: identify-routine: " << rr.why << std::endl;
  return rr.ok() ? 0 : 1;
}

namespace {

// the identify request from the command line; bad input (exit 2) when it does not fit
struct IdentifyRequest {
  std::string log, out, overlay, plot;
  IdentifyOptions opt;
  nlohmann::json base_overlay;
};

IdentifyRequest identify_request(const Args& args) {
  if (args.positional().size() < 2)
    throw UsageError("identify: expected a session log: identify LOG");
  if (args.positional().size() > 2)
    throw UsageError("identify: unexpected argument '" + args.positional()[2] + "'");
  IdentifyRequest rq;
  rq.log = args.positional()[1];
  rq.opt.params = parse_ident_params(args.str("params", default_ident_params()));
  rq.opt.threads = static_cast<int>(args.integer("threads", 2, 1, 64));
  rq.opt.max_evaluations = static_cast<int>(args.integer("evaluations", 240, 10, 100000));
  rq.opt.seed = static_cast<std::uint64_t>(args.integer("seed", 1, 0, 1LL << 62));
  rq.base_overlay = sim_overlay_arg(args);
  rq.out = args.str("out", "");
  rq.overlay = args.str("overlay", "");
  rq.plot = args.str("plot", "");
  if (args.has("out")) check_output("out", rq.out);
  if (args.has("overlay")) check_output("overlay", rq.overlay);
  if (args.has("plot")) check_output("plot", rq.plot);
  return rq;
}

void say_result(const Args& args, const IdentifyResult& r, double wall) {
  for (const FittedParam& p : r.params)
    say(args, std::string("identify: ") + p.param.name + " " + ident_value_text(p.start) + " -> " +
                  ident_fitted_text(p) +
                  (p.determined ? "" : "  POORLY DETERMINED by this routine"));
  std::string line = "identify: residual rms before -> after:";
  for (int g = 0; g < kSignals; ++g)
    line += std::string(" ") + signal_name(g) + " " +
            fmt(r.before.rms[static_cast<std::size_t>(g)]) + " -> " +
            fmt(r.after.rms[static_cast<std::size_t>(g)]) + " " + signal_unit(g) + ";";
  say(args, line);
  say(args, "identify: " + std::to_string(r.evaluations) + " simulations in " + fmt(wall, 1) +
                " s (" + r.stop + ")");
}

}  // namespace

int cmd_identify(const Args& args, const PlotWriter& png) {
  IdentifyRequest rq = identify_request(args);
  const RobotDescription robot = RobotDescription::load(RobotDescription::default_path());
  const Routine routine = routine_arg(args, robot);
  const IdentifyLog log = read_identify_log(rq.log, robot, routine);
  if (!log.stop.clean)
    std::cerr << "bipedlab: warning: " << rq.log << " stops at record " << log.stop.index << ": "
              << log.stop.why << "; used the routine's frames before it" << std::endl;
  const sim::SimConfig base = sim::SimConfig::load(sim::SimConfig::default_path(), rq.base_overlay);
  const auto model = sim::RobotModel::load(sim::RobotModel::default_path(), robot);
  if (!args.flag("quiet"))
    rq.opt.progress = [](const std::string& l) { std::cerr << "bipedlab: " << l << std::endl; };
  say(args, "identify: " + std::to_string(log.routine_end - log.seg_start.front()) + " frames of " +
                routine.name + ", servo supply " + fmt(log.voltage, 1) + " V, " +
                std::to_string(rq.opt.threads) + " threads");
  const auto wall0 = std::chrono::steady_clock::now();
  const IdentifyResult r = identify(log, base, robot, model, rq.opt);
  const double wall = seconds_since(wall0);
  say_result(args, r, wall);
  nlohmann::json report = {{"command", "identify"},         {"log", rq.log},
                           {"routine", routine.name},       {"voltage", log.voltage},
                           {"wall_seconds", wall},          {"threads", rq.opt.threads},
                           {"log_complete", log.stop.clean}};
  report.update(identify_report(r));
  if (!rq.out.empty()) {
    std::ofstream(rq.out) << fitted_sim_file(rq.base_overlay, r, rq.log).dump(2) << "\n";
    report["out"] = rq.out;
  }
  if (!rq.overlay.empty()) {
    std::ofstream(rq.overlay) << r.overlay.dump(2) << "\n";
    report["overlay_file"] = rq.overlay;
  }
  if (!rq.plot.empty()) {
    std::string why;
    if (!png(identify_trace_plot(log, r, robot), rq.plot, &why))
      std::cerr << "bipedlab: identify: cannot write " << rq.plot << ": " << why << std::endl;
    report["plot"] = rq.plot;
  }
  emit_report(report, args);
  return 0;
}

}  // namespace bipedlab
