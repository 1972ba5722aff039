// the sweep command and its pieces (jobs/sweep.h, docs/sweep.md)
#include "jobs/sweep.h"

#include <mpi.h>
#include <sys/stat.h>
#include <unistd.h>

#include <algorithm>
#include <cctype>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <fstream>
#include <iostream>
#include <map>
#include <memory>
#include <random>
#include <set>
#include <sstream>
#include <thread>

#include "core/config.h"
#include "core/gait.h"
#include "core/robot.h"
#include "db/experiment_db.h"
#include "jobs/control_link.h"
#include "jobs/embedded_robot.h"
#include "jobs/experiment_output.h"
#include "jobs/experiment_store.h"
#include "jobs/open_robot.h"
#include "jobs/policy_jobs.h"
#include "learn/inverse_policy.h"
#include "net/client.h"

namespace bipedlab {

namespace {

using json = nlohmann::json;

bool file_exists(const std::string& p) {
  struct stat st {};
  return ::stat(p.c_str(), &st) == 0;
}

std::string read_text(const std::string& path) {
  std::ifstream f(path, std::ios::binary);
  if (!f) throw ConfigError(path + ": cannot open the file");
  return std::string((std::istreambuf_iterator<char>(f)), std::istreambuf_iterator<char>());
}

// nlohmann keeps the last of repeated keys silently: find the first repeated key of any object
// ("" if none), with the key of the object it is in
std::string repeated_key(const std::string& text, std::string* where) {
  std::vector<std::set<std::string>> keys;
  std::vector<std::string> owner;  // the key each open object was found under
  std::string last_key, found;
  auto cb = [&](int, json::parse_event_t ev, json& parsed) {
    switch (ev) {
      case json::parse_event_t::object_start:
        keys.emplace_back();
        owner.push_back(last_key);
        last_key.clear();
        break;
      case json::parse_event_t::object_end:
        if (!keys.empty()) keys.pop_back();
        if (!owner.empty()) owner.pop_back();
        break;
      case json::parse_event_t::key:
        last_key = parsed.get<std::string>();
        if (!keys.empty() && !keys.back().insert(last_key).second && found.empty()) {
          found = last_key;
          if (where) *where = owner.empty() ? "" : owner.back();
        }
        break;
      default:
        break;
    }
    return true;
  };
  try {
    const json parsed = json::parse(text, cb);
    (void)parsed;
  } catch (const json::exception&) {
    return "";  // ConfigNode::parse says what is wrong with the JSON
  }
  return found;
}

bool usable_name(const std::string& s) {
  if (s.empty() || s.size() > 64 || s[0] == '.' || s[0] == '-') return false;
  for (char c : s)
    if (!(std::isalnum(static_cast<unsigned char>(c)) || c == '_' || c == '-' || c == '.'))
      return false;
  return true;
}

std::string dirname_of(const std::string& path) {
  const auto slash = path.rfind('/');
  if (slash == std::string::npos) return ".";
  return slash == 0 ? "/" : path.substr(0, slash);
}

std::string host_name() {
  char h[256] = {};
  if (::gethostname(h, sizeof h - 1) != 0) return "";
  return h;
}

json walk_to_json(const WalkResult& w) {
  return {{"ok", w.ok},
          {"error", w.error},
          {"duration_s", w.duration_s},
          {"distance_m", w.distance_m},
          {"speed_cm_s", w.speed_cm_s},
          {"speed_source", w.speed_source},
          {"falls", w.falls},
          {"trace_t", w.trace_t},
          {"trace_x", w.trace_x}};
}

WalkResult walk_from_json(const json& j) {
  WalkResult w;
  w.ok = j.at("ok").get<bool>();
  w.error = j.at("error").get<std::string>();
  w.duration_s = j.at("duration_s").get<double>();
  w.distance_m = j.at("distance_m").get<double>();
  w.speed_cm_s = j.at("speed_cm_s").get<double>();
  w.speed_source = j.at("speed_source").get<std::string>();
  w.falls = j.at("falls").get<int>();
  w.trace_t = j.at("trace_t").get<std::vector<double>>();
  w.trace_x = j.at("trace_x").get<std::vector<double>>();
  return w;
}

json matrix_to_json(const Eigen::MatrixXd& m) {
  return {{"rows", m.rows()},
          {"cols", m.cols()},
          {"data", std::vector<double>(m.data(), m.data() + m.size())}};
}

Eigen::MatrixXd matrix_from_json(const json& j) {
  const auto rows = j.at("rows").get<Eigen::Index>(), cols = j.at("cols").get<Eigen::Index>();
  const auto data = j.at("data").get<std::vector<double>>();
  if (rows < 0 || cols < 0 || std::size_t(rows * cols) != data.size())
    throw std::runtime_error("a matrix of " + std::to_string(data.size()) + " values is not " +
                             std::to_string(rows) + " × " + std::to_string(cols));
  return Eigen::Map<const Eigen::MatrixXd>(data.data(), rows, cols);
}

// the policy in its file format (InversePolicy::save writes only files): through a private
// temporary file of this machine
std::string policy_text(const InversePolicy& p) {
  const char* tmpdir = std::getenv("TMPDIR");
  std::string templ = std::string(tmpdir && *tmpdir ? tmpdir : "/tmp") + "/bipedlab-sweep-XXXXXX";
  std::vector<char> name(templ.begin(), templ.end());
  name.push_back('\0');
  const int fd = ::mkstemp(name.data());
  if (fd < 0) throw std::runtime_error("cannot create a temporary file in " + templ);
  ::close(fd);
  const std::string path(name.data());
  try {
    p.save(path);
    std::string text = read_text(path);
    std::remove(path.c_str());
    return text;
  } catch (...) {
    std::remove(path.c_str());
    throw;
  }
}

json stats_of(const std::vector<double>& v) {
  if (v.empty()) return {{"n", 0}, {"mean", nullptr}, {"std", nullptr}};
  const MeanSd m = mean_sd(v);  // the sample standard deviation over the seeds (0 for one)
  return {{"n", v.size()}, {"mean", m.mean}, {"std", m.sd}};
}

const char* const kStatKeys[] = {"speed_initial_cm_s",       "speed_optimized_cm_s",
                                 "improvement_pct",          "speed_initial_60s_cm_s",
                                 "speed_optimized_60s_cm_s", "improvement_60s_pct"};

std::string fmt(double v, int decimals = 2) {
  std::ostringstream s;
  s.setf(std::ios::fixed);
  s.precision(decimals);
  s << v;
  return s.str();
}

}  // namespace

// ---------------------------------------------------------------------------- the sweep file

std::vector<SweepJob> SweepSpec::jobs() const {
  std::vector<SweepJob> out;
  for (const auto& c : configs)
    for (std::uint64_t s : seeds) out.push_back({int(out.size()), c.first, s});
  return out;
}

std::string SweepSpec::job_config_text(const SweepJob& job) const {
  for (const auto& c : configs)
    if (c.first == job.config) {
      json j = c.second;
      j["seed"] = job.seed;
      return j.dump(2);
    }
  throw std::runtime_error("sweep: no configuration '" + job.config + "'");
}

ExperimentConfig SweepSpec::job_config(const SweepJob& job) const {
  return ExperimentConfig::parse(
      job_config_text(job),
      origin + ": configs." + job.config + " (seed " + std::to_string(job.seed) + ")");
}

SweepSpec SweepSpec::load(const std::string& path) {
  return parse(read_text(path), path, dirname_of(path));
}

SweepSpec SweepSpec::parse(const std::string& text, const std::string& origin,
                           const std::string& base_dir) {
  const ConfigNode n = ConfigNode::parse(text, origin);
  n.expect_keys({"description", "base", "configs", "seeds", "estimator"});
  {
    std::string where;
    const std::string dup = repeated_key(text, &where);
    if (!dup.empty())
      throw ConfigError(origin + ": " + (where.empty() ? std::string("the top level") : where) +
                        ": the key \"" + dup + "\" appears twice" +
                        (where == "configs" ? " (configuration names must be unique)" : ""));
  }
  SweepSpec s;
  s.origin = origin;
  // the base experiment config: a file or inline
  if (!n.has("base")) n.fail("expected a \"base\" experiment config (a file name or an object)");
  json base;
  const ConfigNode b = n.at("base");
  if (b.json().is_string()) {
    std::string p = b.as_string();
    if (p.empty()) b.fail("expected a file name");
    if (p[0] != '/' && file_exists(base_dir + "/" + p)) p = base_dir + "/" + p;
    base = ConfigNode::load_file(p).json();
    if (!base.is_object()) b.fail(p + " holds no JSON object");
    // the base itself must be a valid config; its estimator as the experiment reads it
    // (relative to the base file)
    const ExperimentConfig bc = ExperimentConfig::load(p);
    if (!bc.estimator.empty()) base["estimator"] = bc.estimator;
  } else {
    b.expect_object();
    base = b.json();
    ExperimentConfig::parse(base.dump(), origin + ": base");
  }
  base.erase("seed");  // the seeds come from the sweep
  if (n.has("estimator")) {
    // the robots' estimator (e.g. ../robot/estimator-rolling.json), checked here
    const ConfigNode e = n.at("estimator");
    const std::string p = e.as_string();
    if (p.empty()) e.fail("expected a file name");
    // relative to the sweep file; absolute: the ranks get the path, not the working directory
    s.estimator = resolve_estimator_path(p, base_dir);
  }
  if (!n.has("configs")) n.fail("expected \"configs\": {name: overrides, ...}");
  const ConfigNode cs = n.at("configs");
  cs.expect_object();
  if (cs.json().empty()) cs.fail("expected at least one configuration");
  for (const auto& [name, patch] : cs.json().items()) {
    const ConfigNode c = cs.at(name);
    if (!usable_name(name))
      c.fail(
          "a configuration name must be 1-64 letters, digits, '_', '-' or '.', not starting "
          "with '.' or '-' (it names the run's directory)");
    c.expect_object();
    if (patch.contains("seed"))
      c.at("seed").fail("the seeds of a sweep come from its \"seeds\", not from a configuration");
    json merged = base;
    if (!s.estimator.empty()) merged["estimator"] = s.estimator;  // a config may name its own
    merged.merge_patch(patch);  // RFC 7386: null removes a key, objects merge, the rest replaces
    if (patch.contains("estimator") && merged["estimator"].is_string() &&
        !merged["estimator"].get<std::string>().empty())
      // a configuration's own estimator: relative to the sweep file, checked here
      merged["estimator"] =
          resolve_estimator_path(merged["estimator"].get<std::string>(), base_dir);
    json check = merged;
    check["seed"] = 1;
    ExperimentConfig::parse(check.dump(), origin + ": configs." + name);  // ConfigError
    s.configs.emplace_back(name, merged);
  }
  if (!n.has("seeds")) n.fail("expected \"seeds\": [1, 2, ...]");
  const ConfigNode ss = n.at("seeds");
  ss.expect_array();
  if (ss.size() == 0) ss.fail("expected at least one seed");
  std::set<std::uint64_t> seen;
  for (std::size_t i = 0; i < ss.size(); ++i) {
    const auto seed = std::uint64_t(ss.at(i).as_integer(0, 1LL << 62));
    if (!seen.insert(seed).second) ss.at(i).fail("seed " + std::to_string(seed) + " appears twice");
    s.seeds.push_back(seed);
  }
  return s;
}

json SweepSpec::to_json() const {
  json c = json::array();
  for (const auto& [name, cfg] : configs) c.push_back({{"name", name}, {"config", cfg}});
  return {{"origin", origin}, {"configs", c}, {"seeds", seeds}, {"estimator", estimator}};
}

SweepSpec SweepSpec::from_json(const json& j) {
  SweepSpec s;
  s.origin = j.at("origin").get<std::string>();
  for (const auto& c : j.at("configs"))
    s.configs.emplace_back(c.at("name").get<std::string>(), c.at("config"));
  s.seeds = j.at("seeds").get<std::vector<std::uint64_t>>();
  s.estimator = j.value("estimator", std::string());
  return s;
}

// ---------------------------------------------------------------------------- job messages

std::vector<std::uint8_t> encode_outcome(const SweepOutcome& o) {
  json j = {{"format", "bipedlab-sweep-outcome"},
            {"job", o.job.index},
            {"config", o.job.config},
            {"seed", o.job.seed},
            {"rank", o.rank},
            {"host", o.host},
            {"ok", o.ok},
            {"error", o.error},
            {"wall_seconds", o.wall_seconds},
            {"code_version", o.code_version},
            {"machine", o.machine},
            {"started", o.started},
            {"finished", o.finished}};
  if (o.ok) {
    const ExperimentResult& r = o.result;
    j["report"] = r.report;
    json eps = json::array(), tests = json::array();
    for (const EpisodeRecord& e : r.episodes) eps.push_back(e.to_json());
    for (const TestRecord& t : r.tests) tests.push_back(t.to_json());
    j["episodes"] = eps;
    j["tests"] = tests;
    j["walks"] = {walk_to_json(r.initial_short), walk_to_json(r.optimized_short),
                  walk_to_json(r.initial_long), walk_to_json(r.optimized_long)};
    j["policy"] = policy_text(r.policy);
    const InverseDataset& d = r.dataset;
    j["dataset"] = {{"state", state_set_name(d.state)},
                    {"x", matrix_to_json(d.x)},
                    {"u", matrix_to_json(d.u)},
                    {"time", d.time},
                    {"run", d.run},
                    {"meta", d.meta}};
  }
  return json::to_cbor(j);
}

SweepOutcome decode_outcome(const std::vector<std::uint8_t>& bytes) {
  try {
    const json j = json::from_cbor(bytes);
    if (!j.is_object() || j.value("format", "") != "bipedlab-sweep-outcome")
      throw std::runtime_error("not a sweep outcome");
    SweepOutcome o;
    o.job.index = j.at("job").get<int>();
    o.job.config = j.at("config").get<std::string>();
    o.job.seed = j.at("seed").get<std::uint64_t>();
    o.rank = j.at("rank").get<int>();
    o.host = j.at("host").get<std::string>();
    o.ok = j.at("ok").get<bool>();
    o.error = j.at("error").get<std::string>();
    o.wall_seconds = j.at("wall_seconds").get<double>();
    o.code_version = j.at("code_version").get<std::string>();
    o.machine = j.at("machine").get<std::string>();
    o.started = j.at("started").get<std::string>();
    o.finished = j.at("finished").get<std::string>();
    if (!o.ok) return o;
    ExperimentResult& r = o.result;
    r.ok = true;
    r.report = j.at("report");
    for (const json& e : j.at("episodes"))
      r.episodes.push_back(EpisodeRecord::from_config(ConfigNode::parse(e.dump(), "episode")));
    for (const json& t : j.at("tests"))
      r.tests.push_back(TestRecord::from_config(ConfigNode::parse(t.dump(), "test episode")));
    const json& w = j.at("walks");
    r.initial_short = walk_from_json(w.at(0));
    r.optimized_short = walk_from_json(w.at(1));
    r.initial_long = walk_from_json(w.at(2));
    r.optimized_long = walk_from_json(w.at(3));
    r.policy = InversePolicy::parse(j.at("policy").get<std::string>(), "the job's policy");
    const json& d = j.at("dataset");
    if (!parse_state_set(d.at("state").get<std::string>(), r.dataset.state))
      throw std::runtime_error("the dataset's state is neither reduced nor full");
    r.dataset.x = matrix_from_json(d.at("x"));
    r.dataset.u = matrix_from_json(d.at("u"));
    r.dataset.time = d.at("time").get<std::vector<double>>();
    r.dataset.run = d.at("run").get<std::vector<int>>();
    r.dataset.meta = d.at("meta");
    return o;
  } catch (const std::exception& e) {
    throw std::runtime_error(std::string("a malformed job result message: ") + e.what());
  }
}

// ---------------------------------------------------------------------------- one job

SweepOutcome run_sweep_job(const SweepSpec& spec, const SweepJob& job, int rank) {
  SweepOutcome out;
  out.job = job;
  out.rank = rank;
  out.host = host_name();
  out.code_version = db::code_version();
  out.machine = db::machine_description();
  out.started = db::utc_now();
  const auto t0 = std::chrono::steady_clock::now();
  try {
    const ExperimentConfig cfg = spec.job_config(job);
    // what `bipedlab --headless experiment` does (RobotSession): an embedded lockstep robot
    // with the job's seed, its IMU calibrated first unless the experiment's own stage does it
    RobotSpec rs;
    rs.key = private_key();
    rs.seed = cfg.seed;
    rs.estimator = cfg.estimator;
    rs.calibrate = !cfg.calibrate;
    const RobotDescription robot = RobotDescription::load(RobotDescription::default_path());
    const Gait gait = Gait::load(Gait::default_path(), robot);
    RobotHandle h = open_robot(rs);
    ControlLink* link = h.link.get();
    ExperimentHooks hooks;
    hooks.twin = [rs] { return open_twin(rs); };  // learn.tests_beside
    out.result = run_experiment(*link, robot, gait, cfg, hooks);
    // as `experiment` reports it
    out.result.report["estimator_config"] = estimator_config_of(cfg.estimator);
    out.ok = out.result.ok;
    out.error = out.result.error;
  } catch (const std::exception& e) {
    out.ok = false;
    out.error = e.what();
  }
  if (!out.ok && out.error.empty()) out.error = "the experiment failed";
  out.finished = db::utc_now();
  out.wall_seconds = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
  return out;
}

// ---------------------------------------------------------------------------- the report

json sweep_summary(const SweepSpec& spec, const std::vector<SweepOutcome>& done, int total_jobs) {
  json runs = json::array();
  std::map<std::string, std::vector<const SweepOutcome*>> by_config;
  std::vector<const SweepOutcome*> sorted;
  for (const SweepOutcome& o : done) sorted.push_back(&o);
  std::sort(sorted.begin(), sorted.end(), [](const SweepOutcome* a, const SweepOutcome* b) {
    return a->job.index < b->job.index;
  });
  int ok = 0;
  for (const SweepOutcome* o : sorted) {
    json r = {{"job", o->job.index},
              {"config", o->job.config},
              {"seed", o->job.seed},
              {"rank", o->rank},
              {"host", o->host},
              {"ok", o->ok},
              {"dir", "runs/" + o->job.config + "/seed-" + std::to_string(o->job.seed)},
              {"wall_seconds", o->wall_seconds}};
    if (o->ok) {
      ++ok;
      for (const char* k : kStatKeys) r[k] = o->result.report.value(k, 0.0);
      r["falls_eval"] = o->result.report.value("falls_eval", 0);
      r["episodes"] = o->result.episodes.size();
    } else {
      r["error"] = o->error;
    }
    runs.push_back(r);
    by_config[o->job.config].push_back(o);
  }
  json configs = json::object();
  for (const auto& [name, cfg] : spec.configs) {
    (void)cfg;
    json c = {{"seeds", spec.seeds}, {"jobs", spec.seeds.size()}};
    int c_ok = 0, c_failed = 0;
    std::map<std::string, std::vector<double>> values;
    for (const SweepOutcome* o : by_config[name]) {
      if (!o->ok) {
        ++c_failed;
        continue;
      }
      ++c_ok;
      for (const char* k : kStatKeys) values[k].push_back(o->result.report.value(k, 0.0));
    }
    c["jobs_ok"] = c_ok;
    c["jobs_failed"] = c_failed;
    for (const char* k : kStatKeys) c[k] = stats_of(values[k]);
    configs[name] = c;
  }
  return {{"command", "sweep"},
          {"sweep", spec.origin},
          {"jobs", total_jobs},
          {"jobs_done", done.size()},
          {"jobs_ok", ok},
          {"jobs_failed", int(done.size()) - ok},
          {"complete", int(done.size()) == total_jobs},
          {"config_names",
           [&] {
             json a = json::array();
             for (const auto& c : spec.configs) a.push_back(c.first);
             return a;
           }()},
          {"configs", configs},
          {"runs", runs}};
}

namespace {
PlotSpec per_config_plot(const json& summary, const std::string& title, const std::string& y_label,
                         const std::vector<std::pair<std::string, std::string>>& keys) {
  std::string names;
  int i = 1;
  for (const auto& n : summary.at("config_names")) {
    names += (i > 1 ? ", " : "") + std::to_string(i) + " " + n.get<std::string>();
    ++i;
  }
  PlotSpec p{title, "configuration (" + names + ")", y_label, {}, false};
  const double width = keys.size() > 1 ? 0.2 : 0.0;
  for (std::size_t k = 0; k < keys.size(); ++k) {
    PlotSeries s{
        keys[k].second + " (mean ± std over the seeds)", {}, {}, {}, PlotSeries::Style::kDots};
    int x = 1;
    for (const auto& n : summary.at("config_names")) {
      const json& st = summary.at("configs").at(n.get<std::string>()).at(keys[k].first);
      if (st.at("n").get<int>() > 0) {
        s.x.push_back(x + (double(k) - double(keys.size() - 1) / 2.0) * width);
        s.y.push_back(st.at("mean").get<double>());
        s.err.push_back(st.at("std").get<double>());
      }
      ++x;
    }
    p.series.push_back(s);
  }
  return p;
}
}  // namespace

PlotSpec sweep_speed_plot(const json& summary) {
  return per_config_plot(
      summary, "Sweep: speed of the 10 s evaluation walk per configuration", "forward speed (cm/s)",
      {{"speed_initial_cm_s", "initial policy"}, {"speed_optimized_cm_s", "optimized policy"}});
}

PlotSpec sweep_improvement_plot(const json& summary) {
  return per_config_plot(summary, "Sweep: improvement of the optimized over the initial policy",
                         "improvement (%)",
                         {{"improvement_pct", "10 s walk"}, {"improvement_60s_pct", "long walk"}});
}

// ---------------------------------------------------------------------------- the command

namespace {

constexpr int kTagJob = 1;     // rank 0 → worker: the job index (int)
constexpr int kTagStop = 2;    // rank 0 → worker: no more jobs
constexpr int kTagResult = 3;  // worker → rank 0: the outcome (CBOR bytes)

// rank 0's output: each finished job is stored by one function, as it arrives
class SweepStore {
 public:
  SweepStore(const SweepSpec& spec, std::string out, std::unique_ptr<db::ExperimentDb> database,
             int ranks, bool quiet, PlotWriter png)
      : spec_(spec),
        out_(std::move(out)),
        db_(std::move(database)),
        png_(std::move(png)),
        ranks_(ranks),
        quiet_(quiet),
        total_(int(spec.jobs().size())) {}

