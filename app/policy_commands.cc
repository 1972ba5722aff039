// the headless commands of the inverse-prediction stage: fit-ip and walk (app/policy_commands.h)
#include "app/policy_commands.h"

#include <sys/stat.h>
#include <unistd.h>

#include <cmath>
#include <fstream>
#include <iostream>
#include <memory>

#include "core/config.h"
#include "jobs/embedded_robot.h"
#include "jobs/evaluate.h"
#include "jobs/experiment.h"
#include "jobs/experiment_output.h"
#include "jobs/experiment_store.h"
#include "jobs/learned_policy.h"
#include "jobs/open_robot.h"
#include "jobs/policy_jobs.h"
#include "jobs/recording_link.h"
#include "net/auth.h"
#include "sim/sim_config.h"
#include "ui/plot_png.h"

namespace bipedlab {

namespace {

bool file_exists(const std::string& p) {
  struct stat st {};
  return ::stat(p.c_str(), &st) == 0;
}

void make_dir(const std::string& dir) {
  std::string why;
  if (!make_run_dir(dir, &why)) throw UsageError("--out: " + why);
}

StateSet state_arg(const Args& args) {
  StateSet s = StateSet::kReduced;
  parse_state_set(args.choice("state", "reduced", {"reduced", "full"}), s);
  return s;
}

void progress_line(const Args& args, const std::string& line) {
  if (!args.flag("quiet")) std::cerr << "bipedlab: " << line << std::endl;
}

void write_plot(const PlotSpec& spec, const std::string& path, const Args& args) {
  std::string why;
  if (!ui::save_plot_png(spec, path, &why))
    std::cerr << "bipedlab: " << why << std::endl;
  else
    progress_line(args, "wrote " + path);
}

}  // namespace

net::TlsMode tls_arg(const Args& args) {
  const std::string t = args.choice("tls", "auto", {"auto", "on", "off"});
  return t == "on" ? net::TlsMode::kOn : t == "off" ? net::TlsMode::kOff : net::TlsMode::kAuto;
}

std::string load_key_arg(const Args& args) {
  try {
    if (args.has("key")) return net::load_key(args.str("key", ""));
    return net::load_or_create_key(net::default_key_path());
  } catch (const std::exception& e) {
    throw UsageError(std::string("--key: ") + e.what());
  }
}

std::string estimator_arg(const Args& args) {
  if (!args.has("estimator")) return "";
  if (args.has("connect"))
    throw UsageError(
        "--estimator: only for the embedded robot (a resident reads its own: bipedlab-resident "
        "--estimator FILE)");
  return resolve_estimator_path(args.str("estimator", ""), "");
}

nlohmann::json sim_overlay_arg(const Args& args) {
  if (!args.has("sim-config")) return nlohmann::json::object();
  const std::string path = args.str("sim-config", "");
  const nlohmann::json j = ConfigNode::load_file(path).json();
  sim::SimConfig::load(sim::SimConfig::default_path(), j);  // ConfigError: exit 2
  return j;
}

namespace {
// the embedded robot's estimator config, as replay-estimator names it (a resident's is its own)
void add_estimator_config(nlohmann::json& report, const Args& args) {
  if (!args.has("connect")) report["estimator_config"] = estimator_config_of(estimator_arg(args));
}
}  // namespace

RobotSession::RobotSession(const Args& args, std::uint64_t seed, bool truth,
                           const std::string& program, bool calibrate_embedded,
                           const std::string* estimator, const nlohmann::json* estimator_json)
    : robot(RobotDescription::load(RobotDescription::default_path())),
      gait(Gait::load(args.str("gait", Gait::default_path()), robot)) {
  if (args.has("connect") && args.flag("realtime"))
    throw UsageError("--realtime: only for the embedded robot (a resident keeps its own time)");
  spec.connect = args.str("connect", "");
  spec.key = load_key_arg(args);
  spec.tls = tls_arg(args);
  spec.ground_truth = truth;
  // --realtime: the embedded robot keeps its own 100 Hz clock (the experiment's learner then
  // runs its optimisation thread beside the control loop)
  spec.lockstep = !args.flag("realtime");
  spec.seed = seed;
  if (args.has("connect") && args.has("sim-config"))
    throw UsageError(
        "--sim-config: only for the embedded robot (a resident takes its own: bipedlab-resident "
        "--sim-config FILE)");
  spec.sim_overlay = sim_overlay_arg(args);
  spec.estimator = estimator ? *estimator : estimator_arg(args);
  // an experiment config's estimator is the embedded robot's: say so rather than ignore it
  if (!spec.connect.empty() && !spec.estimator.empty())
    std::cerr << "bipedlab: warning: the config's estimator " << spec.estimator
              << " is not used: the resident at --connect runs its own (bipedlab-resident "
                 "--estimator FILE)"
              << std::endl;
  if (!spec.connect.empty()) spec.estimator.clear();
  if (estimator_json && spec.connect.empty()) spec.estimator_json = *estimator_json;
  RobotHandle h = start_robot(spec);
  open_link(h, spec);  // calibrated below, into the recording
  embedded = std::move(h.embedded);
  link = std::move(h.link);
  if (args.has("record")) {
    const std::string path = args.str("record", "");
    if (path.empty()) throw UsageError("--record: expected a log file name");
    rec::SessionInfo si = rec::SessionInfo::for_robot(robot, program);
    si.source = embedded ? "embedded simulated robot" : spec.connect;
    si.meta = {{"seed", seed}, {"command", program}};
    try {
      recorder = std::make_unique<rec::SessionRecorder>(path, si);
    } catch (const rec::LogError& e) {
      throw UsageError(std::string("--record: ") + e.what());
    }
    recorder->writer().on_error(
        [](const std::string& e) { std::cerr << "bipedlab: record: " << e << std::endl; });
    link = std::make_unique<RecordingLink>(std::move(link), *recorder);
  }
  if (!link->sim_resets()) add_operator(args);
  if (embedded && calibrate_embedded) {
    std::string text, why;
    if (!calibrate_imu(*link, seed, &text, &why))
      throw std::runtime_error("the embedded robot's IMU calibration failed: " + why);
    if (!args.flag("quiet")) std::cerr << "bipedlab: " << text << std::endl;
  }
}

void RobotSession::add_operator(const Args& args) {
  std::unique_ptr<Operator> op;
  if (args.has("operator-command"))
    op = command_operator(args.str("operator-command", ""));
  else if (::isatty(0))
    op = terminal_operator(std::cin, std::cerr);
  else
    throw UsageError(
        "the robot at --connect has no simulator resets: an operator stands it up before each "
        "episode and after each fall — run on a terminal or give --operator-command CMD "
        "(docs/operator.md)");
  OperatedLink::Note note;
  if (recorder) note = [r = recorder.get()](const std::string& text) { r->note(text); };
  auto ol = std::make_unique<OperatedLink>(std::move(link), std::move(op), UprightConfig{},
                                           std::move(note));
  operated = ol.get();
  link = std::move(ol);
}

bool RobotSession::finish_recording() {
  if (!recorder) return true;
  if (!recorder->close()) {
    std::cerr << "bipedlab: record: " << recorder->error() << std::endl;
    return false;
  }
  return true;
}

RobotSession::~RobotSession() {
  link.reset();  // the recording link first, then the recorder it writes to
}

int cmd_fit_ip(const Args& args) {
  const std::string out = args.str("out", "");
  if (out.empty()) throw UsageError("fit-ip: --out DIR is required");
  const auto seed = std::uint64_t(args.integer("seed", 1, 0, 1LL << 62));
  RecordConfig rc;
  rc.cycles = args.number("cycles", 3.0, 1.0, 50.0);
  rc.runs = int(args.integer("runs", 3, 1, 100));
  rc.state = state_arg(args);
  rc.seed = seed;
  FitConfig fc;
  fc.hidden = int(args.integer("hidden", 100, 1, 10000));
  fc.horizon = int(args.integer("horizon", 2, 1, 100));
  fc.augment = int(args.integer("augment", 4, 0, 100));
  fc.noise = args.number("noise", 0.1, 0.0, 10.0);
  fc.train.method = args.choice("method", "rprop", {"rprop", "adam"});
  fc.train.mse_target = args.number("mse", 1.0, 0.0, 1e6);
  fc.train.max_epochs = int(args.integer("max-epochs", 20000, 1, 100000000));
  fc.train.max_seconds = args.number("max-seconds", 600.0, 0.1, 86400.0);
  fc.train.seed = seed;
  fc.train.adam_lr = args.number("lr", 1e-3, 1e-9, 10.0);
  fc.pd.kp = args.number("kp", 0.0, 0.0, 1e6);
  fc.pd.kv = args.number("kv", 0.0, 0.0, 1e4);
  InverseDataset data;
  std::unique_ptr<RobotSession> session;
  const RobotDescription robot = RobotDescription::load(RobotDescription::default_path());
  if (args.has("dataset")) {
    data = InverseDataset::load(args.str("dataset", ""));  // ConfigError: exit 2
    if (args.has("state") && data.state != rc.state)
      throw UsageError("--state " + std::string(state_set_name(rc.state)) +
                       ": the dataset holds a " + state_set_name(data.state) + " state");
  }
  make_dir(out);
  if (!args.has("dataset")) {
    session = std::make_unique<RobotSession>(args, seed, true, "bipedlab fit-ip");
    progress_line(args, "recording " + std::to_string(rc.runs) + " run(s) of " +
                            std::to_string(rc.cycles) + " cycles of the initial gait");
    RecordResult rr = record_gait(*session->link, robot, session->gait, rc,
                                  [&](const std::string& l) { progress_line(args, l); });
    if (!rr.ok) {
      std::cerr << "bipedlab: " << rr.error << std::endl;
      return 1;
    }
    data = std::move(rr.data);
    data.save(out + "/dataset.json", robot);
    progress_line(args,
                  "wrote " + out + "/dataset.json (" + std::to_string(data.size()) + " samples)");
  }
  progress_line(args, "training " + std::string(fc.train.method) + " to MSE < " +
                          std::to_string(fc.train.mse_target) + " servo units²");
  FitResult fr = fit_inverse_policy(data, robot, fc, [&](int epoch, double mse) {
    if (epoch % 500 == 0)
      progress_line(args, "epoch " + std::to_string(epoch) + " MSE " + std::to_string(mse));
    return true;
  });
  nlohmann::json report = {{"command", "fit-ip"},
                           {"out", out},
                           {"seed", seed},
                           {"state", state_set_name(data.state)},
                           {"samples", data.size()},
                           {"method", fc.train.method},
                           {"hidden", fc.hidden},
                           {"horizon_steps", fc.horizon},
                           {"mse_target", fc.train.mse_target}};
  add_estimator_config(report, args);
  if (!fr.ok) {
    report["error"] = fr.error;
    emit_report(report, args);
    std::cerr << "bipedlab: " << fr.error << " (no policy written)" << std::endl;
    return 1;
  }
  report["train_seconds"] = fr.train.seconds;
  report["seconds_to_target"] = fr.train.seconds_to_target;
  report["mse"] = fr.train.mse;
  report["epochs"] = fr.train.epochs;
  report["reached_target"] = fr.train.reached_target;
  // a policy that did not reach the target never replaces a policy already in DIR
  std::string policy_path = out + "/policy.json";
  if (!fr.train.reached_target && file_exists(policy_path))
    policy_path = out + "/policy.unconverged.json";
  fr.policy.save(policy_path);
  report["policy"] = policy_path;
  {
    std::ofstream f(out + "/mse.csv");
    f << "epoch,mse_servo_units2\n";
    for (const auto& [e, m] : fr.train.curve) f << e << "," << m << "\n";
  }
  PcaResult pca = pca_of(data);
  {
    std::ofstream f(out + "/pca.csv");
    f << "time_s,state_pc1,state_pc2,action_pc1\n";
    for (Eigen::Index i = 0; i < pca.action_pc.size(); ++i)
      f << data.time[size_t(i)] << "," << pca.state_pc(i, 0) << "," << pca.state_pc(i, 1) << ","
        << pca.action_pc[i] << "\n";
  }
  report["pca_state_variance_2pc"] = pca.state_var2;
  report["pca_action_variance_1pc"] = pca.action_var1;
  PlotSpec mse{"Inverse-prediction fit: MSE vs epoch", "epoch", "MSE (servo units²)", {}, true};
  PlotSeries ms{"MSE", {}, {}, {}, PlotSeries::Style::kLine};
  for (const auto& [e, m] : fr.train.curve) {
    ms.x.push_back(e);
    ms.y.push_back(std::max(m, 1e-6));
  }
  mse.series.push_back(ms);
  write_plot(mse, out + "/mse.png", args);
  write_plot(pca_state_plot(pca), out + "/pca.png", args);
  write_plot(pca_action_plot(pca), out + "/pca_action.png", args);
  std::ofstream(out + "/fit.json") << report.dump(2) << "\n";
  progress_line(args, "MSE " + std::to_string(fr.train.mse) + " after " +
                          std::to_string(fr.train.epochs) + " epochs in " +
                          std::to_string(fr.train.seconds) + " s; policy " + policy_path);
  emit_report(report, args);
  return 0;
}

// the report of several walks: the speeds are the means over the walks (sd: the speed's sample
// standard deviation), the time, distance and falls summed; walks[] holds each walk with its seed
// and the rest of its figures (heading change, command gap, fall events); a failed walk's error
static nlohmann::json walks_summary(const std::vector<WalkResult>& walks, std::uint64_t seed) {
  nlohmann::json list = nlohmann::json::array();
  std::vector<double> speed, estimate;
  double duration = 0.0, distance = 0.0;
  int falls = 0;
  for (std::size_t k = 0; k < walks.size(); ++k) {
    const WalkResult& w = walks[k];
    nlohmann::json j = w.to_json();
    j["seed"] = run_seed(seed, int(k));
    list.push_back(j);
    speed.push_back(w.speed_cm_s);
    estimate.push_back(w.speed_estimate_cm_s);
    duration += w.duration_s;
    distance += w.distance_m;
    falls += w.falls;
  }
  const MeanSd v = mean_sd(speed);
  nlohmann::json j = {{"duration_s", duration},
                      {"distance_m", distance},
                      {"speed_cm_s", v.mean},
                      {"speed_sd_cm_s", v.sd},
                      {"speed_estimate_cm_s", mean_sd(estimate).mean},
                      {"speed_source", walks.front().speed_source},
                      {"falls", falls},
                      {"walks", list}};
  if (!walks.back().error.empty()) j["error"] = walks.back().error;
  return j;
}

PolicyEstimator policy_estimator(const Args& args, const LearnedPolicy& lp) {
  const std::string given = estimator_arg(args);  // refused with --connect
  if (lp.estimator.is_null()) return {given, nullptr};
  const std::string own = lp.estimator["file"].get<std::string>();
  if (!given.empty() && ConfigNode::load_file(given).json() != lp.estimator["config"]) {
    if (!args.flag("override-estimator"))
      throw UsageError("--estimator " + given + ": the policy learned with another estimator (" +
                       own +
                       "), which it walks with by default; --override-estimator walks it "
                       "with " +
                       given + " anyway");
    return {given, nullptr};
  }
  return {given.empty() ? own : given, lp.estimator["config"]};
}

namespace {
// the subject of an evaluation from --policy FILE or --gait-mode
EvalSubject eval_subject(const Args& args) {
  EvalSubject e;
  e.gait_mode = args.flag("gait-mode");
  if (e.gait_mode == args.has("policy"))
    throw UsageError("evaluate: give --policy FILE or --gait-mode (the initial gait)");
  if (e.gait_mode) {
    e.estimator = estimator_arg(args);
    return e;
  }
  e = policy_subject(args.str("policy", ""));  // ConfigError: exit 2
  const PolicyEstimator est = policy_estimator(args, e.policy);
  e.estimator = est.file;
  e.estimator_json = est.config;
  return e;
}

// DIR/evaluation.json, evaluation.csv (a row per condition and length) and evaluation.png
void write_evaluation(const std::string& dir, const nlohmann::json& report, const Args& args) {
  make_dir(dir);
  write_file_atomic(dir + "/evaluation.json", report.dump(2) + "\n");
  std::string csv =
      "condition,duration_s,walks,speed_cm_s,speed_se_cm_s,falls,falls_per_hour,"
      "share_without_fall,first_fall_s,heading_drift_deg_min,lateral_drift_cm_min,"
      "cost_of_transport,speed_until_fall_cm_s\n";
  auto num = [](const nlohmann::json& v) { return v.is_null() ? std::string() : v.dump(); };
  for (const nlohmann::json& c : report["conditions"])
    for (const nlohmann::json& l : c["lengths"])
      csv += c["name"].get<std::string>() + "," + num(l["duration_s"]) + "," + num(l["walks"]) +
             "," + num(l["speed_cm_s"]) + "," + num(l["speed_se_cm_s"]) + "," + num(l["falls"]) +
             "," + num(l["falls_per_hour"]) + "," + num(l["share_without_fall"]) + "," +
             num(l["first_fall_s"]) + "," + num(l["heading_drift_deg_min"]) + "," +
             num(l["lateral_drift_cm_min"]) + "," + num(l["cost_of_transport"]) + "," +
             num(l["speed_until_fall_cm_s"]) + "\n";
  write_file_atomic(dir + "/evaluation.csv", csv);
  const nlohmann::json* base = report.contains("baseline") ? &report["baseline"] : nullptr;
  write_plot(evaluation_plot(report, base), dir + "/evaluation.png", args);
}
}  // namespace

int cmd_evaluate(const Args& args) {
  if (args.has("connect"))
    throw UsageError(
        "evaluate: only on embedded simulated robots (the suite changes their physics)");
  if (args.positional().size() > 1)
    throw UsageError("evaluate: unexpected argument '" + args.positional()[1] + "'");
  const EvalSubject subject = eval_subject(args);
  const EvalSuite suite = EvalSuite::load(args.str("suite", EvalSuite::default_path()));
  EvalOptions o;
  o.robots = int(args.integer("robots", suite.robots, 1, 1000));
  o.seed = std::uint64_t(args.integer("seed", (long long)suite.seed, 0, 1LL << 62));
  o.threads = int(args.integer("threads", 2, 1, 64));
  o.progress = [&](const std::string& l) { progress_line(args, l); };
  progress_line(args, "evaluate: " + subject.name + " on " + std::to_string(o.robots) +
                          " robots × " + std::to_string(suite.conditions.size()) +
                          " conditions of " + suite.origin + ", " + std::to_string(o.threads) +
                          " threads");
  const bool baseline = !subject.gait_mode && !args.flag("no-baseline");
  nlohmann::json report =
      baseline ? evaluate_with_baseline(subject, suite, o) : evaluate(subject, suite, o);
  if (!subject.gait_mode) report["policy"] = args.str("policy", "");
  report["estimator_config"] = estimator_config_of(subject.estimator);
  if (args.has("out")) write_evaluation(args.str("out", ""), report, args);
  const nlohmann::json& all = report["overall"];
  progress_line(args, "evaluated " + std::to_string(all["walks"].get<int>()) +
                          " walks: " + std::to_string(all["speed_cm_s"].get<double>()) + " cm/s, " +
                          std::to_string(all["falls_per_hour"].get<double>()) +
                          " falls per walking hour, " +
                          std::to_string(int(100 * all["share_without_fall"].get<double>())) +
                          " % of the walks without a fall");
  emit_report(report, args);
  return 0;
}

int cmd_walk(const Args& args) {
  const bool gait_only = args.flag("gait-mode");
  if (!gait_only && !args.has("policy"))
    throw UsageError("walk: --policy FILE is required (or --gait-mode for the initial gait)");
  LearnedPolicy lp;
  if (!gait_only) lp = LearnedPolicy::load(args.str("policy", ""));  // ConfigError: exit 2
  WalkConfig wc;
  wc.duration_s = args.number("duration", 60.0, 0.1, 86400.0);
  wc.seed = std::uint64_t(args.integer("seed", 1, 0, 1LL << 62));
  const int runs = int(args.integer("runs", 1, 1, 100));
  if (args.has("hold")) {
    wc.hold_body = args.str("hold", "");
    wc.hold_at_s = args.number("hold-at", 10.0, 0.0, wc.duration_s);
    wc.hold_s = args.number("hold-for", 1.0, 0.01, 60.0);
  }
  // a policy with a learned actor walks with the actor's mean added (no exploration noise), on
  // the estimator it learned with
  const ResidualFactory residual = lp.residuals();
  const PolicyEstimator est =
      gait_only ? PolicyEstimator{estimator_arg(args), nullptr} : policy_estimator(args, lp);
  RobotSession s(args, wc.seed, true, "bipedlab walk", true, &est.file,
                 est.config.is_null() ? nullptr : &est.config);
  if (!wc.hold_body.empty() && !(s.link->lockstep() && s.link->sim_resets()))
    throw UsageError("--hold: only on a simulated robot in lockstep (with simulator controls)");
  auto progress = [&](const std::string& l) { progress_line(args, l); };
  // --runs: walk k from the seed + k·2^32 (as an experiment's eval.runs); each walk also starts
  // from the estimator's state the walks before it left
  std::vector<WalkResult> walks;
  for (int k = 0; k < runs; ++k) {
    WalkConfig wk = wc;
    wk.seed = run_seed(wc.seed, k);
    walks.push_back(gait_only
                        ? walk_gait(*s.link, s.robot, s.gait, wk, progress)
                        : walk_policy(*s.link, s.robot, s.gait, lp.policy, wk, progress, residual));
    if (!walks.back().ok) break;
  }
  if (!s.finish_recording()) return 1;
  const WalkResult& r = walks.back();  // the last walk: the one that failed, if one did
  nlohmann::json report = runs == 1 ? r.to_json() : walks_summary(walks, wc.seed);
  report["runs"] = runs;
  report["command"] = "walk";
  if (s.operated) report["operator"] = operator_report(*s.operated);
  report["controller"] = gait_only ? "initial_gait" : lp.controller_name();
  if (!gait_only) report["policy"] = args.str("policy", "");
  report["seed"] = wc.seed;
  if (!args.has("connect")) report["estimator_config"] = estimator_config_of(est.file);
  progress_line(
      args, "walked " + std::to_string(report["duration_s"].get<double>()) + " s at " +
                std::to_string(report["speed_cm_s"].get<double>()) + " cm/s (" + r.speed_source +
                "), " + std::to_string(report["falls"].get<int>()) + " falls" +
                (runs > 1 ? " in " + std::to_string(walks.size()) + " walks" : std::string()));
  emit_report(report, args);
  if (!r.ok) {
    std::cerr << "bipedlab: " << r.error << std::endl;
    return 1;
  }
  return 0;
}

}  // namespace bipedlab

