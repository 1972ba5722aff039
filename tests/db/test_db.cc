// the experiment database (db/experiment_db.h): round trips of runs, episodes, tests and
// checkpoints; files truncated at random offsets and with random bytes overwritten open or fail
// with one line naming the file, never crash; the replay database's serialization
// (learn/experience_replay.h) and the Learner's checkpoint state (a restored learner goes on
// identically).
#include <gtest/gtest.h>
#include <unistd.h>

#include <cstdio>
#include <fstream>
#include <random>
#include <string>

#include "core/config.h"
#include "db/experiment_db.h"
#include "learn/experience_replay.h"
#include "learn/rl_learner.h"
#include "tests/db/support.h"

using namespace bipedlab;
using namespace bipedlab::db;
using bipedlab::db::test::read_file;
using bipedlab::db::test::temp_dir;
using bipedlab::db::test::write_file;

namespace {

void remove_db(const std::string& p) {
  for (const char* s : {"", "-wal", "-shm"}) std::remove((p + s).c_str());
}

EpisodeRow episode_row(int k) {
  EpisodeRow e;
  e.episode = k;
  e.sim_s = 10.0 * k;
  e.steps = 1000 + k;
  e.reward_mean = 0.1 * k - 0.3;
  e.reward_std = 0.05 * k;
  e.reward_sum = e.reward_mean * e.steps;
  e.fell = k % 3 == 0;
  e.speed_cm_s = 1.5 + 0.01 * k;
  e.actor_rate = 1e-5 * k;
  e.critic_rate = 1e-4;
  e.mean_abs_D = 0.25 + k;
  e.critic_corr = 0.5 - 0.01 * k;
  e.critic_bias = -2.0 * k;
  e.critic_ev = 0.125;
  e.actor_mean_deg = 0.75 * k;
  if (k % 2) e.extra = {{"actor_offset_deg", {0.5 * k, -1.0}}};
  return e;
}

// a replay database of n samples in episodes of 7 (x_{t+1} = next x within an episode)
ReplayBuffer filled(int capacity, int n, std::uint64_t seed, int S = 4, int A = 2) {
  ReplayBuffer db(capacity, S, A);
  std::mt19937_64 rng(seed);
  std::normal_distribution<double> g;
  auto v = [&](int m) {
    return Eigen::VectorXd(Eigen::VectorXd::NullaryExpr(m, [&] { return g(rng); }));
  };
  Eigen::VectorXd x = v(S);
  for (int t = 0; t < n; ++t) {
    Transition tr{
        x, v(A), g(rng), g(rng), v(S), t % 7 == 6 && t % 2 == 0, t % 7 == 6 && t % 2 == 1};
    if (t % 11 == 5) tr.x = v(S);  // a break
    db.add(tr);
    x = tr.ends_episode() ? v(S) : tr.x_next;
  }
  return db;
}

void expect_same(const ReplayBuffer& a, const ReplayBuffer& b) {
  ASSERT_EQ(a.size(), b.size());
  EXPECT_EQ(a.total_added(), b.total_added());
  EXPECT_EQ(a.discontinuities(), b.discontinuities());
  for (int i = 0; i < a.size(); ++i) {
    const Transition s = a.at(i), t = b.at(i);
    EXPECT_EQ(s.x, t.x) << i;
    EXPECT_EQ(s.u, t.u) << i;
    EXPECT_EQ(s.x_next, t.x_next) << i;
    EXPECT_EQ(s.log_density, t.log_density) << i;
    EXPECT_EQ(s.r, t.r) << i;
    EXPECT_EQ(s.terminal, t.terminal) << i;
    EXPECT_EQ(a.ends_episode(i), b.ends_episode(i)) << i;
  }
}

// one run with `n` episodes, tests after the even ones and checkpoints (the newest 2 kept)
long long fill_run(ExperimentDb& d, int n = 6) {
  RunRow r;
  r.config = {{"seed", 3}, {"learn", {{"minutes", 0.5}}}};
  r.config_resolved = {{"seed", 3}, {"learn", {{"minutes", 0.5}, {"episode_s", 5.0}}}};
  r.seed = 3;
  r.code_version = code_version();
  r.machine = machine_description();
  const long long id = d.begin_run(r);
  for (int k = 0; k <= n; ++k) {
    const EpisodeRow e = episode_row(k);
    std::vector<TestRow> tests;
    if (k % 2 == 0) {
      TestRow t;
      t.episode = k;
      t.sim_s = 5.0 * k + 1;
      t.steps = 500;
      t.score = -k;
      tests.push_back(t);
    }
    CheckpointRow c{k, "{\"learner\": " + std::to_string(k) + "}",
                    std::string("\0bin\xff", 5) + std::string(std::size_t(100 * k), char(k)),
                    "{\"episode\": " + std::to_string(k) + "}"};
    d.commit_episodes(id, k > 0 ? std::vector<EpisodeRow>{e} : std::vector<EpisodeRow>{}, tests, c);
  }
  d.put_artifact(id, "policy", std::string("policy\0bytes", 12));
  return id;
}

}  // namespace

