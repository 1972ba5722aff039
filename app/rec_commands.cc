// the headless commands of session logs: record, export, replay-estimator, log-info
#include "app/rec_commands.h"

#include <chrono>
#include <cmath>
#include <condition_variable>
#include <fstream>
#include <iostream>
#include <limits>
#include <memory>
#include <mutex>

#include "app/policy_commands.h"
#include "core/config.h"
#include "core/estimator.h"
#include "jobs/embedded_robot.h"
#include "jobs/experiment.h"
#include "jobs/open_robot.h"
#include "jobs/recording_link.h"
#include "net/client.h"
#include "rec/export.h"
#include "rec/replay.h"
#include "rec/session_recorder.h"

namespace bipedlab {

namespace {

void say(const Args& args, const std::string& line) {
  if (!args.flag("quiet")) std::cerr << "bipedlab: " << line << std::endl;
}

std::string fmt(double v, int digits = 3) {
  char b[64];
  std::snprintf(b, sizeof b, "%.*f", digits, v);
  return b;
}

wire::ModeKind mode_of(const std::string& s) {
  if (s == "relax") return wire::MODE_RELAX;
  if (s == "home") return wire::MODE_HOME;
  if (s == "stand") return wire::MODE_STAND;
  if (s == "gait") return wire::MODE_GAIT;
  if (s == "calibrate") return wire::MODE_CALIBRATE;
  return wire::MODE_STOP;
}

// the session log named by the command's first argument; bad input (exit 2) when it cannot be
// opened or is not a log
std::unique_ptr<rec::LogReader> open_log(const Args& args, const char* cmd) {
  if (args.positional().size() < 2)
    throw UsageError(std::string(cmd) + ": expected a session log: " + cmd + " LOG");
  if (args.positional().size() > 2)
    throw UsageError(std::string(cmd) + ": unexpected argument '" + args.positional()[2] + "'");
  try {
    return std::make_unique<rec::LogReader>(args.positional()[1]);
  } catch (const rec::LogError& e) {
    throw UsageError(e.what());
  }
}

// one warning line when the log is cut short or corrupt: its valid part was used
void warn_stop(const rec::LogReader& log, const rec::LogStop& stop) {
  if (stop.clean) return;
  std::cerr << "bipedlab: warning: " << log.path() << " " << stop.text(log.file_size())
            << "; used the " << stop.index << " valid records before it" << std::endl;
}

void add_stop(nlohmann::json& report, const rec::LogReader& log, const rec::LogStop& stop) {
  report["log_complete"] = stop.clean;
  report["log_records"] = stop.index;
  report["log_bytes"] = log.file_size();
  if (!stop.clean)
    report["log_stop"] = {{"offset", stop.offset}, {"record", stop.index}, {"why", stop.why}};
}

// an output file the command will write: bad input when it cannot be created
void check_output(const std::string& opt, const std::string& path) {
  if (path.empty()) throw UsageError("--" + opt + ": expected a file name");
  std::ofstream f(path, std::ios::binary | std::ios::app);
  if (!f) throw UsageError("--" + opt + ": cannot create " + path);
}

}  // namespace

const char* rec_commands_usage() {
  return R"(
Session logs (docs/session-log.md):
  record --out FILE.blog  record a session: every StateFrame, the commands sent, mode changes
      --duration S    seconds of robot time (default 10)
      --mode M        none|relax|home|stand|gait|stop|calibrate: the mode to command (default
                      gait on the embedded robot; none with --connect: observe only)
      --connect HOST:PORT  a resident (default: an embedded simulated robot, lockstep, --seed N)
      --realtime      the embedded robot in real time instead of lockstep
  export LOG --csv FILE.csv | --mcap FILE.mcap   CSV (one row per frame, PlotJuggler column
                      names) and/or MCAP (JSON-schema channels for Foxglove)
  replay-estimator LOG  re-run the estimator over the log's raw sensor data and compare with the
                      recorded estimates (and the ground truth if logged); --estimator FILE
  log-info LOG        the log's header, record counts and where it ends
  A log cut short by a crash is read to its last whole record: one warning line says where it
  stops, and the command goes on with the valid part (exit 0).
)";
}