namespace bipedlab {

int cmd_experiment(const Args& args) {
  // --resume DIR: the interrupted run in DIR goes on (docs/experiment-db.md)
  const bool resuming = args.has("resume");
  // the least wall-clock seconds between checkpoints (0: after every episode); not part of the
  // run's config: it changes no result, and a resume may choose another
  const double checkpoint_every = args.number("checkpoint-every", 5.0, 0.0, 86400.0);
  const bool have_file = args.positional().size() >= 2;
  if (!have_file && !resuming)
    throw UsageError("experiment: expected a config FILE (or --resume DIR)");
  if (resuming && args.has("out"))
    throw UsageError("experiment: --resume DIR names the run's directory; no --out with it");
  if (resuming && args.flag("force")) throw UsageError("experiment: --force: not with --resume");
  const std::string out = resuming ? args.str("resume", "") : args.str("out", "");
  if (out.empty())
    throw UsageError(resuming ? "--resume: expected the run's directory"
                              : "experiment: --out DIR is required");
  ExperimentConfig cfg;
  nlohmann::json config_file;
  if (have_file) {
    cfg = ExperimentConfig::load(args.positional()[1]);  // ConfigError: exit 2
    config_file = ConfigNode::load_file(args.positional()[1]).json();
  }
  // a twin needs the embedded robot: refused before anything is written (a resumed run's stored
  // config below)
  auto refuse_twin_of_resident = [&] {
    if (cfg.tests_beside && args.has("connect")) throw UsageError(kNoTwinOfAResident);
  };
  refuse_twin_of_resident();
  if (args.has("seed")) {
    cfg.seed = std::uint64_t(args.integer("seed", 1, 0, 1LL << 62));
    cfg.record.seed = cfg.fit.train.seed = cfg.learner.seed = cfg.seed;
  }
  // --estimator overrides the config's; stored with the run (a resume compares it)
  const std::string given_estimator = estimator_arg(args);  // ConfigError: exit 2
  if (!given_estimator.empty()) cfg.estimator = given_estimator;
  const RobotDescription robot = RobotDescription::load(RobotDescription::default_path());
  std::unique_ptr<ExperimentStore> store;
  ResumePoint rp;
  if (resuming) {
    try {
      store = ExperimentStore::resume(out, have_file ? &cfg : nullptr,
                                      args.has("seed") ? (long long)cfg.seed : -1, robot, rp,
                                      have_file ? std::string() : given_estimator);
    } catch (const ResumeRefused& e) {
      throw UsageError(e.what());
    } catch (const db::DbError& e) {
      throw UsageError(std::string("--resume: ") + e.what());
    }
    for (const std::string& n : rp.notes) std::cerr << "bipedlab: resume: " << n << std::endl;
    cfg = rp.cfg;
    refuse_twin_of_resident();
    progress_line(args, rp.from_start ? "resume: no checkpoint yet, the run starts again"
                                      : "resume: from the checkpoint after episode " +
                                            std::to_string(rp.checkpoint.episode));
  } else {
    if (holds_previous_run(out) && !args.flag("force"))
      throw UsageError("experiment: " + out +
                       " holds a previous run (report.json); use --force to "
                       "overwrite it or choose another --out");
    if (file_exists(ExperimentStore::db_path(out)) && !args.flag("force"))
      throw UsageError("experiment: " + out +
                       " holds an interrupted run (experiment.db): --resume " + out +
                       " continues it, --force starts over");
    make_dir(out);
    ExperimentStore::remove(out);
    try {
      store = ExperimentStore::create(out, config_file, cfg, robot);
    } catch (const db::DbError& e) {
      throw std::runtime_error(e.what());
    }
  }
  // the experiment's own stage calibrates (once) when its config asks for it
  RobotSession s(args, cfg.seed, true, "bipedlab experiment", !cfg.calibrate, &cfg.estimator);
  if (s.operated) s.operated->set_getup(cfg.getup);
  ExperimentHooks hooks;
  hooks.progress = [&](const std::string& l) { progress_line(args, l); };
  if (s.recorder)
    hooks.episode = [&](const EpisodeRecord& e) { s.recorder->episode(episode_marker(e)); };
  // on the experiment's checkpoint writer thread (its report: checkpoint_wall_seconds, the
  // control path's wait, and checkpoint_writer_seconds)
  int checkpoints = 0;
  hooks.checkpoint = [&](const ExperimentCheckpoint& c, std::string* why) {
    ++checkpoints;
    return store->checkpoint(c, why);
  };
  hooks.checkpoint_every_s = checkpoint_every;
  if (resuming && !rp.from_start) hooks.resume = &rp.checkpoint;
  hooks.twin = [&s] { return open_twin(s.spec); };  // learn.tests_beside
  ExperimentResult r = run_experiment(*s.link, s.robot, s.gait, cfg, hooks);
  if (!s.finish_recording()) return 1;
  nlohmann::json report = r.report;
  report["command"] = "experiment";
  if (s.operated) report["operator"] = operator_report(*s.operated);
  if (!args.has("connect")) report["estimator_config"] = estimator_config_of(cfg.estimator);
  report["config"] = have_file ? args.positional()[1] : ExperimentStore::db_path(out);
  report["out"] = out;
  report["database"] = ExperimentStore::db_path(out);
  report["checkpoints"] = checkpoints;  // of this process (with --checkpoint-every: wall clock)
  try {
    report["resumed"] = store->resumed();  // the first episode of each resumed process
  } catch (const db::DbError& e) {
    std::cerr << "bipedlab: " << e.what() << std::endl;
  }
  auto finish_db = [&](bool ok) {
    try {
      store->finish(ok, report);
      return true;
    } catch (const db::DbError& e) {
      std::cerr << "bipedlab: " << e.what() << std::endl;
      return false;
    }
  };
  if (!r.ok) {
    report["error"] = r.error;
    finish_db(false);
    emit_report(report, args);
    std::cerr << "bipedlab: " << r.error << std::endl;
    return 1;
  }
  std::vector<std::string> problems;
  const PlotWriter png = [](const PlotSpec& spec, const std::string& path, std::string* why) {
    return ui::save_plot_png(spec, path, why);
  };
  for (const std::string& f : write_experiment_outputs(r, report, out, png, &problems))
    progress_line(args, "wrote " + f);
  for (const std::string& p : problems) std::cerr << "bipedlab: " << p << std::endl;
  progress_line(args, "initial " + std::to_string(r.report["speed_initial_cm_s"].get<double>()) +
                          " cm/s → optimized " +
                          std::to_string(r.report["speed_optimized_cm_s"].get<double>()) +
                          " cm/s (" + std::to_string(r.report["improvement_pct"].get<double>()) +
                          " %) after " + std::to_string(r.episodes.size()) + " episodes");
  // the run is finished in the database once its files are written
  if (!finish_db(true)) return 1;
  emit_report(report, args);
  return 0;
}

}  // namespace bipedlab
