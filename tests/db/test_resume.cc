// SIGKILL + resume (docs/experiment-db.md): a seeded tiny experiment runs as a child
// `bipedlab --headless experiment`, is killed once its database holds ≥ 2 episodes, and
// `--resume DIR` finishes it on a fresh embedded robot. The episodes are 1..N without gaps or
// duplicates, at most the interrupted episode was lost, and report.json's totals are the sums
// over the database's episodes. Resumes with another config or seed, and of a finished run, are
// refused with exit 2 naming the difference. --checkpoint-every: a long interval writes only the
// first and the last checkpoint, and the run's results are those of a checkpoint per episode.
#include <gtest/gtest.h>
#include <signal.h>
#include <sys/wait.h>
#include <unistd.h>

#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <fstream>
#include <string>
#include <thread>
#include <vector>

#include "db/experiment_db.h"
#include "tests/db/support.h"

using namespace bipedlab::db;
using bipedlab::db::test::read_file;
using bipedlab::db::test::temp_dir;
using bipedlab::db::test::write_file;

namespace {

const std::string kBinary = std::string(BIPEDLAB_BINARY_DIR) + "/app/bipedlab";

// lighter than tests/app's light experiment: 5 learning episodes of 4 s, a 1 s test after each,
// the two best tested actors re-tested once at the end for 1.5 s each (learn.retest.s), the
// actor back to the best after every test below it (learn.rollback_after 1), the tests walking
// the average of the actors at the episode ends (learn.average_episodes; 50: the plain mean here);
// the learner's state with the heading feature (learn.state_heading: 48 entries in the replay
// database and the checkpoints' networks)
const char* kConfig = R"({
  "seed": 5,
  "record": {"cycles": 2, "runs": 1},
  "fit": {"augment": 0, "mse": 3},
  "check_s": 2,
  "learn": {"minutes": 0.3333333333333333, "episode_s": 4, "test_every": 1, "test_s": 1,
            "retest": {"finalists": 2, "runs": 1, "s": 1.5}, "rollback_after": 1,
            "average_episodes": 50, "state_heading": true,
            "learner": {"cap": 1, "actor_hidden": 20, "critic_hidden": 40,
                        "replay_capacity": 1500}},
  "eval": {"short_s": 1, "long_s": 1}
})";

// the child `bipedlab args...` with stderr to err_file; returns its pid
pid_t spawn(const std::vector<std::string>& args, const std::string& err_file) {
  const pid_t pid = ::fork();
  if (pid == 0) {
    std::FILE* e = std::freopen(err_file.c_str(), "w", stderr);
    std::FILE* o = std::freopen("/dev/null", "w", stdout);
    (void)e;
    (void)o;
    std::vector<char*> argv;
    argv.push_back(const_cast<char*>(kBinary.c_str()));
    for (const std::string& a : args) argv.push_back(const_cast<char*>(a.c_str()));
    argv.push_back(nullptr);
    ::execv(kBinary.c_str(), argv.data());
    std::_Exit(127);
  }
  return pid;
}

int wait_exit(pid_t pid) {
  int st = 0;
  ::waitpid(pid, &st, 0);
  return WIFEXITED(st) ? WEXITSTATUS(st) : 128 + WTERMSIG(st);
}

int run(const std::vector<std::string>& args, const std::string& err_file) {
  return wait_exit(spawn(args, err_file));
}

// the episodes of the newest run (0 while the database is not there yet)
std::size_t episodes_in(const std::string& path) {
  if (::access(path.c_str(), F_OK) != 0) return 0;
  try {
    auto d = ExperimentDb::open(path, false);
    const auto r = d->last_run();
    return r ? d->episodes(r->id).size() : 0;
  } catch (const DbError&) {
    return 0;  // being created
  }
}

}  // namespace