  // the run's files (report.json, episodes.csv, policies, plots), the comparison report so far;
  // a file that cannot be written is said, and the sweep goes on
  void store(SweepOutcome o) {
    const std::string dir = out_ + "/runs/" + o.job.config + "/seed-" + std::to_string(o.job.seed);
    json report = o.ok ? o.result.report : json({{"seed", o.job.seed}, {"error", o.error}});
    report["command"] = "sweep";
    report["sweep"] = spec_.origin;
    report["config"] = o.job.config;
    report["rank"] = o.rank;
    report["out"] = dir;
    const long long run = store_in_database(o, report);
    if (run > 0) {
      report["database"] = db_->path();
      report["database_run"] = run;
    }
    std::string why;
    if (!make_run_dir(out_ + "/runs/" + o.job.config, &why) || !make_run_dir(dir, &why)) {
      say("job " + std::to_string(o.job.index + 1) + ": " + why);
    } else if (o.ok) {
      std::vector<std::string> problems;
      write_experiment_outputs(o.result, report, dir, png_, &problems);
      for (const std::string& p : problems) say(p);
    } else {
      try {
        write_file_atomic(dir + "/report.json", report.dump(2) + "\n");
      } catch (const std::exception& e) {
        say(e.what());
      }
    }
    const int k = int(done_.size()) + 1;
    std::string line = "job " + std::to_string(o.job.index + 1) + " of " + std::to_string(total_) +
                       " done on rank " + std::to_string(o.rank) +
                       (o.host.empty() ? "" : " at " + o.host) + " (" + std::to_string(k) +
                       " finished): " + o.job.config + " seed " + std::to_string(o.job.seed) + ": ";
    if (o.ok) {
      const json& r = o.result.report;
      line += "initial " + fmt(r.value("speed_initial_cm_s", 0.0)) + " cm/s → optimized " +
              fmt(r.value("speed_optimized_cm_s", 0.0)) + " cm/s (" +
              fmt(r.value("improvement_pct", 0.0), 1) + " %) in " + fmt(o.wall_seconds, 1) + " s";
    } else {
      line += "FAILED: " + o.error;
    }
    say(line, true);
    // what the report needs stays; the policy and dataset are written and dropped
    o.result.dataset = InverseDataset{};
    o.result.policy = InversePolicy{};
    done_.push_back(std::move(o));
    write_summary();
  }

