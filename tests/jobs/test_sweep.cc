// the sweep command on Open MPI (jobs/sweep.h, docs/sweep.md), run as a user runs it: a 2-rank
// sweep gives the union of the single experiments' results (the same jobs, each job's report
// equal to `bipedlab --headless experiment` alone with its config and seed), and a bad sweep
// file is refused before any rank starts work, with exit 2 (also under mpirun)
#include <gtest/gtest.h>
#include <sys/stat.h>
#include <sys/wait.h>

#include <cstdlib>
#include <fstream>
#include <map>
#include <nlohmann/json.hpp>
#include <set>
#include <sstream>
#include <string>

#include "db/experiment_db.h"
#include "jobs/sweep.h"

namespace {

using json = nlohmann::json;

// run a shell command line; its exit status, its stderr in *err
int run(const std::string& cmd, std::string* err = nullptr) {
  // this process's own file: ctest runs the sweep tests side by side
  const std::string log = std::string(::testing::TempDir()) + "/sweep-test-stderr-" +
                          std::to_string(::getpid()) + ".txt";
  const int rc = std::system((cmd + " 2>" + log + " >/dev/null").c_str());
  if (err) {
    std::ifstream f(log);
    std::stringstream s;
    s << f.rdbuf();
    *err = s.str();
  }
  return WIFEXITED(rc) ? WEXITSTATUS(rc) : -1;
}

std::string read(const std::string& path) {
  std::ifstream f(path);
  std::stringstream s;
  s << f.rdbuf();
  return s.str();
}

json read_json(const std::string& path) {
  const std::string t = read(path);
  if (t.empty()) ADD_FAILURE() << path << ": missing or empty";
  return t.empty() ? json() : json::parse(t);
}

bool exists(const std::string& p) {
  struct stat st {};
  return ::stat(p.c_str(), &st) == 0;
}

void write(const std::string& path, const std::string& text) { std::ofstream(path) << text; }

const std::string kBin = BIPEDLAB_BIN;
// as root Open MPI wants --allow-run-as-root; --oversubscribe: more ranks than free cores is fine
const std::string kMpirun = std::string(MPIEXEC) + " --allow-run-as-root --oversubscribe";

// a tiny experiment (about a second of CPU): one short recording, a loose fit, 3 s of learning,
// 1 s walks
const char* kTinyBase = R"({"record": {"cycles": 1, "runs": 1},
  "fit": {"augment": 0, "mse": 5, "hidden": 30}, "check_s": 1,
  "learn": {"minutes": 0.05, "episode_s": 1.5,
            "learner": {"cap": 1, "actor_hidden": 10, "critic_hidden": 20}},
  "eval": {"short_s": 1, "long_s": 1}})";

class Sweep : public ::testing::Test {
 protected:
  void SetUp() override {
    dir_ = std::string(::testing::TempDir()) + "/bipedlab-sweep-" +
           ::testing::UnitTest::GetInstance()->current_test_info()->name();
    ASSERT_EQ(std::system(("rm -rf " + dir_ + " && mkdir -p " + dir_).c_str()), 0);
    // a fresh user with a key file (made here: two commands started at once that both create
    // it race in load_or_create_key, one of them failing with ENOENT)
    ::setenv("XDG_CONFIG_HOME", (dir_ + "/config").c_str(), 1);
    ASSERT_EQ(
        std::system(("mkdir -p -m 700 " + dir_ + "/config/bipedlab && printf '%064x\\n' 7 > " +
                     dir_ + "/config/bipedlab/key && chmod 600 " + dir_ + "/config/bipedlab/key")
                        .c_str()),
        0);
  }
  std::string dir_;
};

