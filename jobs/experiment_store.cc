#include "jobs/experiment_store.h"

#include <unistd.h>

#include <algorithm>
#include <fstream>
#include <set>
#include <sstream>

#include "core/config.h"
#include "learn/experience_replay.h"

namespace bipedlab {

namespace {

constexpr const char* kStateFormat = "bipedlab-experiment-checkpoint";
constexpr int kStateVersion = 1;

EpisodeRecord from_row(const db::EpisodeRow& r) {
  EpisodeRecord e;
  e.episode = r.episode;
  e.sim_s = r.sim_s;
  e.steps = r.steps;
  e.reward_mean = r.reward_mean;
  e.reward_std = r.reward_std;
  e.reward_sum = r.reward_sum;
  e.fell = r.fell;
  e.speed_cm_s = r.speed_cm_s;
  e.actor_rate = r.actor_rate;
  e.critic_rate = r.critic_rate;
  e.mean_abs_D = r.mean_abs_D;
  e.critic_corr = r.critic_corr;
  e.critic_bias = r.critic_bias;
  e.critic_ev = r.critic_ev;
  e.actor_mean_deg = r.actor_mean_deg;
  return e;
}

TestRecord from_row(const db::TestRow& r) {
  TestRecord t;
  t.episode = r.episode;
  t.sim_s = r.sim_s;
  t.steps = r.steps;
  t.fell = r.fell;
  t.reward_mean = r.reward_mean;
  t.score = r.score;
  t.speed_est_cm_s = r.speed_est_cm_s;
  t.speed_cm_s = r.speed_cm_s;
  return t;
}

std::string read_all(const std::string& path) {
  std::ifstream f(path, std::ios::binary);
  if (!f) throw std::runtime_error(path + ": cannot read");
  return std::string((std::istreambuf_iterator<char>(f)), std::istreambuf_iterator<char>());
}

// the policy and dataset files' own formats (and their validating loaders), through a
// temporary file in the run's directory
std::string policy_bytes(const InversePolicy& p, const std::string& dir) {
  const std::string tmp = dir + "/.experiment-db-policy.json";
  p.save(tmp);
  std::string b = read_all(tmp);
  ::unlink(tmp.c_str());
  return b;
}

std::string dataset_bytes(const InverseDataset& d, const RobotDescription& robot,
                          const std::string& dir) {
  const std::string tmp = dir + "/.experiment-db-dataset.json";
  d.save(tmp, robot);
  std::string b = read_all(tmp);
  ::unlink(tmp.c_str());
  return b;
}

InverseDataset dataset_from(const std::string& bytes, const std::string& dir) {
  const std::string tmp = dir + "/.experiment-db-dataset.json";
  write_file_atomic(tmp, bytes);
  try {
    InverseDataset d = InverseDataset::load(tmp);
    ::unlink(tmp.c_str());
    return d;
  } catch (...) {
    ::unlink(tmp.c_str());
    throw;
  }
}

// the experiment config from a stored config file and seed, as cmd_experiment makes it
ExperimentConfig config_from(const nlohmann::json& file, std::uint64_t seed,
                             const std::string& origin) {
  ExperimentConfig c = ExperimentConfig::parse(file.dump(), origin);
  c.seed = seed;
  c.record.seed = c.fit.train.seed = c.learner.seed = seed;
  return c;
}

std::string scalar(const nlohmann::json& j) { return j.is_null() ? "(absent)" : j.dump(); }

}  // namespace

db::EpisodeRow episode_row(const EpisodeRecord& e) {
  db::EpisodeRow r;
  r.episode = e.episode;
  r.sim_s = e.sim_s;
  r.steps = e.steps;
  r.reward_mean = e.reward_mean;
  r.reward_std = e.reward_std;
  r.reward_sum = e.reward_sum;
  r.fell = e.fell;
  r.speed_cm_s = e.speed_cm_s;
  r.actor_rate = e.actor_rate;
  r.critic_rate = e.critic_rate;
  r.mean_abs_D = e.mean_abs_D;
  r.critic_corr = e.critic_corr;
  r.critic_bias = e.critic_bias;
  r.critic_ev = e.critic_ev;
  r.actor_mean_deg = e.actor_mean_deg;
  return r;
}

db::TestRow test_row(const TestRecord& t) {
  db::TestRow r;
  r.episode = t.episode;
  r.sim_s = t.sim_s;
  r.steps = t.steps;
  r.fell = t.fell;
  r.reward_mean = t.reward_mean;
  r.score = t.score;
  r.speed_est_cm_s = t.speed_est_cm_s;
  r.speed_cm_s = t.speed_cm_s;
  return r;
}

std::string json_difference(const nlohmann::json& a, const nlohmann::json& b,
                            const std::string& path, const nlohmann::json* defaults) {
  const std::string at = path.empty() ? "(the whole config)" : path;
  if (a.is_object() && b.is_object()) {
    std::set<std::string> keys;
    for (auto it = a.begin(); it != a.end(); ++it) keys.insert(it.key());
    for (auto it = b.begin(); it != b.end(); ++it) keys.insert(it.key());
    for (const std::string& k : keys) {
      const std::string sub = path.empty() ? k : path + "." + k;
      const nlohmann::json* dk =
          defaults && defaults->is_object() && defaults->contains(k) ? &(*defaults)[k] : nullptr;
      if (!a.contains(k) && b.contains(k) && dk && *dk == b[k]) continue;  // a newer key
      if (!a.contains(k) || !b.contains(k))
        return sub + ": stored " + (a.contains(k) ? scalar(a[k]) : "(absent)") + ", given " +
               (b.contains(k) ? scalar(b[k]) : "(absent)");
      const std::string d = json_difference(a[k], b[k], sub, dk);
      if (!d.empty()) return d;
    }
    return "";
  }
  if (a.is_array() && b.is_array()) {
    if (a.size() != b.size())
      return at + ": stored " + std::to_string(a.size()) + " entries, given " +
             std::to_string(b.size());
    for (std::size_t i = 0; i < a.size(); ++i) {
      const std::string d = json_difference(a[i], b[i], path + "[" + std::to_string(i) + "]");
      if (!d.empty()) return d;
    }
    return "";
  }
  if (a == b) return "";
  return at + ": stored " + scalar(a) + ", given " + scalar(b);
}

void ExperimentStore::remove(const std::string& dir) {
  for (const char* suffix : {"", "-wal", "-shm"}) ::unlink((db_path(dir) + suffix).c_str());
}

std::unique_ptr<ExperimentStore> ExperimentStore::create(const std::string& dir,
                                                         const nlohmann::json& config_file,
                                                         const ExperimentConfig& cfg,
                                                         const RobotDescription& robot) {
  auto d = db::ExperimentDb::open(db_path(dir), true);
  db::RunRow r;
  r.config = config_file;
  r.config_resolved = cfg.to_json();
  r.seed = cfg.seed;
  r.code_version = db::code_version();
  r.machine = db::machine_description();
  const long long id = d->begin_run(r);
  return std::unique_ptr<ExperimentStore>(new ExperimentStore(dir, std::move(d), id, robot));
}

std::unique_ptr<ExperimentStore> ExperimentStore::resume(
    const std::string& dir, const ExperimentConfig* given, long long given_seed,
    const RobotDescription& robot, ResumePoint& out, const std::string& given_estimator) {
  const std::string path = db_path(dir);
  if (::access(path.c_str(), F_OK) != 0)
    throw ResumeRefused(dir + ": no experiment database (experiment.db) to resume");
  auto d = db::ExperimentDb::open(path, false);
  const std::optional<db::RunRow> run = d->last_run();
  if (!run) throw ResumeRefused(path + ": holds no run to resume");
  if (run->status == "finished")
    throw ResumeRefused(path + ": the run finished (" + run->finished +
                        "); nothing to resume (start a new one with --out and --force)");
  // the config: the stored file re-read (bad input if it no longer parses), and the one given
  out.config_file = run->config;
  try {
    out.cfg = config_from(run->config, run->seed, path + " (the stored config)");
  } catch (const ConfigError& e) {
    throw ResumeRefused(e.what());
  }
  // the keys this program has and the stored run's may lack (docs/experiment-db.md)
  const nlohmann::json defaults = ExperimentConfig().to_json();
  if (given_seed >= 0 && std::uint64_t(given_seed) != run->seed)
    throw ResumeRefused("resume: a different config: seed: stored " + std::to_string(run->seed) +
                        ", given " + std::to_string(given_seed));
  if (!given_estimator.empty() && given_estimator != out.cfg.estimator)
    throw ResumeRefused("resume: a different config: estimator: stored '" + out.cfg.estimator +
                        "', given '" + given_estimator + "'");
  if (given) {
    if (given->seed != run->seed)
      throw ResumeRefused("resume: a different config: seed: stored " + std::to_string(run->seed) +
                          ", given " + std::to_string(given->seed));
    const std::string diff = json_difference(run->config_resolved, given->to_json(), "", &defaults);
    if (!diff.empty()) throw ResumeRefused("resume: a different config: " + diff);
  }
  {
    const std::string diff =
        json_difference(run->config_resolved, out.cfg.to_json(), "", &defaults);
    if (!diff.empty())
      throw ResumeRefused("resume: the stored config reads differently with this program: " + diff);
  }
  std::unique_ptr<ExperimentStore> s(new ExperimentStore(dir, std::move(d), run->id, robot));
  db::ExperimentDb& db = *s->db_;
  // the rows, up to any damage
  db::ReadStatus es, ts, cs;
  const std::vector<db::EpisodeRow> episodes = db.episodes(run->id, &es);
  const std::vector<db::TestRow> tests = db.tests(run->id, &ts);
  for (const db::ReadStatus* st : {&es, &ts})
    if (!st->complete) out.notes.push_back(st->error);
  // the newest checkpoint that reads back whole, with its episodes 1..k all present
  int whole = 0;  // episodes 1..whole are there without a gap
  for (const db::EpisodeRow& e : episodes)
    if (e.episode == whole + 1) ++whole;
  std::optional<std::string> policy, dataset;
  try {
    policy = db.artifact(run->id, "policy");
    dataset = db.artifact(run->id, "dataset");
  } catch (const db::DbError& e) {
    out.notes.push_back(e.what());
  }
  std::vector<int> cks = db.checkpoint_episodes(run->id, &cs);
  if (!cs.complete) out.notes.push_back(cs.error);
  bool found = false;
  for (int k : cks) {
    if (!policy || !dataset) break;
    if (k > whole) {
      out.notes.push_back(path + ": the checkpoint after episode " + std::to_string(k) +
                          " has episodes missing before it; skipped");
      continue;
    }
    try {
      const std::optional<db::CheckpointRow> row = db.checkpoint(run->id, k);
      if (!row) continue;
      ExperimentCheckpoint& c = out.checkpoint;
      const std::string origin = path + " (checkpoint after episode " + std::to_string(k) + ")";
      const ConfigNode n = ConfigNode::parse(row->state, origin);
      n.expect_keys({"format", "version", "episode", "learned_s", "wall_s", "learner_run",
                     "have_best", "best", "best_actor", "report", "fit_mse", "finalists",
                     "rolled_back", "average"});
      if (n.string("format") != kStateFormat)
        n.at("format").fail("expected " + std::string(kStateFormat));
      n.integer("version", kStateVersion, kStateVersion);
      if (n.integer("episode", 0, 1 << 30) != k)
        n.at("episode").fail("expected " + std::to_string(k));
      c.episode = k;
      c.learned_s = n.number("learned_s", 0, 1e12);
      c.wall_s = n.number("wall_s", 0, 1e12);
      c.learner_run = n.at("learner_run").json();
      c.have_best = n.boolean("have_best");
      if (c.have_best) c.best = TestRecord::from_config(n.at("best"));
      c.best_actor = n.at("best_actor").json();
      c.finalists.clear();
      if (n.has("finalists")) {  // absent: none (a run without a re-test)
        const ConfigNode fs = n.at("finalists");
        fs.expect_array();
        for (std::size_t i = 0; i < fs.size(); ++i) {
          fs.at(i).expect_keys({"test", "actor"});
          c.finalists.emplace_back(TestRecord::from_config(fs.at(i).at("test")),
                                   fs.at(i).at("actor").json());
        }
      }
      // absent: no average (learn.average_episodes 0); its shape is checked as the run resumes
      c.average = n.has("average") ? n.at("average").json() : nlohmann::json();
      c.report = n.at("report").json();
      c.fit_mse = n.number("fit_mse", 0, 1e300);
      c.learner = ConfigNode::parse(row->learner, origin + " learner").json();
      // the replay database's shape, version and checksum, before the robot starts
      ReplayBuffer(out.cfg.learner.replay_capacity, out.cfg.state_dim(), 8)
          .deserialize(row->replay);
      c.replay = row->replay;
      c.episodes.clear();
      for (const db::EpisodeRow& e : episodes)
        if (e.episode <= k) c.episodes.push_back(from_row(e));
      c.tests.clear();
      for (const db::TestRow& t : tests)
        if (t.episode <= k) c.tests.push_back(from_row(t));
      // the tests after which learn.rollback_after went back to the best (absent: none)
      if (n.has("rolled_back")) {
        const ConfigNode rb = n.at("rolled_back");
        rb.expect_array();
        for (std::size_t i = 0; i < rb.size(); ++i) {
          const long long e = rb.at(i).as_integer(0, 1 << 30);
          for (TestRecord& t : c.tests)
            if (t.episode == e) t.rolled_back = true;
        }
      }
      c.policy = InversePolicy::parse(*policy, path + " (the fitted policy)");
      c.dataset = dataset_from(*dataset, dir);
      found = true;
      break;
    } catch (const std::exception& e) {
      std::string m = e.what();
      if (m.find(path) == std::string::npos)
        m = path + ": the checkpoint after episode " + std::to_string(k) + ": " + m;
      out.notes.push_back(m + "; an older checkpoint is tried");
    }
  }
  out.from_start = !found;
  const int from = found ? out.checkpoint.episode : 0;
  // the rows after the checkpoint go (at most the episode the crash interrupted had none:
  // its row commits with its checkpoint), and the resume is recorded, in one transaction
  db.rewind(run->id, found ? from : -1);
  s->have_artifacts_ = found;
  s->episodes_stored_ = found ? out.checkpoint.episodes.size() : 0;
  s->tests_stored_ = found ? out.checkpoint.tests.size() : 0;
  return s;
}

// a checkpoint's loop state as stored (table checkpoints, column state)
std::string ExperimentStore::state_of(const ExperimentCheckpoint& c) {
  nlohmann::json state = nlohmann::json({{"format", kStateFormat},
                                         {"version", kStateVersion},
                                         {"episode", c.episode},
                                         {"learned_s", c.learned_s},
                                         {"wall_s", c.wall_s},
                                         {"learner_run", c.learner_run},
                                         {"have_best", c.have_best},
                                         {"best", c.best.to_json()},
                                         {"best_actor", c.best_actor},
                                         {"report", c.report},
                                         {"fit_mse", c.fit_mse}});
  nlohmann::json rolled_back = nlohmann::json::array();
  for (const TestRecord& t : c.tests)
    if (t.rolled_back) rolled_back.push_back(t.episode);
  if (!rolled_back.empty()) state["rolled_back"] = rolled_back;
  if (!c.finalists.empty()) {
    nlohmann::json fs = nlohmann::json::array();
    for (const auto& [t, a] : c.finalists) fs.push_back({{"test", t.to_json()}, {"actor", a}});
    state["finalists"] = fs;
  }
  if (!c.average.is_null()) state["average"] = c.average;
  return state.dump();
}

// the episodes and tests since the previous checkpoint (with an interval, several episodes)
// commit with this one, in one transaction
bool ExperimentStore::checkpoint(const ExperimentCheckpoint& c, std::string* why) {
  try {
    if (!have_artifacts_) {
      db_->put_artifact(run_, "policy", policy_bytes(c.policy, dir_));
      db_->put_artifact(run_, "dataset", dataset_bytes(c.dataset, robot_, dir_));
      have_artifacts_ = true;
    }
    std::vector<db::EpisodeRow> episodes;
    for (std::size_t i = episodes_stored_; i < c.episodes.size(); ++i)
      episodes.push_back(episode_row(c.episodes[i]));
    std::vector<db::TestRow> tests;
    for (std::size_t i = tests_stored_; i < c.tests.size(); ++i)
      tests.push_back(test_row(c.tests[i]));
    db::CheckpointRow ck;
    ck.episode = c.episode;
    ck.learner = c.learner.dump();
    ck.replay = c.replay;
    ck.state = state_of(c);
    db_->commit_episodes(run_, episodes, tests, ck);
    episodes_stored_ = c.episodes.size();
    tests_stored_ = c.tests.size();
    return true;
  } catch (const std::exception& e) {
    if (why) *why = e.what();
    return false;
  }
}

void ExperimentStore::finish(bool ok, const nlohmann::json& report) {
  db_->finish_run(run_, ok ? "finished" : "failed", report);
}

std::vector<int> ExperimentStore::resumed() { return db_->resumes(run_); }

}  // namespace bipedlab