TEST(ExperimentResume, SigkillThenResumeCountsTheWholeRunOnce) {
  const std::string dir = temp_dir("bipedlab-resume"), out = dir + "/run", cfg = dir + "/tiny.json";
  const std::string db = out + "/experiment.db", err = dir + "/stderr.txt";
  write_file(cfg, kConfig);
  const auto t0 = std::chrono::steady_clock::now();

  // the run, killed once two episodes are committed (a checkpoint after every episode: this
  // tiny run takes less than the default interval)
  const pid_t pid = spawn(
      {"--headless", "experiment", cfg, "--out", out, "--quiet", "--checkpoint-every", "0"}, err);
  ASSERT_GT(pid, 0);
  bool killed = false;
  for (int i = 0; i < 1200 && !killed; ++i) {  // 60 s at most
    if (episodes_in(db) >= 2) {
      ASSERT_EQ(::kill(pid, SIGKILL), 0);
      killed = true;
    } else {
      int st = 0;
      if (::waitpid(pid, &st, WNOHANG) == pid) FAIL() << "the run ended early: " << read_file(err);
      std::this_thread::sleep_for(std::chrono::milliseconds(50));
    }
  }
  ASSERT_TRUE(killed) << "no 2 episodes in 60 s: " << read_file(err);
  EXPECT_EQ(wait_exit(pid), 128 + SIGKILL);
  const double t_kill =
      std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();

  // what the crash left: its newest checkpoint is its last episode's (one transaction)
  std::size_t n_before = 0;
  {
    auto d = ExperimentDb::open(db, false);
    const auto r = d->last_run();
    ASSERT_TRUE(r.has_value());
    EXPECT_EQ(r->status, "running");
    n_before = d->episodes(r->id).size();
    ASSERT_GE(n_before, 2u);
    const std::vector<int> cks = d->checkpoint_episodes(r->id);
    ASSERT_FALSE(cks.empty());
    EXPECT_EQ(cks.front(), int(n_before));
  }
  EXPECT_FALSE(::access((out + "/report.json").c_str(), F_OK) == 0);

  // a resume with another config or seed: exit 2, the key named, nothing changed
  const std::string other = dir + "/other.json";
  std::string text = kConfig;
  text.replace(text.find("\"episode_s\": 4"), 14, "\"episode_s\": 5");
  write_file(other, text);
  EXPECT_EQ(run({"--headless", "experiment", "--resume", out, other}, err), 2);
  const std::string why = read_file(err);
  EXPECT_NE(why.find("learn.episode_s: stored 4"), std::string::npos) << why;
  EXPECT_NE(why.find("given 5"), std::string::npos) << why;
  EXPECT_EQ(run({"--headless", "experiment", "--resume", out, "--seed", "6"}, err), 2);
  EXPECT_NE(read_file(err).find("seed: stored 5, given 6"), std::string::npos) << read_file(err);
  // … or another estimator than the run walked with (the default one)
  const std::string rolling =
      std::string(BIPEDLAB_SOURCE_RESOURCES) + "/robot/estimator-rolling.json";
  EXPECT_EQ(run({"--headless", "experiment", "--resume", out, "--estimator", rolling}, err), 2);
  EXPECT_NE(read_file(err).find("estimator: stored '', given"), std::string::npos)
      << read_file(err);
  EXPECT_EQ(run({"--headless", "experiment", "--resume", out, cfg, "--estimator", rolling}, err),
            2);
  EXPECT_NE(read_file(err).find("estimator: stored"), std::string::npos) << read_file(err);
  // a new run into the directory without --force: refused (it holds an interrupted run)
  EXPECT_EQ(run({"--headless", "experiment", cfg, "--out", out}, err), 2);
  EXPECT_NE(read_file(err).find("--resume"), std::string::npos) << read_file(err);

  // the resume, with the same config file given again
  ASSERT_EQ(run({"--headless", "experiment", "--resume", out, cfg, "--quiet"}, err), 0)
      << read_file(err);
  const double t_done =
      std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
  const nlohmann::json rep = nlohmann::json::parse(read_file(out + "/report.json"));
  auto d = ExperimentDb::open(db, false);
  const auto r = d->last_run();
  ASSERT_TRUE(r.has_value());
  EXPECT_EQ(r->status, "finished");
  const std::vector<EpisodeRow> eps = d->episodes(r->id);
  const std::vector<TestRow> tests = d->tests(r->id);
  ASSERT_GT(eps.size(), n_before);
  // 1..N, no gaps, no duplicates; resumed right after the last committed episode
  for (std::size_t i = 0; i < eps.size(); ++i) EXPECT_EQ(eps[i].episode, int(i) + 1);
  EXPECT_EQ(rep["resumed"], nlohmann::json::array({int(n_before) + 1}));
  EXPECT_EQ(d->resumes(r->id), std::vector<int>{int(n_before) + 1});
  // the report's totals are the database's
  int falls = 0;
  double learned = 0.0;  // the end of the learning's last episode or test
  for (const EpisodeRow& e : eps) {
    falls += e.fell ? 1 : 0;
    learned = std::max(learned, e.sim_s);
  }
  for (const TestRow& t : tests) learned = std::max(learned, t.sim_s);
  double end_s = learned;  // and of the re-tests after it
  ASSERT_EQ(rep["retest"].size(), 2u);
  for (const auto& f : rep["retest"]) end_s = std::max(end_s, f["sim_s"].get<double>());
  EXPECT_EQ(rep["episodes"].get<std::size_t>(), eps.size());
  EXPECT_EQ(rep["falls_learning"].get<int>(), falls);
  EXPECT_EQ(rep["tests"].size(), tests.size());
  EXPECT_NEAR(rep["learning_sim_minutes"].get<double>() * 60.0, end_s, 1e-6);
  EXPECT_NEAR(rep["learning_sim_minutes"].get<double>(), 1.0 / 3.0, 0.01);
  // the learning episodes' minutes are the committed episodes' steps (before and after the kill),
  // the tests' the rest
  long long steps = 0;
  for (const EpisodeRow& e : eps) steps += e.steps;
  EXPECT_NEAR(rep["learning_episodes_sim_minutes"].get<double>(), double(steps) * 0.01 / 60.0,
              1e-9);
  EXPECT_NEAR(
      rep["learning_episodes_sim_minutes"].get<double>() + rep["tests_sim_minutes"].get<double>(),
      rep["learning_sim_minutes"].get<double>(), 1e-9);
  EXPECT_GT(rep["tests_sim_minutes"].get<double>(), 0.0);
  // consecutive: each episode starts where the previous one (and its test) ended
  for (std::size_t i = 0; i < eps.size(); ++i)
    EXPECT_NEAR(eps[i].sim_s - (i ? eps[i - 1].sim_s : 0.0), eps[i].steps * 0.01, 1.0 + 1e-6);
  // the finalists survived the kill: the re-tested actors are the two best tests of the whole
  // run (a test that fell ranks below; a tie keeps the earlier), the selection the better re-test
  std::vector<std::size_t> order(tests.size());
  for (std::size_t i = 0; i < order.size(); ++i) order[i] = i;
  std::stable_sort(order.begin(), order.end(), [&](std::size_t a, std::size_t b) {
    if (tests[a].fell != tests[b].fell) return !tests[a].fell;
    return tests[a].score > tests[b].score;
  });
  ASSERT_GE(order.size(), 2u);
  EXPECT_EQ(rep["retest"][0]["episode"].get<int>(), tests[order[0]].episode);
  EXPECT_EQ(rep["retest"][1]["episode"].get<int>(), tests[order[1]].episode);
  const auto& f0 = rep["retest"][0];
  const auto& f1 = rep["retest"][1];
  // each re-test walks retest.s (1.5 s, not test_s) unless it fell, after the learning's last
  // episode or test; this seed's first finalist does not fall
  ASSERT_FALSE(f0["fell"].get<bool>());
  EXPECT_NEAR(f0["sim_s"].get<double>() - learned, 1.5, 1e-6);
  EXPECT_LE(f1["sim_s"].get<double>() - f0["sim_s"].get<double>(), 1.5 + 1e-6);
  if (!f1["fell"].get<bool>()) {
    EXPECT_NEAR(f1["sim_s"].get<double>() - f0["sim_s"].get<double>(), 1.5, 1e-6);
  }
  const bool second =
      f0["fell"] != f1["fell"] ? f0["fell"].get<bool>() : f1["mean_score"] > f0["mean_score"];
  EXPECT_EQ(rep["selected_by"], "retest");
  EXPECT_EQ(rep["selected_test_episode"], (second ? f1 : f0)["episode"]);
  // the rollbacks survived the kill: each test below the best of the tests before it (a fall
  // ranks below; a tie keeps the earlier) is marked, as the whole run's fold gives
  {
    std::size_t best = 0;
    int marked = 0;
    for (std::size_t i = 0; i < tests.size(); ++i) {
      const bool better =
          i == 0 ||
          (tests[i].fell != tests[best].fell ? !tests[i].fell : tests[i].score > tests[best].score);
      if (better) best = i;
      const bool expect = !better;
      EXPECT_EQ(rep["tests"][i].value("rolled_back", false), expect) << "test " << i;
      marked += expect ? 1 : 0;
    }
    EXPECT_EQ(rep["rollbacks"].get<int>(), marked);
  }
  // the average survived the kill: the last checkpoint's holds the actors at the start and at
  // every episode end since the last rollback (which restarts it from the actor it goes back
  // to), across the kill and the resume
  {
    int since = 0;  // the episode of the last rollback (0: none)
    for (std::size_t i = 0; i < tests.size(); ++i)
      if (rep["tests"][i].value("rolled_back", false)) since = tests[i].episode;
    const std::optional<CheckpointRow> last = d->checkpoint(r->id, int(eps.size()));
    ASSERT_TRUE(last.has_value());
    const nlohmann::json state = nlohmann::json::parse(last->state);
    ASSERT_TRUE(state.contains("average")) << last->state.substr(0, 200);
    EXPECT_EQ(state["average"]["window"].get<int>(), 50);
    EXPECT_EQ(state["average"]["count"].get<long long>(), long(eps.size()) - since + 1)
        << "last rollback after episode " << since;
  }
  // the run's report in the database is report.json's
  EXPECT_EQ(r->report["episodes"], rep["episodes"]);
  const std::string csv = read_file(out + "/episodes.csv");
  EXPECT_EQ(std::count(csv.begin(), csv.end(), '\n'), long(eps.size()) + 1);

  // a finished run: nothing to resume
  EXPECT_EQ(run({"--headless", "experiment", "--resume", out}, err), 2);
  EXPECT_NE(read_file(err).find("finished"), std::string::npos) << read_file(err);
  std::printf(
      "killed after %.1f s with %zu episodes; resumed and finished at %.1f s, %zu "
      "episodes\n",
      t_kill, n_before, t_done, eps.size());
  d.reset();
  for (const char* f : {"/run/experiment.db", "/run/experiment.db-wal", "/run/experiment.db-shm"})
    std::remove((dir + f).c_str());
  (void)std::system(("rm -rf '" + dir + "'").c_str());
}