TEST_F(Sweep, TwoRanksGiveTheUnionOfTheSingleRuns) {
  const json base = json::parse(kTinyBase);
  const json patches = {{"plain", json::object()},
                        {"wide", {{"learn", {{"sigma_deg", 2.0}, {"action_range_deg", 3}}}}}};
  const std::vector<int> seeds = {3};
  write(dir_ + "/sweep.json",
        json({{"base", base}, {"configs", patches}, {"seeds", seeds}}).dump(2));
  // the sweep, and meanwhile each job alone, as `bipedlab --headless experiment CONFIG --seed K`
  // (the single runs in the background: the worker and they share the two cores)
  std::string line;
  for (const auto& [name, patch] : patches.items()) {
    json cfg = base;
    cfg.merge_patch(patch);
    write(dir_ + "/" + name + ".json", cfg.dump(2));
    line += kBin + " --headless experiment " + dir_ + "/" + name + ".json --seed " +
            std::to_string(seeds[0]) + " --out " + dir_ + "/single-" + name + " --quiet 2>" + dir_ +
            "/single-" + name + ".err & pids=\"$pids $!\"; ";
  }
  // rank 0 and the worker in different directories, the sweep file and the output given
  // relative to rank 0's: the worker sees neither (as on another host without a shared file
  // system) and must not need them
  line += "mkdir -p " + dir_ + "/worker && cd " + dir_ + " && " + kMpirun + " -np 1 --wdir " +
          dir_ + " " + kBin + " --headless sweep sweep.json --out out : -np 1 --wdir " + dir_ +
          "/worker " + kBin +
          " --headless sweep sweep.json --out out; rc=$?; for p in $pids; do wait $p || rc=10; "
          "done; exit $rc";
  std::string err;
  ASSERT_EQ(run("bash -c '" + line + "'", &err), 0)
      << err << read(dir_ + "/single-plain.err") << read(dir_ + "/single-wide.err");
  const json summary = read_json(dir_ + "/out/sweep.json");
  EXPECT_EQ(summary["jobs"], 2);
  EXPECT_EQ(summary["jobs_ok"], 2);
  EXPECT_EQ(summary["complete"], true);
  EXPECT_EQ(summary["ranks"], 2);
  EXPECT_TRUE(exists(dir_ + "/out/sweep.png"));
  EXPECT_FALSE(exists(dir_ + "/worker/out")) << "a worker wrote output";
  // the jobs: configs × seeds, each once, run by the worker (rank 1)
  std::set<std::pair<std::string, int>> jobs;
  for (const json& r : summary["runs"]) {
    EXPECT_TRUE(jobs.insert({r["config"].get<std::string>(), r["seed"].get<int>()}).second);
    EXPECT_EQ(r["rank"], 1);
  }
  EXPECT_EQ(jobs, (std::set<std::pair<std::string, int>>{{"plain", 3}, {"wide", 3}}));
  for (const auto& [name, seed] : jobs) {
    const std::string single = dir_ + "/single-" + name;
    const std::string run_dir = dir_ + "/out/runs/" + name + "/seed-" + std::to_string(seed);
    const json a = read_json(single + "/report.json");
    const json b = read_json(run_dir + "/report.json");
    ASSERT_TRUE(a.is_object() && b.is_object());
    // every figure of the run equals the single run's; only the wall time and the fields that
    // name where and how it ran differ (the single run's own database: its checkpoints, resumes)
    static const std::set<std::string> kWhereItRan = {
        "wall_seconds", "command", "config", "out", "database", "resumed", "checkpoints",
        // the control path's wait for the checkpoints, the writer thread's time
        "checkpoint_wall_seconds", "checkpoint_writer_seconds"};
    int compared = 0;
    for (const auto& [key, value] : a.items()) {
      if (kWhereItRan.count(key)) continue;
      ASSERT_TRUE(b.contains(key)) << name << ": " << key;
      EXPECT_EQ(b[key], value) << name << ": " << key;
      ++compared;
    }
    EXPECT_GE(compared, 18);
    for (const char* key : {"speed_initial_cm_s", "speed_optimized_cm_s", "improvement_pct", "eval",
                            "episodes", "tests", "replay_steps", "fit_mse"})
      EXPECT_TRUE(a.contains(key)) << key;
    EXPECT_EQ(read(run_dir + "/episodes.csv"), read(single + "/episodes.csv")) << name;
    EXPECT_EQ(read(run_dir + "/policy_optimized.json"), read(single + "/policy_optimized.json"))
        << name;
    for (const char* f : {"learning_curve.png", "before_after.png", "pca.png"})
      EXPECT_TRUE(exists(run_dir + "/" + f)) << name << ": " << f;
    // the comparison report: one seed, so the mean is the run's figure and the std 0
    const json& st = summary["configs"][name]["speed_optimized_cm_s"];
    EXPECT_EQ(st["n"], 1);
    EXPECT_EQ(st["mean"], a["speed_optimized_cm_s"]) << name;
    EXPECT_EQ(st["std"], 0.0);
    EXPECT_EQ(summary["configs"][name]["improvement_pct"]["mean"], a["improvement_pct"]) << name;
  }
  // rank 0 wrote each job into the experiment database (the last one here: job 2)
  {
    auto db = bipedlab::db::ExperimentDb::open(dir_ + "/out/experiment.db", false);
    const auto last = db->last_run();
    ASSERT_TRUE(last.has_value());
    EXPECT_EQ(last->id, 2);
    EXPECT_EQ(last->status, "finished");
    EXPECT_EQ(last->seed, 3u);
    EXPECT_FALSE(last->machine.empty());
    EXPECT_EQ(last->report["config"], "wide");
    EXPECT_EQ(last->report["speed_optimized_cm_s"],
              read_json(dir_ + "/single-wide/report.json")["speed_optimized_cm_s"]);
    EXPECT_TRUE(db->artifact(last->id, "policy").has_value());
    // its episodes and test episodes are rows, the same as the single run's own database has
    auto single = bipedlab::db::ExperimentDb::open(dir_ + "/single-wide/experiment.db", false);
    const auto single_run = single->last_run();
    ASSERT_TRUE(single_run.has_value());
    const auto eps = db->episodes(last->id), single_eps = single->episodes(single_run->id);
    ASSERT_FALSE(eps.empty());
    ASSERT_EQ(eps.size(), single_eps.size());
    for (std::size_t i = 0; i < eps.size(); ++i) {
      EXPECT_EQ(eps[i].episode, single_eps[i].episode);
      EXPECT_EQ(eps[i].reward_sum, single_eps[i].reward_sum) << "episode " << eps[i].episode;
      EXPECT_EQ(eps[i].fell, single_eps[i].fell);
    }
    EXPECT_EQ(db->tests(last->id).size(), single->tests(single_run->id).size());
  }
  // a second sweep into the same directory is refused without --force, before any work
  EXPECT_EQ(run(kBin + " --headless sweep " + dir_ + "/sweep.json --out " + dir_ + "/out", &err),
            2);
  EXPECT_TRUE(exists(dir_ + "/out/experiment.db"));
  EXPECT_NE(err.find("holds a previous sweep"), std::string::npos) << err;
}