TEST(ExperimentDb, RunsEpisodesTestsAndCheckpointsRoundTrip) {
  const std::string dir = temp_dir("bipedlab-db"), path = dir + "/experiment.db";
  long long id = 0;
  {
    auto d = ExperimentDb::open(path, true);
    id = fill_run(*d);
    d->add_resume(id, 4);
  }
  auto d = ExperimentDb::open(path, false);
  const auto run = d->last_run();
  ASSERT_TRUE(run.has_value());
  EXPECT_EQ(run->id, id);
  EXPECT_EQ(run->seed, 3u);
  EXPECT_EQ(run->status, "running");
  EXPECT_EQ(run->config["learn"]["minutes"], 0.5);
  EXPECT_EQ(run->config_resolved["learn"]["episode_s"], 5.0);
  EXPECT_FALSE(run->machine.empty());
  EXPECT_FALSE(run->code_version.empty());
  EXPECT_EQ(run->started.size(), 20u);  // 2026-01-01T00:00:00Z
  ReadStatus st;
  const std::vector<EpisodeRow> eps = d->episodes(id, &st);
  EXPECT_TRUE(st.complete);
  ASSERT_EQ(eps.size(), 6u);
  for (int k = 1; k <= 6; ++k) {
    const EpisodeRow& e = eps[std::size_t(k - 1)];
    const EpisodeRow x = episode_row(k);
    EXPECT_EQ(e.episode, k);
    EXPECT_EQ(e.steps, x.steps);
    EXPECT_EQ(e.reward_sum, x.reward_sum);
    EXPECT_EQ(e.reward_std, x.reward_std);
    EXPECT_EQ(e.fell, x.fell);
    EXPECT_EQ(e.speed_cm_s, x.speed_cm_s);
    EXPECT_EQ(e.actor_rate, x.actor_rate);
    EXPECT_EQ(e.mean_abs_D, x.mean_abs_D);
    EXPECT_EQ(e.critic_corr, x.critic_corr);
    EXPECT_EQ(e.critic_bias, x.critic_bias);
    EXPECT_EQ(e.critic_ev, x.critic_ev);
    EXPECT_EQ(e.actor_mean_deg, x.actor_mean_deg);
    EXPECT_EQ(e.extra, x.extra);
  }
  const std::vector<TestRow> tests = d->tests(id);
  ASSERT_EQ(tests.size(), 4u);
  EXPECT_EQ(tests[3].episode, 6);
  EXPECT_EQ(tests[3].score, -6.0);
  // the newest two checkpoints stay, binary blobs intact
  EXPECT_EQ(d->checkpoint_episodes(id), (std::vector<int>{6, 5}));
  const auto c = d->checkpoint(id, 6);
  ASSERT_TRUE(c.has_value());
  EXPECT_EQ(c->replay, std::string("\0bin\xff", 5) + std::string(600, char(6)));
  EXPECT_EQ(c->learner, "{\"learner\": 6}");
  EXPECT_FALSE(d->checkpoint(id, 4).has_value());
  EXPECT_EQ(*d->artifact(id, "policy"), std::string("policy\0bytes", 12));
  EXPECT_FALSE(d->artifact(id, "dataset").has_value());
  EXPECT_EQ(d->resumes(id), std::vector<int>{4});
  // a rewind to the checkpoint after 5: the rows after it go, the resume is recorded
  d->rewind(id, 5);
  EXPECT_EQ(d->episodes(id).size(), 5u);
  EXPECT_EQ(d->tests(id).size(), 3u);
  EXPECT_EQ(d->checkpoint_episodes(id), std::vector<int>{5});
  EXPECT_EQ(d->resumes(id), (std::vector<int>{4, 6}));
  d->finish_run(id, "finished", {{"episodes", 5}});
  const auto fin = d->last_run();
  EXPECT_EQ(fin->status, "finished");
  EXPECT_EQ(fin->report["episodes"], 5);
  EXPECT_FALSE(fin->finished.empty());
  // an episode twice is refused (and the transaction leaves nothing behind)
  const EpisodeRow e5 = episode_row(5);
  EXPECT_THROW(d->commit_episodes(id, {e5}, {}, CheckpointRow{9, "{}", "x", "{}"}), DbError);
  EXPECT_EQ(d->checkpoint_episodes(id), std::vector<int>{5});
  // a checkpoint after several episodes (--checkpoint-every) commits them all with it, or none
  const EpisodeRow e6 = episode_row(6), e7 = episode_row(7);
  EXPECT_THROW(d->commit_episodes(id, {e6, e5}, {}, CheckpointRow{9, "{}", "x", "{}"}), DbError);
  EXPECT_EQ(d->episodes(id).size(), 5u);
  d->commit_episodes(id, {e6, e7}, {}, CheckpointRow{7, "{}", "x", "{}"});
  EXPECT_EQ(d->episodes(id).size(), 7u);
  EXPECT_EQ(d->episodes(id).back().episode, 7);
  EXPECT_EQ(d->checkpoint_episodes(id), (std::vector<int>{7, 5}));
  d.reset();
  remove_db(path);
  ::rmdir(dir.c_str());
}