int cmd_record(const Args& args) {
  const std::string out = args.str("out", "");
  if (out.empty()) throw UsageError("record: --out FILE is required");
  if (args.positional().size() > 1)
    throw UsageError("record: unexpected argument '" + args.positional()[1] + "'");
  const double duration = args.number("duration", 10.0, 0.01, 7 * 86400.0);
  const auto seed = std::uint64_t(args.integer("seed", 1, 0, 1LL << 62));
  const bool remote = args.has("connect");
  const std::string mode_s =
      args.choice("mode", remote ? "none" : "gait",
                  {"none", "relax", "home", "stand", "gait", "stop", "calibrate"});
  if (args.flag("realtime") && remote)
    throw UsageError("--realtime: only for the embedded robot (a resident keeps its own time)");
  if (mode_s == "none" && !remote && !args.flag("realtime"))
    throw UsageError(
        "--mode none: the embedded lockstep robot only moves when stepped; observe it with "
        "--realtime");
  if (args.has("seed") && remote) throw UsageError("--seed: only for the embedded robot");
  const std::string estimator = estimator_arg(args);  // refused with --connect
  RobotSpec spec;
  spec.connect = args.str("connect", "");
  spec.key = load_key_arg(args);
  spec.client_name = "bipedlab-record";
  spec.lockstep = !args.flag("realtime");
  spec.seed = seed;
  spec.estimator = estimator;
  const RobotDescription robot = RobotDescription::load(RobotDescription::default_path());
  RobotHandle h = start_robot(spec);
  net::ClientOptions opts = h.client;
  opts.ground_truth = true;
  std::string source = h.source;
  // what the robot is: a short observer connection
  wire::ServerInfo info;
  {
    net::ClientOptions p = opts;
    p.controller = false;
    p.state_stream = false;
    p.ground_truth = false;
    net::Client c(p);
    if (!c.connect()) {
      std::cerr << "bipedlab: record: cannot connect to the robot at " << opts.host << ":"
                << opts.port << ": " << c.error() << std::endl;
      return 1;
    }
    info = c.server_info();
    c.close();
  }
  rec::SessionInfo si = rec::SessionInfo::for_robot(robot, "bipedlab record");
  if (!info.robot_name().empty()) si.robot_name = info.robot_name();
  if (!info.robot_hash().empty()) si.robot_hash = info.robot_hash();
  si.source = source;
  si.meta = {{"mode", mode_s},
             {"duration_s", duration},
             {"backend", info.backend()},
             {"lockstep", info.lockstep()},
             {"server_version", info.server_version()}};
  if (!remote) {
    si.meta["seed"] = seed;
    // the estimator the recorded estimates came from (replay-estimator --estimator reproduces it)
    si.meta["estimator_config"] = estimator_config_of(estimator);
  }
  std::unique_ptr<rec::SessionRecorder> recorder;
  try {
    recorder = std::make_unique<rec::SessionRecorder>(out, si);
  } catch (const rec::LogError& e) {
    throw UsageError(std::string("--out: ") + e.what());
  }
  // a failing disk is said at once, not only at the end
  recorder->writer().on_error(
      [](const std::string& e) { std::cerr << "bipedlab: record: " << e << std::endl; });
  recorder->server_info(info);
  const auto wall0 = std::chrono::steady_clock::now();
  const bool command = mode_s != "none";
  double t_first = std::numeric_limits<double>::quiet_NaN(), t_last = t_first;
  std::string failure;
  say(args, "recording " + fmt(duration, 1) + " s of " + source + " to " + out +
                (command ? " (mode " + mode_s + ")" : " (observing)"));
  if (info.lockstep() && command) {
    // lockstep: this client steps the robot; every step's frame is recorded
    std::unique_ptr<ControlLink> inner;
    try {
      inner = connect_link(opts, true);
    } catch (const std::exception& e) {
      std::cerr << "bipedlab: record: cannot connect to the robot: " << e.what() << std::endl;
      return 1;
    }
    RecordingLink link(std::move(inner), *recorder);
    std::string why;
    wire::StateFrame f;
    if (!link.send_mode(mode_of(mode_s), &why)) failure = why;
    double next_say = 1.0;
    while (failure.empty()) {
      if (!link.step(nullptr, f, &why)) {
        failure = why;
        break;
      }
      if (std::isnan(t_first)) t_first = f.time();
      t_last = f.time();
      if (t_last - t_first >= next_say) {
        say(args, "t = " + fmt(t_last - t_first, 1) + " s, " + std::to_string(recorder->frames()) +
                      " frames, mode " + rec::mode_text(f.mode()));
        next_say += 1.0;
      }
      if (t_last - t_first >= duration - 1e-9) break;
    }
  } else {
    // a stream: every StateFrame the client receives is recorded on its I/O thread
    net::ClientOptions o = opts;
    o.controller = command;
    // declared before the client: its I/O thread (the callback) never outlives them
    std::mutex mu;
    std::condition_variable cv;
    std::uint64_t seen = 0;
    net::Client c(o);
    c.on_state([&](const wire::StateFrame& f, net::Clock::time_point) {
      recorder->state(f);
      std::lock_guard<std::mutex> lk(mu);
      if (std::isnan(t_first)) t_first = f.time();
      t_last = f.time();
      ++seen;
      cv.notify_all();
    });
    if (!c.connect()) {
      std::cerr << "bipedlab: record: cannot connect to the robot at " << opts.host << ":"
                << opts.port << ": " << c.error() << std::endl;
      return 1;
    }
    if (command) {
      if (!c.is_controller()) {
        failure = "another client holds the controller lease (record with --mode none to observe)";
      } else {
        recorder->mode_command(mode_of(mode_s));
        std::string why;
        if (!c.wait_reply(c.send_mode(mode_of(mode_s)), 2.0, &why))
          failure = "the robot refused mode " + mode_s + ": " + why;
      }
    }
    std::unique_lock<std::mutex> lk(mu);
    double next_say = 1.0;
    while (failure.empty()) {
      const std::uint64_t before = seen;
      cv.wait_for(lk, std::chrono::seconds(3), [&] {
        return seen > before && (t_last - t_first >= next_say || t_last - t_first >= duration);
      });
      if (seen == before) {
        failure = c.connected() ? "no state frames from the robot for 3 s" : "connection lost";
        break;
      }
      const double span = t_last - t_first;
      if (span >= duration - 1e-9) break;
      if (span >= next_say) {
        lk.unlock();
        say(args, "t = " + fmt(span, 1) + " s, " + std::to_string(recorder->frames()) + " frames");
        lk.lock();
        next_say += 1.0;
      }
    }
    lk.unlock();
    c.close();
  }
  const bool ok = recorder->close();
  const rec::WriterStats st = recorder->stats();
  const double wall_s =
      std::chrono::duration<double>(std::chrono::steady_clock::now() - wall0).count();
  nlohmann::json report = {{"command", "record"},
                           {"out", out},
                           {"source", source},
                           {"mode", mode_s},
                           {"frames", recorder->frames()},
                           {"records", st.records},
                           {"bytes", st.bytes_written},
                           {"records_lost", st.lost},
                           {"duration_s", std::isnan(t_first) ? 0.0 : t_last - t_first},
                           {"wall_seconds", wall_s},
                           {"ok", ok && failure.empty()}};
  if (!ok) report["error"] = recorder->error();
  if (!failure.empty()) report["failure"] = failure;
  emit_report(report, args);
  if (!ok) return 1;  // the error handler said why
  say(args, "wrote " + out + ": " + std::to_string(recorder->frames()) + " frames, " +
                std::to_string(st.records) + " records, " + std::to_string(st.bytes_written) +
                " bytes");
  if (!failure.empty()) {
    std::cerr << "bipedlab: record: " << failure << " (the log holds what came before)"
              << std::endl;
    return 1;
  }
  return 0;
}

