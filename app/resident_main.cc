// bipedlab-resident: the program that runs on the robot.
#include <atomic>
#include <chrono>
#include <cmath>
#include <csignal>
#include <cstdio>
#include <fstream>
#include <iostream>
#include <thread>

#include "app/foxglove_feed.h"
#include "app/operator_hands.h"
#include "app/resident_serving.h"
#include "core/calibration_procedure.h"
#include "core/cli.h"
#include "core/config.h"
#include "core/gait.h"
#include "core/kinematics.h"
#include "core/resident_loop.h"
#include "core/robot.h"
#include "core/urdf.h"
#include "hw/dynamixel_backend.h"
#include "hw/scan.h"
#include "net/auth.h"
#include "net/foxglove_server.h"
#include "net/server.h"
#include "sim/gait_run.h"
#include "sim/hardware_like_backend.h"
#include "sim/ins_eval.h"
#include "sim/mj_model.h"
#include "sim/robot_tree_mjcf.h"
#include "sim/sim_backend.h"
#include "sim/sim_config.h"

using namespace bipedlab;

namespace {
const char* kUsage = R"(usage: bipedlab-resident [options]

Without --mode it serves the robot over TCP (docs/protocol.md) until SIGINT/SIGTERM (or
--duration); with --mode it runs that mode locally, headless, and reports.

  --backend NAME      the robot to drive: sim (the embedded MuJoCo robot, default) or
                      dynamixel (the real robot: AX-12+ buses, IMU, touch; docs/hardware.md)
  --hw-config FILE    dynamixel: hardware file (default: resources/robot/hardware.json)
  --scan              dynamixel: ping IDs 0-253 on each bus and list what answers
  --bus DEVICE        with --scan: only this bus
  --listen ADDR       address to serve on (default 127.0.0.1: this machine only)
  --port P            TCP port (default 7450; 0: any free port)
  --port-file FILE    write the bound port to FILE once listening
  --foxglove PORT     serving: also serve Foxglove's WebSocket protocol (foxglove.websocket.v1)
                      on PORT (0: any free port), read-only: /state, /tf and /scene, the
                      channels of the MCAP export (docs/protocol.md, "Foxglove")
  --foxglove-listen ADDR  its address (default 127.0.0.1: this machine only)
  --foxglove-port-file FILE  write its bound port to FILE once listening
  --key FILE          shared key file (default: ~/.config/bipedlab/key, created if missing)
  --tls auto|on|off   serving: TLS 1.3 keyed by the key file (docs/protocol.md): auto (default)
                      on every connection not over loopback, on for every connection, off for
                      none, which a non-loopback --listen refuses without --insecure
  --insecure          serving: no TLS on any connection, even off loopback (said at the start
                      and on every connection)
  --rt-priority P     serving in real time: SCHED_FIFO priority of the control loop (default 40;
                      the sender gets P-1) with the memory locked; 0: normal scheduling. Where
                      the system refuses, normal scheduling (the start line says what it got)
  --rt-cpu N          serving in real time: pin the control loop and the sender to CPU N
                      (default with --rt-priority > 0: the last CPU; -1: any)
  --mode MODE         run locally: gait (the initial gait), stand (hold p0), relax (torque off)
  --duration S        seconds of robot time to run (default 60 with --mode; serving: forever)
  --lockstep          step the simulation as fast as possible instead of in real time
  --as-hardware       serving the sim: behave as the real robot at every interface — refuse
                      simulator controls and ground truth; only the operator stands the fallen
                      robot up: kill -USR1 PID (docs/operator.md)
  --seed N            seed of the simulation (default 1)
  --gait FILE         gait file (default: resources/gaits/initial.json)
  --robot FILE        robot description (default: resources/robot/bioloid.json)
  --model FILE        MuJoCo model (default: resources/robot/bioloid.xml)
  --sim-config FILE   simulation parameters (default: resources/robot/sim.json)
  --estimator FILE    estimator parameters (default: resources/robot/estimator.json)
  --calibration FILE  serving: the IMU calibration file (bipedlab-imu-calibration JSON), loaded
                      at start if it exists and rewritten by each calibrate-mode run (default:
                      ~/.config/bipedlab/imu-calibration.json)
  --calibrate FILE    run the IMU calibration procedures (gyro bias standing still, then the
                      accelerometer bias over five static postures) and save them to FILE
  --ins-report FILE   with --mode gait: calibrate the IMU, walk, and write the estimator's
                      errors against the simulator's ground truth (JSON) to FILE
  --describe          load and cross-check the robot description and the model, report them
  --urdf FILE         with --describe: write the robot as a URDF (links, joints, limits,
                      inertias and simple geometry of the MJCF; check_urdf accepts it)
  --report FILE       write the JSON report to FILE
  --json              print the JSON report on stdout as the last line
  --quiet             no progress lines
  --help              this text
Exit status: 0 done, 1 runtime failure, 2 bad input (arguments or files).
)";