TEST(ExperimentDb, WalModeSchemaVersionAndForeignFilesAreRefusedNamingTheFile) {
  const std::string dir = temp_dir("bipedlab-db"), path = dir + "/experiment.db";
  { auto d = ExperimentDb::open(path, true); }
  EXPECT_NE(read_file(path).find("SQLite format 3"), std::string::npos);
  // WAL: the header's read/write versions are 2
  const std::string head = read_file(path);
  ASSERT_GT(head.size(), 20u);
  EXPECT_EQ(int(head[18]), 2);
  EXPECT_EQ(int(head[19]), 2);
  auto refused = [&](const std::string& p, const std::string& what) {
    try {
      ExperimentDb::open(p, false);
      ADD_FAILURE() << "opened " << p;
    } catch (const DbError& e) {
      const std::string m = e.what();
      EXPECT_NE(m.find(p), std::string::npos) << m;
      EXPECT_NE(m.find(what), std::string::npos) << m;
      EXPECT_EQ(m.find('\n'), std::string::npos) << m;
    }
  };
  refused(dir + "/missing.db", "no such experiment database");
  write_file(dir + "/text.db", std::string(4096, 'x'));
  refused(dir + "/text.db", "not an SQLite database");
  // another schema version
  { auto d = ExperimentDb::open(dir + "/v9.db", true); }
  {
    // user_version lives at offset 60 of the header (big-endian)
    std::string b = read_file(dir + "/v9.db");
    b[63] = 9;
    write_file(dir + "/v9.db", b);
  }
  refused(dir + "/v9.db", "schema version 9");
  for (const char* f : {"/experiment.db", "/v9.db"}) remove_db(dir + f);
  std::remove((dir + "/text.db").c_str());
  ::rmdir(dir.c_str());
}