int cmd_export(const Args& args) {
  const bool csv = args.has("csv"), mcap = args.has("mcap");
  if (!csv && !mcap) throw UsageError("export: give --csv FILE.csv and/or --mcap FILE.mcap");
  std::unique_ptr<rec::LogReader> log = open_log(args, "export");
  if (csv) check_output("csv", args.str("csv", ""));
  if (mcap) check_output("mcap", args.str("mcap", ""));
  nlohmann::json report = {{"command", "export"}, {"log", log->path()}};
  rec::LogStop stop;
  if (csv) {
    const std::string path = args.str("csv", "");
    const rec::ExportResult r = rec::export_csv(*log, path);
    report["csv"] = path;
    report["frames"] = r.frames;
    report["bad_frames"] = r.bad_frames;
    stop = r.stop;
    say(args, "wrote " + path + ": " + std::to_string(r.frames) + " rows");
  }
  if (mcap) {
    const std::string path = args.str("mcap", "");
    if (csv) log = open_log(args, "export");  // a second pass
    const rec::ExportResult r = rec::export_mcap(*log, path);
    report["mcap"] = path;
    report["frames"] = r.frames;
    report["bad_frames"] = r.bad_frames;
    report["messages"] = r.messages;
    report["channels"] = r.per_channel;
    stop = r.stop;
    say(args, "wrote " + path + ": " + std::to_string(r.messages) + " messages on " +
                  std::to_string(r.per_channel.size()) + " channels");
  }
  add_stop(report, *log, stop);
  warn_stop(*log, stop);
  emit_report(report, args);
  return 0;
}