// the report file must be writable before a long run starts
void check_report_path(const Args& args) {
  if (!args.has("report")) return;
  std::string path = args.str("report", "");
  std::ofstream probe(path + ".tmp");
  if (!probe) throw UsageError("--report: cannot write '" + path + "'");
  probe.close();
  std::remove((path + ".tmp").c_str());
}

// the robot description, MJCF model, sim config and gait every sim command loads
struct SimFiles {
  RobotDescription robot;
  std::shared_ptr<const sim::RobotModel> model;
  sim::SimConfig cfg;
  Gait gait;
};
SimFiles load_sim_files(const Args& args) {
  SimFiles f{
      RobotDescription::load(args.str("robot", RobotDescription::default_path())), {}, {}, {}};
  f.model = sim::RobotModel::load(args.str("model", sim::RobotModel::default_path()), f.robot);
  f.cfg = sim::SimConfig::load(args.str("sim-config", sim::SimConfig::default_path()));
  f.gait = Gait::load(args.str("gait", Gait::default_path()), f.robot);
  return f;
}

int describe(const Args& args) {
  std::ofstream urdf;
  if (args.has("urdf")) {
    urdf.open(args.str("urdf", ""), std::ios::binary | std::ios::trunc);
    if (!urdf) throw UsageError("--urdf: cannot create '" + args.str("urdf", "") + "'");
  }
  RobotDescription robot =
      RobotDescription::load(args.str("robot", RobotDescription::default_path()));
  auto model = sim::RobotModel::load(args.str("model", sim::RobotModel::default_path()), robot);
  Kinematics kin(robot);
  JointVector q = JointVector::Zero();
  Eigen::Vector3d head = kin.head_in_foot(q, Side::kLeft).translation();
  nlohmann::json report = {
      {"command", "describe"},          {"robot", robot.name()},
      {"robot_file", robot.source()},   {"robot_hash", robot.hash()},
      {"model_file", model->path()},    {"joints", robot.joints().size()},
      {"mass_kg", model->total_mass()}, {"head_height_m", head.z()},
      {"dof", model->model()->nv},
  };
  std::cerr << "robot '" << robot.name() << "': " << robot.joints().size() << " joints, "
            << model->total_mass() << " kg, head frame " << head.z() * 100 << " cm above the sole"
            << std::endl;
  if (args.has("urdf")) {
    const std::string path = args.str("urdf", "");
    const RobotTree tree = sim::robot_tree(*model);
    urdf << write_urdf(tree, model->path());
    urdf.close();
    if (!urdf) throw std::runtime_error("cannot write " + path);
    report["urdf"] = path;
    report["urdf_links"] = tree.links.size();
    std::cerr << "wrote " << path << ": " << tree.links.size() << " links" << std::endl;
  }
  emit_report(report, args);
  return 0;
}