TEST_F(Sweep, ABadSweepFileIsRefusedBeforeAnyWork) {
  const std::string base = kTinyBase;
  struct Case {
    const char* name;
    std::string text;
    const char* says;
  };
  const std::vector<Case> cases = {
      {"unknown_key",
       R"({"base": )" + base + R"(, "configs": {"a": {}}, "seeds": [1], "sedes": 2})", "sedes"},
      {"bad_override",
       R"({"base": )" + base + R"(, "configs": {"a": {"learn": {"minutes": "long"}}},
        "seeds": [1]})",
       "configs.a: learn.minutes"},
      {"unknown_override",
       R"({"base": )" + base + R"(, "configs": {"a": {"lern": {}}}, "seeds": [1]})", "lern"},
      {"no_seeds", R"({"base": )" + base + R"(, "configs": {"a": {}}, "seeds": []})",
       "expected at least one seed"},
      {"repeated_seed", R"({"base": )" + base + R"(, "configs": {"a": {}}, "seeds": [1, 1]})",
       "appears twice"},
      {"repeated_name", R"({"base": )" + base + R"(, "configs": {"a": {}, "a": {"check_s": 1}},
        "seeds": [1]})",
       "configs: the key \"a\" appears twice"},
      {"missing_base", R"({"base": "nowhere.json", "configs": {"a": {}}, "seeds": [1]})",
       "nowhere.json"},
      {"bad_name", R"({"base": )" + base + R"(, "configs": {"../x": {}}, "seeds": [1]})",
       "configuration name"},
      {"missing_estimator",
       R"({"base": )" + base +
           R"(, "configs": {"a": {}}, "seeds": [1], "estimator": "no-est.json"})",
       "no-est.json: cannot open file"},
      {"not_json", R"({"base": )", "bad.json"},
  };
  std::string err;
  for (const Case& c : cases) {
    const std::string file = dir_ + "/" + c.name + ".json";
    write(file, c.text);
    if (std::string(c.name) == "not_json") write(dir_ + "/bad.json", c.text);
    const std::string f = std::string(c.name) == "not_json" ? dir_ + "/bad.json" : file;
    const std::string out = dir_ + "/out-" + c.name;
    EXPECT_EQ(run(kBin + " --headless sweep " + f + " --out " + out, &err), 2) << c.name;
    EXPECT_NE(err.find(c.says), std::string::npos) << c.name << ": " << err;
    EXPECT_FALSE(exists(out)) << c.name << ": the output directory was made";
  }
  // under mpirun: every rank exits 2, rank 0 alone says why, in one line
  const std::string out = dir_ + "/out-mpi";
  EXPECT_EQ(run(kMpirun + " -np 2 " + kBin + " --headless sweep " + dir_ + "/bad_override.json" +
                    " --out " + out,
                &err),
            2);
  EXPECT_NE(err.find("configs.a: learn.minutes"), std::string::npos) << err;
  std::size_t lines = 0;
  for (std::size_t p = err.find("bipedlab:"); p != std::string::npos;
       p = err.find("bipedlab:", p + 1))
    ++lines;
  EXPECT_EQ(lines, 1u) << err;
  EXPECT_FALSE(exists(out));
  // the command line
  EXPECT_EQ(run(kBin + " --headless sweep " + dir_ + "/no_seeds.json", &err), 2);
  EXPECT_NE(err.find("--out DIR is required"), std::string::npos) << err;
  EXPECT_EQ(run(kBin + " --headless sweep --out " + out, &err), 2);
  EXPECT_NE(err.find("expected one sweep FILE"), std::string::npos) << err;
  EXPECT_EQ(
      run(kBin + " --headless sweep " + dir_ + "/no_seeds.json" + " --out " + out + " --seed 4",
          &err),
      2);
  EXPECT_NE(err.find("--seed is not an option of sweep"), std::string::npos) << err;
}

}  // namespace