namespace {

// the tiny experiment run to its end into dir/name with --checkpoint-every `every`
void run_tiny(const std::string& dir, const std::string& name, const std::string& every) {
  const std::string cfg = dir + "/tiny.json", err = dir + "/" + name + ".err";
  write_file(cfg, kConfig);
  ASSERT_EQ(run({"--headless", "experiment", cfg, "--out", dir + "/" + name, "--quiet",
                 "--checkpoint-every", every},
                err),
            0)
      << read_file(err);
}

// report.json without what depends on the wall clock and the directory
nlohmann::json results_of(const std::string& out) {
  nlohmann::json r = nlohmann::json::parse(read_file(out + "/report.json"));
  for (const char* k : {"wall_seconds", "checkpoints", "checkpoint_wall_seconds",
                        "checkpoint_writer_seconds", "out", "database"})
    r.erase(k);
  return r;
}

}  // namespace

TEST(ExperimentResume, ALongCheckpointIntervalWritesOnlyTheRequiredOnesWithTheSameResults) {
  const std::string dir = temp_dir("bipedlab-interval");
  run_tiny(dir, "every", "0");
  run_tiny(dir, "long", "3600");
  // the checkpoints: every episode's (the newest two kept), or the first and the last only
  const nlohmann::json every = nlohmann::json::parse(read_file(dir + "/every/report.json"));
  const nlohmann::json lng = nlohmann::json::parse(read_file(dir + "/long/report.json"));
  const int n = every["episodes"].get<int>();
  ASSERT_GE(n, 3);
  EXPECT_EQ(every["checkpoints"].get<int>(), n + 1);
  EXPECT_EQ(lng["checkpoints"].get<int>(), 2);
  auto de = ExperimentDb::open(dir + "/every/experiment.db", false);
  auto dl = ExperimentDb::open(dir + "/long/experiment.db", false);
  const long long re = de->last_run()->id, rl = dl->last_run()->id;
  EXPECT_EQ(de->checkpoint_episodes(re), (std::vector<int>{n, n - 1}));
  EXPECT_EQ(dl->checkpoint_episodes(rl), (std::vector<int>{n, 0}));
  // every episode's and test's row committed (with the last checkpoint), as with every episode's
  const std::vector<EpisodeRow> ee = de->episodes(re), el = dl->episodes(rl);
  ASSERT_EQ(el.size(), ee.size());
  for (std::size_t i = 0; i < ee.size(); ++i) {
    EXPECT_EQ(el[i].episode, int(i) + 1);
    EXPECT_EQ(el[i].reward_sum, ee[i].reward_sum) << "episode " << i + 1;
    EXPECT_EQ(el[i].steps, ee[i].steps) << "episode " << i + 1;
  }
  EXPECT_EQ(dl->tests(rl).size(), de->tests(re).size());
  // the newest checkpoint is the same state
  EXPECT_EQ(dl->checkpoint(rl, n)->learner, de->checkpoint(re, n)->learner);
  EXPECT_EQ(dl->checkpoint(rl, n)->replay, de->checkpoint(re, n)->replay);
  // the results
  EXPECT_EQ(results_of(dir + "/long"), results_of(dir + "/every"));
  for (const char* f : {"episodes.csv", "policy_initial.json", "policy_optimized.json"})
    EXPECT_EQ(read_file(dir + "/long/" + f), read_file(dir + "/every/" + f)) << f;
  de.reset();
  dl.reset();
  (void)std::system(("rm -rf '" + dir + "'").c_str());
}