  json summary() const {
    json s = sweep_summary(spec_, done_, total_);
    s["out"] = out_;
    s["ranks"] = ranks_;
    s["wall_seconds"] =
        std::chrono::duration<double>(std::chrono::steady_clock::now() - t0_).count();
    return s;
  }

  void write_summary() {
    try {
      write_file_atomic(out_ + "/sweep.json", summary().dump(2) + "\n");
    } catch (const std::exception& e) {
      say(e.what());
    }
  }

  // the plots of the finished sweep
  void finish() {
    const json s = summary();
    for (const auto& [spec, path] :
         {std::pair<PlotSpec, std::string>{sweep_speed_plot(s), out_ + "/sweep.png"},
          {sweep_improvement_plot(s), out_ + "/sweep_improvement.png"}}) {
      std::string why;
      if (!png_) return;  // no plots (a caller without a renderer)
      if (!png_(spec, path, &why))
        say(why);
      else
        say("wrote " + path, true);
    }
  }

  // the job as a run of the experiment database (db/experiment_db.h): its config, seed, the
  // worker's code version and machine, when it ran, its status and report, its optimized policy;
  // the run's id, or 0 when the database refused it (said; the sweep goes on)
  long long store_in_database(const SweepOutcome& o, const json& report) {
    try {
      db::RunRow r;
      r.config = json::parse(spec_.job_config_text(o.job));
      r.config_resolved = spec_.job_config(o.job).to_json();
      r.seed = o.job.seed;
      r.code_version = o.code_version;
      r.machine = o.machine;
      r.started = o.started;
      const long long id = db_->begin_run(r);
      if (o.ok) {
        db_->put_artifact(id, "policy", policy_text(o.result.policy));
        std::vector<db::EpisodeRow> episodes;
        std::vector<db::TestRow> tests;
        for (const EpisodeRecord& e : o.result.episodes) episodes.push_back(episode_row(e));
        for (const TestRecord& t : o.result.tests) tests.push_back(test_row(t));
        db_->add_episodes(id, episodes, tests);
      }
      db_->finish_run(id, o.ok ? "finished" : "failed", report);
      return id;
    } catch (const std::exception& e) {
      say("job " + std::to_string(o.job.index + 1) + ": the experiment database: " + e.what());
      return 0;
    }
  }