TEST(SweepFiles, TheShippedSweepFilesResolveToConfigsTheExperimentTakes) {
  // resources/sweeps/archive/*.json as a user runs them: the base found, every merged job config
  // accepted by the experiment's parser (a typo in a key would be refused here, naming it)
  const std::string path =
      std::string(BIPEDLAB_SOURCE_DIR) + "/resources/sweeps/archive/fourth_round.json";
  const bipedlab::SweepSpec s = bipedlab::SweepSpec::load(path);
  const std::vector<bipedlab::SweepJob> jobs = s.jobs();
  ASSERT_EQ(jobs.size(), 3u * 6u);
  for (const bipedlab::SweepJob& j : jobs) {
    const bipedlab::ExperimentConfig c = s.job_config(j);
    EXPECT_EQ(c.seed, j.seed);
    // the overrides reach the experiment; quick.json's own keys stay where not overridden
    EXPECT_EQ(c.actor_structure, j.config == "quick" ? "full" : "own_joints") << j.config;
    EXPECT_EQ(c.learner.sde_period, j.config == "quick" ? 0 : 20) << j.config;
    EXPECT_EQ(c.finalists, j.config == "V1" ? 3 : 0) << j.config;
    EXPECT_EQ(c.action_repeat, 10) << j.config;
    EXPECT_EQ(c.estimator, "") << j.config;
  }
  EXPECT_EQ(s.estimator, "");  // the robot's default estimator
  // the fifth round: quick-sde.json with the rolling-contact estimator
  const bipedlab::SweepSpec f = bipedlab::SweepSpec::load(
      std::string(BIPEDLAB_SOURCE_DIR) + "/resources/sweeps/archive/fifth_round.json");
  ASSERT_EQ(f.jobs().size(), 3u * 6u);
  EXPECT_NE(f.estimator.find("estimator-rolling.json"), std::string::npos) << f.estimator;
  EXPECT_EQ(bipedlab::EstimatorConfig::load(f.estimator).contact, bipedlab::FootContact::kRolling);
  EXPECT_EQ(bipedlab::SweepSpec::from_json(f.to_json()).estimator, f.estimator);
  for (const bipedlab::SweepJob& j : f.jobs()) {
    const bipedlab::ExperimentConfig c = f.job_config(j);
    EXPECT_EQ(c.learner.sde_period, 20) << j.config;
    EXPECT_EQ(c.estimator, f.estimator) << j.config;  // stored with each run
    EXPECT_DOUBLE_EQ(c.learn_minutes, j.config == "Q" ? 5.0 : 45.0) << j.config;
    EXPECT_EQ(c.finalists, j.config == "Q" ? 0 : 3) << j.config;
    EXPECT_DOUBLE_EQ(c.reward.a_heading, j.config == "LH" ? 1.0 : 0.0) << j.config;
  }
  // the sixth round: walk45.json (its own estimator) against other fall penalties
  const bipedlab::SweepSpec w = bipedlab::SweepSpec::load(
      std::string(BIPEDLAB_SOURCE_DIR) + "/resources/sweeps/archive/sixth_round.json");
  ASSERT_EQ(w.jobs().size(), 4u * 6u);
  EXPECT_EQ(w.estimator, "");  // the base names it
  for (const bipedlab::SweepJob& j : w.jobs()) {
    const bipedlab::ExperimentConfig c = w.job_config(j);
    EXPECT_EQ(bipedlab::EstimatorConfig::load(c.estimator).contact, bipedlab::FootContact::kRolling)
        << j.config;
    EXPECT_DOUBLE_EQ(c.learn_minutes, 45.0) << j.config;
    EXPECT_DOUBLE_EQ(c.reward.fall_penalty, j.config == "W" ? 30.0 : std::stod(j.config.substr(1)))
        << j.config;
    EXPECT_DOUBLE_EQ(c.reward.a_heading, 1.0) << j.config;
    EXPECT_EQ(c.finalists, 3) << j.config;
  }
  // a job's config is a shipped config with the job's seed
  const auto expect_shipped = [](const bipedlab::ExperimentConfig& c,
                                 bipedlab::ExperimentConfig same, const std::string& job) {
    same.seed = c.seed;
    same.learner.seed = c.learner.seed;
    EXPECT_EQ(c.to_json().dump(), same.to_json().dump()) << job;
  };
  const auto resource = [](const std::string& file) {
    return std::string(BIPEDLAB_SOURCE_DIR) + "/resources/" + file;
  };
  // the seventh round: walk45.json against the heading feature (H: walk45-heading.json), and H
  // with a fall costing 100, on twelve seeds
  const bipedlab::SweepSpec h =
      bipedlab::SweepSpec::load(resource("sweeps/archive/seventh_round.json"));
  ASSERT_EQ(h.jobs().size(), 3u * 12u);
  const bipedlab::ExperimentConfig shipped =
      bipedlab::ExperimentConfig::load(resource("experiments/archive/walk45-heading.json"));
  for (const bipedlab::SweepJob& j : h.jobs()) {
    const bipedlab::ExperimentConfig c = h.job_config(j);
    EXPECT_EQ(c.state_heading, j.config != "W") << j.config;
    EXPECT_EQ(c.state_dim(), j.config == "W" ? 47 : 48) << j.config;
    EXPECT_DOUBLE_EQ(c.reward.fall_penalty, j.config == "H100" ? 100.0 : 30.0) << j.config;
    if (j.config == "H") expect_shipped(c, shipped, j.config);
  }
  // the eighth round: W and H evaluated with five walks, HC (walk45-check.json) and HR (H with a
  // re-test of five finalists × four walks), twenty seeds
  const bipedlab::SweepSpec e =
      bipedlab::SweepSpec::load(resource("sweeps/archive/eighth_round.json"));
  ASSERT_EQ(e.jobs().size(), 4u * 20u);
  const bipedlab::ExperimentConfig checked =
      bipedlab::ExperimentConfig::load(resource("experiments/archive/walk45-check.json"));
  for (const bipedlab::SweepJob& j : e.jobs()) {
    const bipedlab::ExperimentConfig c = e.job_config(j);
    EXPECT_EQ(c.eval_runs, 5) << j.config;
    EXPECT_EQ(c.state_heading, j.config != "W") << j.config;
    EXPECT_EQ(c.check_fits, j.config == "HC" ? 4 : 1) << j.config;
    bipedlab::ExperimentConfig same = j.config == "HC" ? checked : shipped;
    if (j.config == "H" || j.config == "HR") same.eval_runs = 5;
    if (j.config == "HR") same.finalists = 5, same.retest_runs = 4;
    if (j.config != "W") expect_shipped(c, same, j.config);
  }
  // the ninth round: walk45-starts.json (S), its recording laid out as walk45-heading.json's (H:
  // the eighth round's H, five evaluation walks) and S with twice the replay steps, twenty seeds
  const bipedlab::SweepSpec n =
      bipedlab::SweepSpec::load(resource("sweeps/archive/ninth_round.json"));
  ASSERT_EQ(n.jobs().size(), 3u * 20u);
  const bipedlab::ExperimentConfig starts =
      bipedlab::ExperimentConfig::load(resource("experiments/archive/walk45-starts.json"));
  const bipedlab::ExperimentConfig cap20 =
      bipedlab::ExperimentConfig::load(resource("experiments/archive/walk45-starts-cap20.json"));
  for (const bipedlab::SweepJob& j : n.jobs()) {
    const bipedlab::ExperimentConfig c = n.job_config(j);
    bipedlab::ExperimentConfig same = j.config == "H" ? shipped : j.config == "S" ? starts : cap20;
    if (j.config == "H") same.eval_runs = 5;
    expect_shipped(c, same, j.config);
  }
  // the eleventh round: walk45-starts-cap20.json with overlap and a test every 2 (S20o), 4, 6
  // (T6o: walk45-test6.json) and 10 episodes, on twenty new seeds
  const bipedlab::SweepSpec t =
      bipedlab::SweepSpec::load(resource("sweeps/archive/eleventh_round.json"));
  ASSERT_EQ(t.jobs().size(), 4u * 20u);
  const bipedlab::ExperimentConfig test6 =
      bipedlab::ExperimentConfig::load(resource("experiments/archive/walk45-test6.json"));
  const std::map<std::string, int> test_every = {{"S20o", 2}, {"T4o", 4}, {"T6o", 6}, {"T10o", 10}};
  for (const bipedlab::SweepJob& j : t.jobs()) {
    const bipedlab::ExperimentConfig c = t.job_config(j);
    EXPECT_GE(j.seed, 57u) << j.config;  // none of the seeds a config was chosen on
    EXPECT_TRUE(c.learner.overlap) << j.config;
    ASSERT_EQ(test_every.count(j.config), 1u) << j.config;
    bipedlab::ExperimentConfig same = test6;
    same.test_every = test_every.at(j.config);
    expect_shipped(c, same, j.config);
  }
  // the twelfth round: walk45-test6.json itself, with a test every ten episodes, and with the
  // tests walking the average of the actor over 12 and 30 episode ends, on twenty fresh seeds
  const bipedlab::SweepSpec a =
      bipedlab::SweepSpec::load(resource("sweeps/archive/twelfth_round.json"));
  ASSERT_EQ(a.jobs().size(), 4u * 20u);
  const std::map<std::string, std::pair<int, int>> twelfth = {// test_every, average_episodes
                                                              {"T6o", {6, 0}},
                                                              {"T10o", {10, 0}},
                                                              {"A12", {6, 12}},
                                                              {"A30", {6, 30}}};
  for (const bipedlab::SweepJob& j : a.jobs()) {
    EXPECT_GE(j.seed, 87u) << j.config;  // none of the eleventh round's seeds
    ASSERT_EQ(twelfth.count(j.config), 1u) << j.config;
    bipedlab::ExperimentConfig same = test6;
    same.test_every = twelfth.at(j.config).first;
    same.average_episodes = twelfth.at(j.config).second;
    expect_shipped(a.job_config(j), same, j.config);
  }
}