int run(const Args& args) {
  const std::string backend_name = args.choice("backend", "sim", {"sim"});
  const std::string mode = args.choice("mode", "gait", {"gait", "stand", "relax"});
  const double duration = args.number("duration", 60.0, 0.0, 1e6);
  const auto seed = static_cast<std::uint64_t>(args.integer("seed", 1, 0, 1LL << 62));
  const bool lockstep = args.flag("lockstep");
  check_report_path(args);
  SimFiles files = load_sim_files(args);
  const RobotDescription& robot = files.robot;
  auto model = files.model;
  sim::SimConfig cfg = files.cfg;
  Gait gait = files.gait;
  // stand and relax are gaits that stay in p0 (relax: with torque off)
  if (mode != "gait")
    for (auto& p : gait.postures) p = gait.postures[0];

  sim::SimBackend backend(robot, model, cfg, seed,
                          lockstep ? sim::Clock::kLockstep : sim::Clock::kRealTime);
  if (backend.configure() != Result::kOk) throw std::runtime_error(backend.last_error());
  if (!args.flag("quiet"))
    std::cerr << "resident: " << backend_name << " backend, mode " << mode << ", " << duration
              << " s" << (lockstep ? " (lockstep)" : " (real time)") << ", seed " << seed
              << std::endl;
  const auto wall0 = std::chrono::steady_clock::now();
  // progress once per second of robot time
  auto progress = [&](const sim::GaitRunResult& r) {
    if (args.flag("quiet")) return;
    std::fprintf(stderr, "  t = %5.1f s  distance %6.1f cm  speed %5.2f cm/s  falls %d\n",
                 r.duration_s, r.distance_m * 100, r.speed_cm_s, r.falls);
  };
  sim::GaitRunResult r;
  nlohmann::json ins_keys;  // with --ins-report: the estimator's figures join the report
  if (mode == "relax") {
    // torque off: the robot collapses, as a relaxed real robot would
    backend.set_standing_posture(gait.postures[0]);
    backend.reset(seed);
    backend.activate();
    RawState st;
    ServoCommand off = ServoCommand::relaxed();
    const auto total = static_cast<std::uint64_t>(std::llround(duration / kControlPeriod));
    for (std::uint64_t c = 0; c < total; ++c) {
      if (backend.write(off) != Result::kOk || backend.read(st) != Result::kOk) {
        r.error = true;
        r.error_message = backend.last_error();
        break;
      }
      r.duration_s = static_cast<double>(c + 1) * kControlPeriod;
      r.cycles = c + 1;
    }
    backend.deactivate();
  } else if (args.has("ins-report")) {
    if (mode != "gait") throw UsageError("--ins-report: needs --mode gait");
    EstimatorConfig ecfg =
        EstimatorConfig::load(args.str("estimator", EstimatorConfig::default_path()));
    sim::InsEvalOptions io;
    io.duration_s = duration;
    io.seed = seed;
    if (!args.flag("quiet"))
      std::cerr << "resident: calibrating the IMU, then " << duration
                << " s of the initial gait with the estimator" << std::endl;
    sim::InsEvalResult ir = sim::run_ins_eval(backend, robot, gait, ecfg, io);
    nlohmann::json ins = sim::to_json(ir);
    ins["command"] = "ins-eval";
    ins["seed"] = seed;
    std::string path = args.str("ins-report", "");
    std::ofstream out(path);
    if (!out) throw UsageError("--ins-report: cannot write '" + path + "'");
    out << ins.dump(2) << "\n";
    if (!args.flag("quiet"))
      std::cerr << "resident: estimator report written to " << path << std::endl;
    r.duration_s = ir.duration_s;
    r.cycles = static_cast<std::uint64_t>(std::llround(ir.duration_s / kControlPeriod));
    ins_keys = ins;
  } else {
    r = sim::run_gait(backend, robot, gait, duration, seed, progress);
  }
  const double wall =
      std::chrono::duration<double>(std::chrono::steady_clock::now() - wall0).count();
  nlohmann::json report = sim::to_json(r);
  if (!ins_keys.is_null()) {
    // the estimator's run measures speeds its own way (speed_true_cm_s, speed_est_cm_s)
    report.erase("distance_m");
    report.erase("speed_cm_s");
    report.erase("lateral_m");
    for (auto it = ins_keys.begin(); it != ins_keys.end(); ++it)
      if (!report.contains(it.key())) report[it.key()] = it.value();
  }
  report["command"] = "resident";
  report["backend"] = backend_name;
  report["mode"] = mode;
  report["seed"] = seed;
  report["lockstep"] = lockstep;
  report["gait_file"] = gait.source;
  report["wall_seconds"] = wall;
  report["realtime_factor"] = wall > 0 ? r.duration_s / wall : 0.0;
  report["overruns"] = backend.overruns();
  report["ok"] = !r.error;
  if (r.error) report["error"] = r.error_message;
  if (ins_keys.is_null())
    std::cerr << "resident: " << mode << " " << r.duration_s << " s: distance "
              << r.distance_m * 100 << " cm, speed " << r.speed_cm_s << " cm/s, falls " << r.falls
              << ", " << report["realtime_factor"].get<double>() << "x real time" << std::endl;
  emit_report(report, args);
  if (r.error) {
    std::cerr << "resident: " << r.error_message << std::endl;
    return 1;
  }
  return 0;
}
// the IMU calibration procedures on the robot, saved to a calibration file (docs/estimator.md)
int calibrate(const Args& args) {
  args.choice("backend", "sim", {"sim"});
  const auto seed = static_cast<std::uint64_t>(args.integer("seed", 1, 0, 1LL << 62));
  const std::string out = args.str("calibrate", "");
  check_report_path(args);
  SimFiles files = load_sim_files(args);
  const RobotDescription& robot = files.robot;
  auto model = files.model;
  sim::SimConfig cfg = files.cfg;
  Gait gait = files.gait;
  EstimatorConfig ecfg =
      EstimatorConfig::load(args.str("estimator", EstimatorConfig::default_path()));
  sim::SimBackend backend(robot, model, cfg, seed, sim::Clock::kLockstep);
  if (backend.configure() != Result::kOk) throw std::runtime_error(backend.last_error());
  sim::SimCalibrationOptions co;
  co.seed = seed;
  co.standing = gait.postures[0];
  if (!args.flag("quiet"))
    std::cerr << "resident: calibrating the IMU (gyro standing still, then five postures)"
              << std::endl;
  sim::SimCalibrationResult r = sim::calibrate_imu(backend, robot, ecfg.calibration, co);
  nlohmann::json report = {{"command", "calibrate"},
                           {"ok", r.ok},
                           {"seed", seed},
                           {"sim_time_s", r.sim_time_s},
                           {"calibration_file", out}};
  if (!r.ok) {
    report["error"] = r.message;
    emit_report(report, args);
    std::cerr << "resident: calibration failed: " << r.message << std::endl;
    return 1;
  }
  r.calibration.save(out);
  report["calibration"] = r.calibration.to_json();
  if (!args.flag("quiet"))
    std::cerr << "resident: calibration saved to " << out << " (load it with --calibration)"
              << std::endl;
  emit_report(report, args);
  return 0;
}