  bool any_failed() const {
    for (const auto& o : done_)
      if (!o.ok) return true;
    return false;
  }

  void say(const std::string& line, bool progress = false) const {
    if (!progress || !quiet_) std::cerr << "bipedlab: sweep: " << line << std::endl;
  }

 private:
  const SweepSpec& spec_;
  std::string out_;
  std::unique_ptr<db::ExperimentDb> db_;
  PlotWriter png_;  // the plots' renderer (cmd_sweep's caller)
  int ranks_;
  bool quiet_;
  int total_;
  std::vector<SweepOutcome> done_;
  std::chrono::steady_clock::time_point t0_ = std::chrono::steady_clock::now();
};

// rank 0's checks before any rank starts; UsageError / ConfigError on bad input
SweepSpec prepare(const Args& args, std::string* out, std::unique_ptr<db::ExperimentDb>* database) {
  if (args.positional().size() != 2)
    throw UsageError("sweep: expected one sweep FILE (sweep FILE --out DIR)");
  for (const char* o : {"connect", "seed", "record", "gait", "key", "policy", "dataset", "duration",
                        "seconds", "mode", "cycles", "runs"})
    if (args.has(o))
      throw UsageError(std::string("sweep: --") + o +
                       " is not an option of sweep (each rank runs its own embedded simulated "
                       "robot; configs and seeds come from the sweep file)");
  *out = args.str("out", "");
  if (out->empty()) throw UsageError("sweep: --out DIR is required");
  SweepSpec spec = SweepSpec::load(args.positional()[1]);
  for (const char* f : {"sweep.json", "experiment.db"})
    if (file_exists(*out + "/" + f) && !args.flag("force"))
      throw UsageError("sweep: " + *out + " holds a previous sweep or experiment (" + f +
                       "); use --force to overwrite it or choose another --out");
  std::string why;
  if (!make_run_dir(*out, &why) || !make_run_dir(*out + "/runs", &why))
    throw UsageError("sweep: --out: " + why);
  ExperimentStore::remove(*out);  // --force: a new database
  try {
    *database = db::ExperimentDb::open(ExperimentStore::db_path(*out), true);
  } catch (const db::DbError& e) {
    throw UsageError(std::string("sweep: ") + e.what());
  }
  return spec;
}

void send_bytes(const std::vector<std::uint8_t>& b, int dest, int tag) {
  MPI_Send(b.data(), int(b.size()), MPI_BYTE, dest, tag, MPI_COMM_WORLD);
}

// wait for a message (tag or any) without spinning a core: the ranks share the machine with
// the experiments
MPI_Status wait_message(int source, int tag) {
  MPI_Status st;
  for (;;) {
    int flag = 0;
    MPI_Iprobe(source, tag, MPI_COMM_WORLD, &flag, &st);
    if (flag) return st;
    std::this_thread::sleep_for(std::chrono::milliseconds(10));
  }
}

void worker(const SweepSpec& spec, int rank) {
  const std::vector<SweepJob> jobs = spec.jobs();
  for (;;) {
    MPI_Status st = wait_message(0, MPI_ANY_TAG);
    int index = -1;
    MPI_Recv(&index, 1, MPI_INT, 0, st.MPI_TAG, MPI_COMM_WORLD, MPI_STATUS_IGNORE);
    if (st.MPI_TAG == kTagStop) return;
    SweepOutcome o;
    if (index < 0 || index >= int(jobs.size())) {
      o.rank = rank;
      o.job.index = index;
      o.error = "rank " + std::to_string(rank) + " got job " + std::to_string(index) +
                ", which the sweep does not have";
    } else {
      o = run_sweep_job(spec, jobs[std::size_t(index)], rank);
    }
    std::vector<std::uint8_t> bytes;
    try {
      bytes = encode_outcome(o);
    } catch (const std::exception& e) {
      o.ok = false;
      o.error = std::string("the job's result could not be encoded: ") + e.what();
      bytes = encode_outcome(o);
    }
    send_bytes(bytes, 0, kTagResult);
  }
}

void coordinate(const SweepSpec& spec, SweepStore& store, int size, bool quiet) {
  const std::vector<SweepJob> jobs = spec.jobs();
  const int n = int(jobs.size());
  auto started = [&](const SweepJob& j, int rank) {
    if (!quiet)
      std::cerr << "bipedlab: sweep: job " << j.index + 1 << " of " << n << " started on rank "
                << rank << ": " << j.config << " seed " << j.seed << std::endl;
  };
  if (size == 1) {  // rank 0 runs them itself
    for (const SweepJob& j : jobs) {
      started(j, 0);
      store.store(run_sweep_job(spec, j, 0));
    }
    return;
  }
  std::vector<int> assigned(std::size_t(size), -1);
  int next = 0, active = 0;
  auto hand_out = [&](int rank) {
    if (next < n) {
      assigned[std::size_t(rank)] = next;
      MPI_Send(&next, 1, MPI_INT, rank, kTagJob, MPI_COMM_WORLD);
      started(jobs[std::size_t(next)], rank);
      ++next;
      ++active;
    } else {
      int none = -1;
      MPI_Send(&none, 1, MPI_INT, rank, kTagStop, MPI_COMM_WORLD);
    }
  };
  for (int r = 1; r < size; ++r) hand_out(r);
  while (active > 0) {
    MPI_Status st = wait_message(MPI_ANY_SOURCE, kTagResult);
    int count = 0;
    MPI_Get_count(&st, MPI_BYTE, &count);
    std::vector<std::uint8_t> bytes(std::size_t(std::max(count, 0)));
    MPI_Recv(bytes.data(), count, MPI_BYTE, st.MPI_SOURCE, kTagResult, MPI_COMM_WORLD,
             MPI_STATUS_IGNORE);
    --active;
    const int rank = st.MPI_SOURCE;
    const int index = assigned[std::size_t(rank)];
    SweepOutcome o;
    try {
      o = decode_outcome(bytes);
      if (o.job.index != index)
        throw std::runtime_error("rank " + std::to_string(rank) + " answered job " +
                                 std::to_string(o.job.index + 1) + " for job " +
                                 std::to_string(index + 1));
    } catch (const std::exception& e) {
      o = SweepOutcome{};
      o.error = e.what();
    }
    o.job = jobs[std::size_t(index)];
    o.rank = rank;
    store.store(std::move(o));
    hand_out(rank);
  }
}

}  // namespace

namespace {
// started by an MPI launcher (mpirun, mpiexec, srun)? Without one the sweep runs in this process
// alone and MPI is not started at all (a singleton MPI_Init would spawn Open MPI's daemon)
bool launched_by_mpi() {
  for (const char* v : {"OMPI_COMM_WORLD_SIZE", "PMIX_RANK", "PMI_RANK", "PMI_SIZE"})
    if (std::getenv(v)) return true;
  return false;
}
}  // namespace

int cmd_sweep(const Args& args, const PlotWriter& png) {
  const bool mpi = launched_by_mpi();
  int rank = 0, size = 1;
  if (mpi) {
    int provided = 0;
    MPI_Init_thread(nullptr, nullptr, MPI_THREAD_FUNNELED, &provided);
    MPI_Comm_rank(MPI_COMM_WORLD, &rank);
    MPI_Comm_size(MPI_COMM_WORLD, &size);
  }
  const bool quiet = args.flag("quiet");
  // rank 0 checks everything and broadcasts the sweep, or an abort (length -1) and its exit
  // status; no rank starts work before
  std::vector<std::uint8_t> msg;
  long long length = -1;
  int status = 0;
  SweepSpec spec;
  std::string out;
  std::unique_ptr<db::ExperimentDb> database;
  if (rank == 0) {
    try {
      spec = prepare(args, &out, &database);
      msg = json::to_cbor(spec.to_json());
      length = static_cast<long long>(msg.size());
    } catch (const UsageError& e) {
      std::cerr << "bipedlab: " << e.what() << std::endl;
      status = kExitBadInput;
    } catch (const ConfigError& e) {
      std::cerr << "bipedlab: " << e.what() << std::endl;
      status = kExitBadInput;
    } catch (const std::exception& e) {
      std::cerr << "bipedlab: sweep: " << e.what() << std::endl;
      status = 1;
    }
  }
  if (mpi) MPI_Bcast(&length, 1, MPI_LONG_LONG, 0, MPI_COMM_WORLD);
  if (length < 0) {
    if (mpi) {
      MPI_Bcast(&status, 1, MPI_INT, 0, MPI_COMM_WORLD);
      MPI_Finalize();
    }
    return status;
  }
  msg.resize(std::size_t(length));
  if (mpi) MPI_Bcast(msg.data(), int(length), MPI_BYTE, 0, MPI_COMM_WORLD);
  int rc = 0;
  if (rank != 0) {
    worker(SweepSpec::from_json(json::from_cbor(msg)), rank);
  } else {
    const std::size_t n = spec.jobs().size();
    if (!quiet)
      std::cerr << "bipedlab: sweep: " << n << " jobs (" << spec.configs.size()
                << " configurations × " << spec.seeds.size() << " seeds) on "
                << (!mpi        ? std::string("this process (no MPI launcher)")
                    : size == 1 ? std::string("rank 0 alone")
                                : std::to_string(size - 1) + " worker rank(s)")
                << "; results in " << out << std::endl;
    SweepStore store(spec, out, std::move(database), size, quiet, png);
    store.write_summary();
    coordinate(spec, store, size, quiet);
    store.finish();
    const json report = store.summary();
    if (!quiet)
      std::cerr << "bipedlab: sweep: " << report["jobs_ok"] << " of " << n << " jobs done, "
                << report["jobs_failed"] << " failed; " << out << "/sweep.json" << std::endl;
    try {
      emit_report(report, args);
    } catch (const std::exception& e) {
      std::cerr << "bipedlab: sweep: " << e.what() << std::endl;
      rc = 1;
    }
    if (store.any_failed()) rc = 1;
  }
  if (mpi) MPI_Finalize();
  return rc;
}

}  // namespace bipedlab
