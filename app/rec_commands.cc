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

#include "app/command_output.h"
#include "app/policy_commands.h"
#include "core/config.h"
#include "core/estimator.h"
#include "core/urdf.h"
#include "jobs/embedded_robot.h"
#include "jobs/experiment.h"
#include "jobs/open_robot.h"
#include "jobs/recording_link.h"
#include "net/client.h"
#include "rec/export.h"
#include "rec/replay.h"
#include "rec/session_recorder.h"
#include "sim/mj_model.h"
#include "sim/robot_tree_mjcf.h"

namespace bipedlab {

namespace {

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

// what `record` was asked for
struct RecordRequest {
  std::string out;
  double duration = 10.0;  // s of robot time
  std::uint64_t seed = 1;
  bool remote = false;  // --connect: a resident, not the embedded robot
  std::string mode;     // "none": observe only
  std::string estimator;
};

// how a recording went: the robot time it spans and why it stopped early ("" when it did not)
struct RecordRun {
  double t_first = std::numeric_limits<double>::quiet_NaN();
  double t_last = std::numeric_limits<double>::quiet_NaN();
  std::string failure;
};

// the command line of `record`, checked; bad input (exit 2) when it does not fit
RecordRequest record_request(const Args& args) {
  RecordRequest rq;
  rq.out = args.str("out", "");
  if (rq.out.empty()) throw UsageError("record: --out FILE is required");
  if (args.positional().size() > 1)
    throw UsageError("record: unexpected argument '" + args.positional()[1] + "'");
  rq.duration = args.number("duration", 10.0, 0.01, 7 * 86400.0);
  rq.seed = std::uint64_t(args.integer("seed", 1, 0, 1LL << 62));
  rq.remote = args.has("connect");
  rq.mode = args.choice("mode", rq.remote ? "none" : "gait",
                        {"none", "relax", "home", "stand", "gait", "stop", "calibrate"});
  if (args.flag("realtime") && rq.remote)
    throw UsageError("--realtime: only for the embedded robot (a resident keeps its own time)");
  if (rq.mode == "none" && !rq.remote && !args.flag("realtime"))
    throw UsageError(
        "--mode none: the embedded lockstep robot only moves when stepped; observe it with "
        "--realtime");
  if (args.has("seed") && rq.remote) throw UsageError("--seed: only for the embedded robot");
  rq.estimator = estimator_arg(args);  // refused with --connect
  return rq;
}

// the robot to record: the resident of --connect or an embedded simulated robot
RobotSpec record_robot_spec(const Args& args, const RecordRequest& rq) {
  RobotSpec spec;
  spec.connect = args.str("connect", "");
  spec.key = load_key_arg(args);
  spec.tls = tls_arg(args);
  spec.client_name = "bipedlab-record";
  spec.lockstep = !args.flag("realtime");
  spec.seed = rq.seed;
  spec.estimator = rq.estimator;
  return spec;
}

// what the robot is: a short observer connection; false when it cannot connect (said)
bool probe_server_info(const net::ClientOptions& opts, wire::ServerInfo& info) {
  net::ClientOptions p = opts;
  p.controller = false;
  p.state_stream = false;
  p.ground_truth = false;
  net::Client c(p);
  if (!c.connect()) {
    std::cerr << "bipedlab: record: cannot connect to the robot at " << opts.host << ":"
              << opts.port << ": " << c.error() << std::endl;
    return false;
  }
  info = c.server_info();
  c.close();
  return true;
}

// the log's header: the robot, where its frames come from and how they were recorded
rec::SessionInfo record_session_info(const RobotDescription& robot, const wire::ServerInfo& info,
                                     const RecordRequest& rq, const std::string& source) {
  rec::SessionInfo si = rec::SessionInfo::for_robot(robot, "bipedlab record");
  if (!info.robot_name().empty()) si.robot_name = info.robot_name();
  if (!info.robot_hash().empty()) si.robot_hash = info.robot_hash();
  si.source = source;
  si.meta = {{"mode", rq.mode},
             {"duration_s", rq.duration},
             {"backend", info.backend()},
             {"lockstep", info.lockstep()},
             {"server_version", info.server_version()}};
  if (!rq.remote) {
    si.meta["seed"] = rq.seed;
    // the estimator the recorded estimates came from (replay-estimator --estimator reproduces it)
    si.meta["estimator_config"] = estimator_config_of(rq.estimator);
  }
  return si;
}

// the recorder writing --out; bad input when the file cannot be created
std::unique_ptr<rec::SessionRecorder> open_recorder(const std::string& out,
                                                    const rec::SessionInfo& si,
                                                    const wire::ServerInfo& info) {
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
  return recorder;
}

// lockstep: this client steps the robot; every step's frame is recorded. False when it cannot
// connect (said)
bool record_lockstep(const Args& args, const RecordRequest& rq, const net::ClientOptions& opts,
                     rec::SessionRecorder& recorder, RecordRun& run) {
  std::unique_ptr<ControlLink> inner;
  try {
    inner = connect_link(opts, true);
  } catch (const std::exception& e) {
    std::cerr << "bipedlab: record: cannot connect to the robot: " << e.what() << std::endl;
    return false;
  }
  RecordingLink link(std::move(inner), recorder);
  std::string why;
  wire::StateFrame f;
  if (!link.send_mode(mode_of(rq.mode), &why)) run.failure = why;
  double next_say = 1.0;
  while (run.failure.empty()) {
    if (!link.step(nullptr, f, &why)) {
      run.failure = why;
      break;
    }
    if (std::isnan(run.t_first)) run.t_first = f.time();
    run.t_last = f.time();
    if (run.t_last - run.t_first >= next_say) {
      say(args, "t = " + fmt(run.t_last - run.t_first, 1) + " s, " +
                    std::to_string(recorder.frames()) + " frames, mode " +
                    rec::mode_text(f.mode()));
      next_say += 1.0;
    }
    if (run.t_last - run.t_first >= rq.duration - 1e-9) break;
  }
  return true;
}

// take the lease and command the mode; "" or why not
std::string command_mode(net::Client& c, const RecordRequest& rq, rec::SessionRecorder& recorder) {
  if (!c.is_controller())
    return "another client holds the controller lease (record with --mode none to observe)";
  recorder.mode_command(mode_of(rq.mode));
  std::string why;
  if (!c.wait_reply(c.send_mode(mode_of(rq.mode)), 2.0, &why))
    return "the robot refused mode " + rq.mode + ": " + why;
  return "";
}

// a stream: every StateFrame the client receives is recorded on its I/O thread. False when it
// cannot connect (said)
bool record_stream(const Args& args, const RecordRequest& rq, const net::ClientOptions& opts,
                   rec::SessionRecorder& recorder, RecordRun& run) {
  const bool command = rq.mode != "none";
  net::ClientOptions o = opts;
  o.controller = command;
  // declared before the client: its I/O thread (the callback) never outlives them
  std::mutex mu;
  std::condition_variable cv;
  std::uint64_t seen = 0;
  net::Client c(o);
  c.on_state([&](const wire::StateFrame& f, net::Clock::time_point) {
    recorder.state(f);
    std::lock_guard<std::mutex> lk(mu);
    if (std::isnan(run.t_first)) run.t_first = f.time();
    run.t_last = f.time();
    ++seen;
    cv.notify_all();
  });
  if (!c.connect()) {
    std::cerr << "bipedlab: record: cannot connect to the robot at " << opts.host << ":"
              << opts.port << ": " << c.error() << std::endl;
    return false;
  }
  if (command) run.failure = command_mode(c, rq, recorder);
  std::unique_lock<std::mutex> lk(mu);
  double next_say = 1.0;
  while (run.failure.empty()) {
    const std::uint64_t before = seen;
    cv.wait_for(lk, std::chrono::seconds(3), [&] {
      const double span = run.t_last - run.t_first;
      return seen > before && (span >= next_say || span >= rq.duration);
    });
    if (seen == before) {
      run.failure = c.connected() ? "no state frames from the robot for 3 s" : "connection lost";
      break;
    }
    const double span = run.t_last - run.t_first;
    if (span >= rq.duration - 1e-9) break;
    if (span >= next_say) {
      lk.unlock();
      say(args, "t = " + fmt(span, 1) + " s, " + std::to_string(recorder.frames()) + " frames");
      lk.lock();
      next_say += 1.0;
    }
  }
  lk.unlock();
  c.close();
  return true;
}

// close the log, emit the report, say what was written; the exit status
int finish_record(const Args& args, const RecordRequest& rq, const std::string& source,
                  rec::SessionRecorder& recorder, const RecordRun& run,
                  std::chrono::steady_clock::time_point wall0) {
  const bool ok = recorder.close();
  const rec::WriterStats st = recorder.stats();
  const double wall_s =
      std::chrono::duration<double>(std::chrono::steady_clock::now() - wall0).count();
  nlohmann::json report = {{"command", "record"},
                           {"out", rq.out},
                           {"source", source},
                           {"mode", rq.mode},
                           {"frames", recorder.frames()},
                           {"records", st.records},
                           {"bytes", st.bytes_written},
                           {"records_lost", st.lost},
                           {"duration_s", std::isnan(run.t_first) ? 0.0 : run.t_last - run.t_first},
                           {"wall_seconds", wall_s},
                           {"ok", ok && run.failure.empty()}};
  if (!ok) report["error"] = recorder.error();
  if (!run.failure.empty()) report["failure"] = run.failure;
  emit_report(report, args);
  if (!ok) return 1;  // the error handler said why
  say(args, "wrote " + rq.out + ": " + std::to_string(recorder.frames()) + " frames, " +
                std::to_string(st.records) + " records, " + std::to_string(st.bytes_written) +
                " bytes");
  if (!run.failure.empty()) {
    std::cerr << "bipedlab: record: " << run.failure << " (the log holds what came before)"
              << std::endl;
    return 1;
  }
  return 0;
}

}  // namespace

int cmd_record(const Args& args) {
  const RecordRequest rq = record_request(args);
  const RobotSpec spec = record_robot_spec(args, rq);
  // the robot, what it is, and the log it is recorded to
  const RobotDescription robot = RobotDescription::load(RobotDescription::default_path());
  RobotHandle h = start_robot(spec);
  net::ClientOptions opts = h.client;
  opts.ground_truth = true;
  const std::string source = h.source;
  wire::ServerInfo info;
  if (!probe_server_info(opts, info)) return 1;
  std::unique_ptr<rec::SessionRecorder> recorder =
      open_recorder(rq.out, record_session_info(robot, info, rq, source), info);
  const auto wall0 = std::chrono::steady_clock::now();
  const bool command = rq.mode != "none";
  say(args, "recording " + fmt(rq.duration, 1) + " s of " + source + " to " + rq.out +
                (command ? " (mode " + rq.mode + ")" : " (observing)"));
  // lockstep: this client steps the robot; otherwise it records the stream
  RecordRun run;
  const bool connected = info.lockstep() && command
                             ? record_lockstep(args, rq, opts, *recorder, run)
                             : record_stream(args, rq, opts, *recorder, run);
  if (!connected) return 1;
  return finish_record(args, rq, source, *recorder, run, wall0);
}

namespace {
// the MCAP export's options: --mcap-encoding, --mcap-compression, and the robot (the default
// description and MJCF: its transforms, shapes and URDF)
struct McapRequest {
  rec::McapExportOptions options;
  RobotTree tree;
};
McapRequest mcap_request(const Args& args, const rec::LogReader& log) {
  McapRequest rq;
  rq.options.encoding = args.choice("mcap-encoding", "protobuf", {"protobuf", "json"});
  const std::string c = args.choice("mcap-compression", "zstd", {"zstd", "none"});
  rq.options.mcap.compression = c == "none" ? "" : c;
  const RobotDescription robot = RobotDescription::load(RobotDescription::default_path());
  const std::string log_hash = log.header().robot_hash();
  if (!log_hash.empty() && log_hash != robot.hash())
    std::cerr << "bipedlab: warning: " << log.path() << " was recorded with robot description "
              << log_hash << ", its transforms use " << robot.hash() << " (" << robot.source()
              << ")" << std::endl;
  const auto model = sim::RobotModel::load(sim::RobotModel::default_path(), robot);
  rq.tree = sim::robot_tree(*model);
  rq.options.urdf = write_urdf(rq.tree, model->path());
  return rq;
}
}  // namespace

int cmd_export(const Args& args) {
  const bool csv = args.has("csv"), mcap = args.has("mcap");
  if (!csv && !mcap) throw UsageError("export: give --csv FILE.csv and/or --mcap FILE.mcap");
  for (const char* o : {"mcap-encoding", "mcap-compression"})
    if (args.has(o) && !mcap) throw UsageError(std::string("--") + o + ": only with --mcap");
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
    McapRequest rq = mcap_request(args, *log);
    rq.options.robot = &rq.tree;
    if (csv) log = open_log(args, "export");  // a second pass
    const auto t0 = std::chrono::steady_clock::now();
    const rec::ExportResult r = rec::export_mcap(*log, path, rq.options);
    report["mcap_seconds"] =
        std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
    report["mcap"] = path;
    report["mcap_encoding"] = rq.options.encoding;
    report["mcap_compression"] = rq.options.mcap.compression.empty() ? "none" : "zstd";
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