std::atomic<bool> g_stop{false};
extern "C" void on_signal(int) { g_stop = true; }

// --foxglove PORT: the Foxglove WebSocket server beside the protocol's (null without it)
// (`truth`: the backend's frames carry the simulator's ground truth)
std::unique_ptr<net::FoxgloveServer> foxglove_server(const Args& args,
                                                     const RobotDescription& robot, bool truth) {
  for (const char* o : {"foxglove-listen", "foxglove-port-file"})
    if (args.has(o) && !args.has("foxglove"))
      throw UsageError(std::string("--") + o + ": only with --foxglove");
  if (!args.has("foxglove")) return nullptr;
  net::FoxgloveConfig cfg;
  cfg.port = static_cast<std::uint16_t>(args.integer("foxglove", 8765, 0, 65535));
  cfg.address = args.str("foxglove-listen", "127.0.0.1");
  // the links and their frames: the MJCF's (sim/robot_tree_mjcf.h), also for the real robot
  const auto model =
      sim::RobotModel::load(args.str("model", sim::RobotModel::default_path()), robot);
  FoxgloveFeed feed =
      foxglove_feed(robot, std::make_shared<const RobotTree>(sim::robot_tree(*model)), truth);
  try {
    return std::make_unique<net::FoxgloveServer>(cfg, std::move(feed.channels),
                                                 std::move(feed.encode));
  } catch (const std::invalid_argument& e) {
    throw UsageError(e.what());
  }
}