// a database cut at random offsets or with random bytes overwritten: open and read everything;
// either it works (maybe with fewer rows and a ReadStatus naming the file) or DbError names the
// file in one line. Never a crash, never another exception.
TEST(ExperimentDb, TruncatedOrOverwrittenFilesReadWhatIsValidOrFailWithOneLine) {
  const std::string dir = temp_dir("bipedlab-db"), path = dir + "/experiment.db";
  {
    auto d = ExperimentDb::open(path, true);
    fill_run(*d, 150);  // the episodes span many pages: a cut can fall inside the table
  }
  const std::string good = read_file(path);  // closed: the WAL is checkpointed into the file
  ASSERT_GT(good.size(), 8192u);
  std::mt19937_64 rng(20261215);
  int opened = 0, refused = 0, partial = 0;
  auto exercise = [&](const std::string& bytes, const std::string& what) {
    const std::string p = dir + "/damaged.db";
    remove_db(p);
    write_file(p, bytes);
    try {
      auto d = ExperimentDb::open(p, false);
      const auto run = d->last_run();
      if (run) {
        ReadStatus a, b, c;
        const auto eps = d->episodes(run->id, &a);
        d->tests(run->id, &b);
        const auto cks = d->checkpoint_episodes(run->id, &c);
        for (const ReadStatus* s : {&a, &b, &c})
          if (!s->complete) {
            ++partial;
            EXPECT_NE(s->error.find(p), std::string::npos) << what << ": " << s->error;
          }
        EXPECT_LE(eps.size(), 150u) << what;
        for (std::size_t i = 0; i < eps.size(); ++i)  // whatever is read is a valid row
          EXPECT_GE(eps[i].episode, 1) << what;
        for (int k : cks) d->checkpoint(run->id, k);
      }
      ++opened;
    } catch (const DbError& e) {
      ++refused;
      const std::string m = e.what();
      EXPECT_NE(m.find(p), std::string::npos) << what << ": " << m;
      EXPECT_EQ(m.find('\n'), std::string::npos) << what << ": " << m;
    }
  };
  for (int i = 0; i < 25; ++i) {
    const std::size_t cut = std::uniform_int_distribution<std::size_t>(0, good.size() - 1)(rng);
    exercise(good.substr(0, cut), "truncated at " + std::to_string(cut));
  }
  for (int i = 0; i < 25; ++i) {
    std::string b = good;
    const int n = std::uniform_int_distribution<int>(1, 64)(rng);
    for (int k = 0; k < n; ++k)
      b[std::uniform_int_distribution<std::size_t>(0, b.size() - 1)(rng)] =
          char(std::uniform_int_distribution<int>(0, 255)(rng));
    exercise(b, "overwritten " + std::to_string(i));
  }
  std::printf("damaged databases: %d opened (%d partial reads), %d refused\n", opened, partial,
              refused);
  EXPECT_EQ(opened + refused, 50);
  EXPECT_GT(refused, 0);  // a cut header at least
  remove_db(dir + "/damaged.db");
  remove_db(path);
  ::rmdir(dir.c_str());
}

TEST(ReplaySerialization, RoundTripsWrappedRingsBreaksAndEpisodeFlags) {
  for (int n : {0, 1, 30, 95}) {  // 95 in a capacity of 40: wrapped
    const ReplayBuffer a = filled(40, n, 7 + std::uint64_t(n));
    const std::string bytes = a.serialize();
    ReplayBuffer b(40, 4, 2);
    b.deserialize(bytes);
    expect_same(a, b);
    EXPECT_EQ(b.serialize(), bytes);
    // the draws of a restored database are the original's
    if (n > 0) {
      std::mt19937_64 r1(5), r2(5);
      ReplayBuffer::Window w1, w2;
      for (int k = 0; k < 20; ++k) {
        a.window(a.draw_start(r1), 3, w1);
        b.window(b.draw_start(r2), 3, w2);
        EXPECT_EQ(w1.X, w2.X);
        EXPECT_EQ(w1.r, w2.r);
        EXPECT_EQ(w1.last_terminal, w2.last_terminal);
      }
    }
  }
  // continuous x is stored once: about half the size of storing both
  const ReplayBuffer c = filled(200, 200, 3, 47, 8);
  const double per_sample = double(c.serialize().size()) / 200.0;
  std::printf("replay serialization: %.0f bytes per sample (47-dim state, 8 actions)\n",
              per_sample);
  EXPECT_LT(per_sample, 8.0 * (2 * 47 + 8 + 2) * 0.8);
}