int cmd_replay_estimator(const Args& args) {
  std::unique_ptr<rec::LogReader> log = open_log(args, "replay-estimator");
  const std::string cfg_path = args.str("estimator", EstimatorConfig::default_path());
  const EstimatorConfig cfg = EstimatorConfig::load(cfg_path);  // ConfigError: exit 2
  const RobotDescription robot = RobotDescription::load(RobotDescription::default_path());
  const std::string log_hash = log->header().robot_hash();
  if (!log_hash.empty() && log_hash != robot.hash())
    std::cerr << "bipedlab: warning: " << log->path() << " was recorded with robot description "
              << log_hash << ", replayed with " << robot.hash() << " (" << robot.source() << ")"
              << std::endl;
  rec::ReplayResult r = rec::replay_estimator(*log, robot, cfg);
  if (r.frames == 0) {
    warn_stop(*log, r.stop);
    throw UsageError(log->path() + ": no state frames to replay");
  }
  nlohmann::json report = {
      {"command", "replay-estimator"}, {"log", log->path()}, {"estimator_config", cfg_path}};
  report.update(r.report);
  add_stop(report, *log, r.stop);
  warn_stop(*log, r.stop);
  std::string line = "replayed " + std::to_string(r.frames) + " frames, " +
                     std::to_string(r.compared) + " compared: max |replayed - recorded| " +
                     fmt(r.max_abs_diff, 9) +
                     (report["identical"].get<bool>() ? " (identical)" : "");
  if (r.report.contains("truth"))
    line += "; fused velocity RMS vs truth: recorded " +
            fmt(r.report["truth"]["recorded"]["vel_rms_fused"].get<double>(), 4) +
            " m/s, replayed " +
            fmt(r.report["truth"]["replayed"]["vel_rms_fused"].get<double>(), 4) + " m/s";
  if (r.compared == 0) line += " (the log holds no valid recorded estimates)";
  if (r.started_mid_run)
    line += " (the log starts at cycle " +
            std::to_string(r.report["first_cycle"].get<std::uint64_t>()) +
            ", after the robot's estimator had started: its integrated IMU estimates start "
            "from another state here)";
  say(args, line);
  emit_report(report, args);
  return 0;
}

int cmd_log_info(const Args& args) {
  std::unique_ptr<rec::LogReader> log = open_log(args, "log-info");
  std::map<std::string, std::uint64_t> counts;
  rec::LogRecord r;
  double t0 = std::numeric_limits<double>::quiet_NaN(), t1 = t0;
  std::int64_t w0 = 0, w1 = 0;
  std::uint64_t n = 0;
  nlohmann::json episodes = nlohmann::json::array();
  while (log->next(r)) {
    ++counts[rec::record_type_name(r.type)];
    if (std::isfinite(r.robot_time)) {
      if (std::isnan(t0)) t0 = r.robot_time;
      t1 = r.robot_time;
    }
    if (n++ == 0) w0 = r.wall_us;
    w1 = r.wall_us;
    if (r.kind() == rec::RecordType::kEpisode) {
      nlohmann::json j = nlohmann::json::parse(r.payload, nullptr, false);
      if (j.is_object() && j.value("event", "") == "end") episodes.push_back(j);
    }
  }
  nlohmann::json report = {{"command", "log-info"},
                           {"log", log->path()},
                           {"header", log->header().info},
                           {"records", n},
                           {"counts", counts},
                           {"robot_time_s", std::isnan(t0) ? 0.0 : t1 - t0},
                           {"wall_time_s", double(w1 - w0) / 1e6},
                           {"episodes", episodes},
                           {"last_wall_us", w1}};
  add_stop(report, *log, log->stop());
  warn_stop(*log, log->stop());
  say(args, log->path() + ": " + std::to_string(n) + " records (" +
                std::to_string(counts["state"]) + " frames) over " +
                fmt(std::isnan(t0) ? 0.0 : t1 - t0, 2) + " s of robot time, " +
                log->stop().text(log->file_size()));
  emit_report(report, args);
  return 0;
}

}  // namespace bipedlab