// start it (a bad address or a port in use is bad input) and write its port file
void start_foxglove(net::FoxgloveServer* fox, const Args& args) {
  if (!fox) return;
  try {
    fox->start();
  } catch (const std::runtime_error& e) {
    throw UsageError(e.what());
  }
  if (args.has("foxglove-port-file")) {
    std::ofstream pf(args.str("foxglove-port-file", ""));
    pf << fox->port() << "\n";
  }
}

// the server's start: an address it refuses to serve plainly is bad input
void start_server(net::Server& server) {
  try {
    server.start();
  } catch (const std::invalid_argument& e) {
    throw UsageError(std::string("--listen: ") + e.what());
  }
}

// how the server's connections travel, for its start line
std::string transport_text(const net::ServerConfig& c) {
  switch (c.tls) {
    case net::TlsMode::kOn:
      return "TLS 1.3 on every connection";
    case net::TlsMode::kOff:
      return c.insecure ? "INSECURE: no TLS, not even off loopback" : "no TLS";
    case net::TlsMode::kAuto:
      break;
  }
  return "TLS 1.3 off loopback, plain on loopback";
}

nlohmann::json foxglove_report(const net::FoxgloveServer& fox) {
  const auto& fs = fox.stats();
  return {{"port", fox.port()},
          {"connections", fs.connections.load()},
          {"messages_sent", fs.messages_sent.load()},
          {"messages_dropped", fs.messages_dropped.load()},
          {"snapshots_dropped", fs.snapshots_dropped.load()},
          {"bad_requests", fs.bad_requests.load()}};
}