TEST(ReplaySerialization, RefusesOtherShapesVersionsAndDamageNamingIt) {
  const ReplayBuffer a = filled(40, 30, 11);
  const std::string bytes = a.serialize();
  auto refused = [&](const std::string& b, int cap, int S, int A, const std::string& what) {
    ReplayBuffer t = filled(cap, 3, 1, S, A);
    const std::string before = t.serialize();
    try {
      t.deserialize(b);
      ADD_FAILURE() << "accepted: " << what;
    } catch (const std::invalid_argument& e) {
      EXPECT_NE(std::string(e.what()).find(what), std::string::npos) << e.what();
    }
    EXPECT_EQ(t.serialize(), before);  // unchanged
  };
  refused(bytes, 50, 4, 2, "shape capacity 40");
  refused(bytes, 40, 5, 2, "shape");
  refused(bytes, 40, 4, 3, "shape");
  refused("", 40, 4, 2, "no BLRB magic");
  refused(bytes.substr(0, bytes.size() / 2), 40, 4, 2, "checksum");
  std::string v = bytes;
  v[4] = 2;                          // version 2
  refused(v, 40, 4, 2, "checksum");  // any change breaks the checksum first
  // every single-byte change is caught
  std::mt19937_64 rng(9);
  for (int i = 0; i < 200; ++i) {
    std::string b = bytes;
    const std::size_t at = std::uniform_int_distribution<std::size_t>(0, b.size() - 1)(rng);
    b[at] = char(b[at] ^ char(1 + std::uniform_int_distribution<int>(0, 254)(rng)));
    ReplayBuffer t(40, 4, 2);
    EXPECT_THROW(t.deserialize(b), std::invalid_argument) << "byte " << at;
  }
}

namespace {
LearnerConfig tiny_learner() {
  LearnerConfig c;
  c.state_dim = 3;
  c.action_dim = 2;
  c.actor_hidden = 6;
  c.critic_hidden = 8;
  c.replay_capacity = 50;
  c.ramp = 0.5;
  c.cap = 3.3;  // fractional pending steps carry over
  c.seed = 17;
  // Adam's state is whole; the fixed-point estimator restarts a window in progress
  // (FixedPointStep::load_state), so it goes on from a checkpoint, but not bit for bit
  c.actor_step.method = "adam";
  c.critic_step.method = "adam";
  return c;
}
void drive(Learner& l, int steps, std::uint64_t seed) {
  std::mt19937_64 rng(seed);
  std::normal_distribution<double> g;
  Eigen::VectorXd x = Eigen::VectorXd::NullaryExpr(3, [&] { return g(rng); });
  for (int t = 0; t < steps; ++t) {
    const Learner::Action a = l.act(x);
    Eigen::VectorXd xn = 0.9 * x + 0.1 * Eigen::VectorXd::NullaryExpr(3, [&] { return g(rng); });
    l.register_sample({x, a.u, a.log_density, -x.squaredNorm(), xn, false, t % 10 == 9});
    l.run_pending();
    x = xn;
  }
}
}  // namespace

// a learner restored from to_json + run_state + its database continues exactly as the original
TEST(ReplaySerialization, RestoredLearnerContinuesBitForBit) {
  const Standardizer sc = Standardizer::identity(3);
  Learner a(tiny_learner(), sc);
  drive(a, 120, 1);  // the ring wraps (capacity 50)
  Learner b(tiny_learner(), sc);
  b.load(ConfigNode::parse(a.to_json().dump(), "learner"));
  b.restore(a.database_bytes(), ConfigNode::parse(a.run_state().dump(), "run_state"));
  drive(a, 60, 2);
  drive(b, 60, 2);
  EXPECT_EQ(a.actor().params(), b.actor().params());
  EXPECT_EQ(a.critic().params(), b.critic().params());
  EXPECT_EQ(a.stats().replay_steps, b.stats().replay_steps);
  EXPECT_EQ(a.to_json().dump(), b.to_json().dump());
  // a database of another shape is refused, naming it
  LearnerConfig other = tiny_learner();
  other.replay_capacity = 60;
  Learner c(other, sc);
  try {
    c.restore(a.database_bytes(), ConfigNode::parse(a.run_state().dump(), "run_state"));
    ADD_FAILURE() << "restored a database of another capacity";
  } catch (const std::invalid_argument& e) {
    EXPECT_NE(std::string(e.what()).find("capacity 50"), std::string::npos) << e.what();
  }
  nlohmann::json bad = a.run_state();
  bad["opt_rng"] = "not a state";
  try {
    c.restore(c.database_bytes(), ConfigNode::parse(bad.dump(), "run_state"));
    ADD_FAILURE() << "accepted a bad random state";
  } catch (const ConfigError& e) {
    EXPECT_NE(std::string(e.what()).find("opt_rng"), std::string::npos) << e.what();
  }
}