int serve(const Args& args) {
  args.choice("backend", "sim", {"sim"});
  const auto seed = static_cast<std::uint64_t>(args.integer("seed", 1, 0, 1LL << 62));
  const bool lockstep = args.flag("lockstep");
  const double duration = args.number("duration", 0.0, 0.0, 1e6);
  check_report_path(args);
  net::ServerConfig scfg = server_config(args, lockstep);
  RealtimeSetup rt(args, lockstep);
  SimFiles files = load_sim_files(args);
  const RobotDescription& robot = files.robot;
  std::unique_ptr<net::FoxgloveServer> fox = foxglove_server(args, robot, true);
  auto model = files.model;
  sim::SimConfig cfg = files.cfg;
  Gait gait = files.gait;
  sim::SimBackend backend(robot, model, cfg, seed,
                          lockstep ? sim::Clock::kLockstep : sim::Clock::kRealTime);
  backend.set_standing_posture(gait.postures[0]);
  if (backend.configure() != Result::kOk) throw std::runtime_error(backend.last_error());
  // --as-hardware: no simulator controls and no ground truth for any client; the operator's
  // hands (SIGUSR1) stand the robot up
  const bool as_hardware = args.flag("as-hardware");
  sim::HardwareLikeBackend hardware_like(backend);
  RobotBackend& driven = as_hardware ? static_cast<RobotBackend&>(hardware_like) : backend;
  scfg.backend = driven.name();
  OperatorHands hands(as_hardware ? &hardware_like : nullptr, seed, args.flag("quiet"));
  ResidentLoop loop(driven, robot, gait, SupervisorConfig{}, lockstep);
  EstimatorConfig ecfg =
      EstimatorConfig::load(args.str("estimator", EstimatorConfig::default_path()));
  // the IMU calibration file: loaded at start if it exists, rewritten (atomically, off the loop
  // thread) by every successful calibrate-mode run
  const std::string cal_path = args.str("calibration", ImuCalibration::default_path());
  ImuCalibration cal;
  if (std::ifstream(cal_path).good()) {
    cal = ImuCalibration::load(cal_path);
    if (!args.flag("quiet")) std::cerr << "resident: IMU calibration from " << cal_path << "\n";
  } else if (!args.flag("quiet")) {
    std::cerr << "resident: no IMU calibration in " << cal_path << " yet (calibrate mode)\n";
  }
  loop.enable_estimator(ecfg, cal);
  CalibrationSaver cal_saver(cal_path, [&loop, &args](bool, const std::string& msg) {
    if (!args.flag("quiet")) std::cerr << "resident: " << msg << std::endl;
    loop.note_calibration(msg);
  });
  loop.set_calibration_handler([&cal_saver](const ImuCalibration& c) { cal_saver.save(c); });
  rt.install(loop, scfg);
  net::Server server(scfg, loop, robot);
  loop.set_publisher([&server, &fox](const LoopSnapshot& s) {
    server.publish(s);
    if (fox) fox->publish(s);
  });
  start_server(server);
  if (args.has("port-file")) {
    std::ofstream pf(args.str("port-file", ""));
    pf << server.port() << "\n";
  }
  start_foxglove(fox.get(), args);
  std::signal(SIGINT, on_signal);
  std::signal(SIGTERM, on_signal);
  if (loop.start() != Result::kOk) throw std::runtime_error(backend.last_error());
  if (!args.flag("quiet"))
    std::cerr << "resident: " << driven.name() << " backend" << (lockstep ? " (lockstep)" : "")
              << ", serving on " << scfg.address << ":" << server.port() << " ("
              << transport_text(scfg) << ")\n"
              << "resident: " << rt.summary() << std::endl;
  const auto wall0 = std::chrono::steady_clock::now();
  while (!g_stop) {
    std::this_thread::sleep_for(std::chrono::milliseconds(20));
    hands.poll(loop);
    if (!loop.failure().empty() && !lockstep) break;
    if (duration > 0 && !lockstep &&
        static_cast<double>(loop.cycles()) * kControlPeriod >= duration)
      break;
    if (duration > 0 && lockstep &&
        std::chrono::steady_clock::now() - wall0 > std::chrono::duration<double>(duration))
      break;
  }
  server.stop();
  if (fox) fox->stop();
  loop.stop();
  const auto& st = server.stats();
  nlohmann::json report = {{"command", "serve"},
                           {"backend", driven.name()},
                           {"operator_actions", hands.actions()},
                           {"lockstep", lockstep},
                           {"port", server.port()},
                           {"control_cycles", loop.cycles()},
                           {"overruns", loop.overruns() + backend.overruns()},
                           {"connections", st.connections.load()},
                           {"auth_failures", st.auth_failures.load()},
                           {"bad_frames", st.bad_frames.load()},
                           {"bad_messages", st.bad_messages.load()},
                           {"frames_sent", st.frames_sent.load()},
                           {"frames_dropped", st.frames_dropped.load()},
                           {"tls_connections", st.tls_connections.load()},
                           {"tls_failures", st.tls_failures.load()},
                           {"ok", loop.failure().empty()}};
  if (fox) report["foxglove"] = foxglove_report(*fox);
  if (!loop.failure().empty()) report["error"] = loop.failure();
  if (!args.flag("quiet"))
    std::cerr << "resident: stopped after " << loop.cycles() << " control cycles" << std::endl;
  emit_report(report, args);
  return loop.failure().empty() ? 0 : 1;
}
// --- the real robot (--backend dynamixel, docs/hardware.md) ---
hw::HardwareConfig load_hw_config(const Args& args, const RobotDescription& robot) {
  hw::HardwareConfig hc =
      hw::HardwareConfig::load(args.str("hw-config", hw::HardwareConfig::default_path()));
  hc.check(robot);
  return hc;
}

// --scan: what answers on each bus, like dxl_monitor
int dynamixel_scan(const Args& args) {
  RobotDescription robot =
      RobotDescription::load(args.str("robot", RobotDescription::default_path()));
  hw::HardwareConfig hc = load_hw_config(args, robot);
  const std::string only = args.str("bus", "");
  if (args.has("bus") && only.empty()) throw UsageError("--bus: expected a serial device");
  check_report_path(args);
  hw::ScanResult r = hw::scan(hc, robot, only);
  if (!r.bus_errors.empty() && r.found.empty()) throw UsageError(r.bus_errors.front());
  for (const auto& e : r.bus_errors) std::cerr << "scan: " << e << std::endl;
  std::fprintf(stderr, "%-4s %-14s %4s %6s %4s %6s %5s  %s\n", "bus", "device", "ID", "model", "fw",
               "volts", "temp", "joint");
  for (const auto& e : r.found)
    std::fprintf(stderr, "%-4d %-14s %4d %6d %4d %6.1f %5d  %s%s\n", e.bus, e.device.c_str(), e.id,
                 e.model, e.firmware, e.voltage, e.temperature, e.joint.c_str(),
                 e.wrong_bus ? (" WRONG BUS: the robot description puts it on bus " +
                                std::to_string(e.expected_bus))
                                   .c_str()
                             : "");
  std::cerr << "scan: " << r.found.size() << " servos in " << r.seconds << " s";
  if (!r.missing_ids.empty()) {
    std::cerr << "; missing IDs:";
    for (int id : r.missing_ids) std::cerr << " " << id;
  }
  std::cerr << std::endl;
  emit_report(hw::to_json(r), args);
  return 0;
}

int dynamixel_main(const Args& args) {
  // the simulator's options mean nothing on the real robot
  for (const char* o : {"lockstep", "ins-report", "calibrate", "sim-config", "model", "seed",
                        "describe", "urdf", "as-hardware"})
    if (args.has(o) || args.flag(o))
      throw UsageError(std::string("--") + o + ": not available with --backend dynamixel");
  if (args.has("mode"))
    throw UsageError("--mode: not available with --backend dynamixel (serve it, or --scan)");
  if (args.flag("scan")) return dynamixel_scan(args);
  if (args.has("bus")) throw UsageError("--bus: only with --scan");
  const double duration = args.number("duration", 0.0, 0.0, 1e6);
  check_report_path(args);
  net::ServerConfig scfg = server_config(args, false);
  RealtimeSetup rt(args, false);
  RobotDescription robot =
      RobotDescription::load(args.str("robot", RobotDescription::default_path()));
  std::unique_ptr<net::FoxgloveServer> fox = foxglove_server(args, robot, false);
  Gait gait = Gait::load(args.str("gait", Gait::default_path()), robot);
  EstimatorConfig ecfg =
      EstimatorConfig::load(args.str("estimator", EstimatorConfig::default_path()));
  ImuCalibration cal;
  if (args.has("calibration")) cal = ImuCalibration::load(args.str("calibration", ""));
  // config errors (the file, a missing device, the IMU/GPIO files) throw ConfigError: exit 2
  hw::DynamixelBackend backend(robot, load_hw_config(args, robot));
  if (backend.configure() != Result::kOk) throw std::runtime_error(backend.last_error());
  ResidentLoop loop(backend, robot, gait, SupervisorConfig{}, false);
  // a person's hands stand the real robot up: SIGUSR1 (the sim's operator channel) is ignored
  // here rather than ending the resident
  OperatorHands hands(nullptr, 0, true);
  loop.enable_estimator(ecfg, cal);
  rt.install(loop, scfg);
  net::Server server(scfg, loop, robot);
  loop.set_publisher([&server, &fox](const LoopSnapshot& s) {
    server.publish(s);
    if (fox) fox->publish(s);
  });
  start_server(server);
  if (args.has("port-file")) {
    std::ofstream pf(args.str("port-file", ""));
    pf << server.port() << "\n";
  }
  start_foxglove(fox.get(), args);
  std::signal(SIGINT, on_signal);
  std::signal(SIGTERM, on_signal);
  if (loop.start() != Result::kOk) {
    server.stop();
    throw std::runtime_error(backend.last_error());
  }
  if (!args.flag("quiet"))
    std::cerr << "resident: dynamixel backend on " << backend.config().buses.size()
              << " buses, serving on " << scfg.address << ":" << server.port() << " ("
              << transport_text(scfg) << ")\n"
              << "resident: " << rt.summary() << std::endl;
  // the buses' health on the terminal: every 10 s and at the end (the app shows it live)
  auto print_health = [&backend, &args] {
    if (args.flag("quiet")) return;
    for (const std::string& l : backend.health_summary()) std::cerr << "resident: " << l << "\n";
    std::cerr << std::flush;
  };
  std::string last_fault;
  auto next_health = std::chrono::steady_clock::now() + std::chrono::seconds(10);
  while (!g_stop) {
    std::this_thread::sleep_for(std::chrono::milliseconds(20));
    const std::string f = backend.fault();
    if (f != last_fault && !f.empty()) std::cerr << "resident: FAULT: " << f << std::endl;
    last_fault = f;
    if (std::chrono::steady_clock::now() >= next_health) {
      print_health();
      next_health += std::chrono::seconds(10);
    }
    if (!loop.failure().empty()) break;
    if (duration > 0 && static_cast<double>(loop.cycles()) * kControlPeriod >= duration) break;
  }
  server.stop();
  if (fox) fox->stop();
  loop.stop();
  const auto& st = server.stats();
  nlohmann::json report = {{"command", "serve"},
                           {"backend", "dynamixel"},
                           {"lockstep", false},
                           {"port", server.port()},
                           {"control_cycles", loop.cycles()},
                           {"overruns", loop.overruns() + backend.overruns()},
                           {"connections", st.connections.load()},
                           {"frames_sent", st.frames_sent.load()},
                           {"frames_dropped", st.frames_dropped.load()},
                           {"bad_frames", st.bad_frames.load()},
                           {"tls_connections", st.tls_connections.load()},
                           {"tls_failures", st.tls_failures.load()},
                           {"hardware", backend.stats_json()},
                           {"ok", loop.failure().empty() && !backend.faulted()}};
  if (fox) report["foxglove"] = foxglove_report(*fox);
  if (!loop.failure().empty())
    report["error"] = loop.failure();
  else if (backend.faulted())
    report["error"] = backend.fault();
  print_health();
  if (!args.flag("quiet"))
    std::cerr << "resident: stopped after " << loop.cycles() << " control cycles" << std::endl;
  emit_report(report, args);
  return report["ok"].get<bool>() ? 0 : 1;
}
}  // namespace

int main(int argc, char** argv) {
  try {
    Args args(argc, argv,
              {"describe", "json", "help", "lockstep", "quiet", "scan", "insecure", "as-hardware"},
              {"robot",
               "model",
               "report",
               "backend",
               "mode",
               "duration",
               "seed",
               "gait",
               "sim-config",
               "listen",
               "port",
               "port-file",
               "key",
               "estimator",
               "calibration",
               "ins-report",
               "calibrate",
               "bus",
               "hw-config",
               "urdf",
               "foxglove",
               "foxglove-listen",
               "foxglove-port-file",
               "tls",
               "rt-priority",
               "rt-cpu"});
    if (args.flag("help")) {
      std::cout << kUsage;
      return 0;
    }
    if (!args.positional().empty())
      throw UsageError("unexpected argument '" + args.positional().front() + "'");
    if (args.has("foxglove") &&
        (args.flag("describe") || args.flag("scan") || args.has("calibrate") || args.has("mode")))
      throw UsageError(
          "--foxglove: only when serving (not with --mode, --describe, --calibrate, --scan)");
    for (const char* o : {"tls", "insecure", "rt-priority", "rt-cpu", "as-hardware"})
      if ((args.has(o) || args.flag(o)) &&
          (args.flag("describe") || args.flag("scan") || args.has("calibrate") || args.has("mode")))
        throw UsageError(std::string("--") + o + ": only when serving");
    if (args.choice("backend", "sim", {"sim", "dynamixel"}) == "dynamixel")
      return dynamixel_main(args);
    for (const char* o : {"scan", "bus", "hw-config"})
      if (args.has(o) || args.flag(o))
        throw UsageError(std::string("--") + o + ": needs --backend dynamixel");
    if (args.flag("describe")) return describe(args);
    if (args.has("urdf")) throw UsageError("--urdf: only with --describe");
    if (args.has("calibrate")) return calibrate(args);
    if (args.has("mode")) return run(args);
    return serve(args);
  } catch (const UsageError& e) {
    std::cerr << "bipedlab-resident: " << e.what() << std::endl;
    return kExitBadInput;
  } catch (const ConfigError& e) {
    std::cerr << "bipedlab-resident: " << e.what() << std::endl;
    return kExitBadInput;
  } catch (const std::exception& e) {
    std::cerr << "bipedlab-resident: " << e.what() << std::endl;
    return 1;
  }
}
