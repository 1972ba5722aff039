#include "db/experiment_db.h"

#include <sqlite3.h>
#include <sys/stat.h>
#include <unistd.h>

#include <algorithm>
#include <ctime>
#include <fstream>
#include <functional>
#include <utility>

#ifndef BIPEDLAB_CODE_VERSION
#define BIPEDLAB_CODE_VERSION "unknown"
#endif

namespace bipedlab::db {

namespace {

// the schema of version 1 (docs/experiment-db.md); created in one transaction
const char* kSchema = R"sql(
CREATE TABLE runs (
  id INTEGER PRIMARY KEY,
  config TEXT NOT NULL,
  config_resolved TEXT NOT NULL,
  seed INTEGER NOT NULL,
  code_version TEXT NOT NULL,
  machine TEXT NOT NULL,
  started TEXT NOT NULL,
  finished TEXT,
  status TEXT NOT NULL,
  report TEXT
);
CREATE TABLE episodes (
  run INTEGER NOT NULL REFERENCES runs(id),
  episode INTEGER NOT NULL,
  sim_s REAL NOT NULL,
  steps INTEGER NOT NULL,
  reward_mean REAL NOT NULL,
  reward_std REAL NOT NULL,
  reward_sum REAL NOT NULL,
  fell INTEGER NOT NULL,
  speed_cm_s REAL NOT NULL,
  actor_rate REAL NOT NULL,
  critic_rate REAL NOT NULL,
  mean_abs_d REAL NOT NULL,
  critic_corr REAL NOT NULL,
  critic_bias REAL NOT NULL,
  critic_ev REAL NOT NULL,
  actor_mean_deg REAL NOT NULL,
  extra TEXT,
  PRIMARY KEY (run, episode)
);
CREATE TABLE tests (
  run INTEGER NOT NULL REFERENCES runs(id),
  episode INTEGER NOT NULL,
  sim_s REAL NOT NULL,
  steps INTEGER NOT NULL,
  fell INTEGER NOT NULL,
  reward_mean REAL NOT NULL,
  score REAL NOT NULL,
  speed_estimate_cm_s REAL NOT NULL,
  speed_cm_s REAL NOT NULL,
  PRIMARY KEY (run, episode)
);
CREATE TABLE checkpoints (
  run INTEGER NOT NULL REFERENCES runs(id),
  episode INTEGER NOT NULL,
  created TEXT NOT NULL,
  learner TEXT NOT NULL,
  replay BLOB NOT NULL,
  state TEXT NOT NULL,
  PRIMARY KEY (run, episode)
);
CREATE TABLE artifacts (
  run INTEGER NOT NULL REFERENCES runs(id),
  name TEXT NOT NULL,
  data BLOB NOT NULL,
  PRIMARY KEY (run, name)
);
CREATE TABLE resumes (
  run INTEGER NOT NULL REFERENCES runs(id),
  episode INTEGER NOT NULL,
  at TEXT NOT NULL
);
)sql";

// SQLite's messages may quote a damaged schema: one line, printable, at most 160 characters
std::string one_line(std::string m) {
  for (char& c : m)
    if (static_cast<unsigned char>(c) < 0x20 || c == 0x7f) c = ' ';
  if (m.size() > 160) m = m.substr(0, 157) + "...";
  return m;
}

std::string describe(int rc, sqlite3* h) {
  const int primary = rc & 0xff;
  if (primary == SQLITE_NOTADB) return "not an SQLite database";
  if (primary == SQLITE_CORRUPT)
    return one_line("the database is corrupt (" +
                    std::string(h ? sqlite3_errmsg(h) : sqlite3_errstr(rc)) + ")");
  return one_line(h ? sqlite3_errmsg(h) : sqlite3_errstr(rc));
}

nlohmann::json parse_json(const std::string& text, const std::string& what,
                          const ExperimentDb& db) {
  if (text.empty()) return nullptr;
  try {
    return nlohmann::json::parse(text);
  } catch (const nlohmann::json::exception&) {
    throw DbError(db.where(what + " is not valid JSON"));
  }
}

}  // namespace

// a prepared statement; every failure throws DbError naming the file and what was done
class Stmt {
 public:
  Stmt(const ExperimentDb& db, const char* sql) : db_(db) {
    const int rc = sqlite3_prepare_v2(db.h_, sql, -1, &s_, nullptr);
    if (rc != SQLITE_OK) db.fail("preparing a query");
  }
  ~Stmt() { sqlite3_finalize(s_); }
  Stmt(const Stmt&) = delete;
  Stmt& operator=(const Stmt&) = delete;

  Stmt& bind(int i, long long v) { return check(sqlite3_bind_int64(s_, i, v)); }
  Stmt& bind(int i, int v) { return check(sqlite3_bind_int64(s_, i, v)); }
  Stmt& bind(int i, double v) { return check(sqlite3_bind_double(s_, i, v)); }
  Stmt& bind(int i, const std::string& v) {
    return check(sqlite3_bind_text(s_, i, v.data(), int(v.size()), SQLITE_TRANSIENT));
  }
  Stmt& blob(int i, const std::string& v) {
    return check(sqlite3_bind_blob64(s_, i, v.data(), sqlite3_uint64(v.size()), SQLITE_TRANSIENT));
  }
  Stmt& null(int i) { return check(sqlite3_bind_null(s_, i)); }

  // true: a row; false: done; an error throws
  bool step(const char* doing) {
    const int rc = try_step();
    if (rc == SQLITE_ROW) return true;
    if (rc == SQLITE_DONE) return false;
    db_.fail(doing);
  }
  int try_step() { return sqlite3_step(s_); }
  void run(const char* doing) {
    while (step(doing)) {
    }
  }

  long long i64(int c) const { return sqlite3_column_int64(s_, c); }
  int i32(int c) const { return int(sqlite3_column_int64(s_, c)); }
  double num(int c) const { return sqlite3_column_double(s_, c); }
  std::string text(int c) const {
    const unsigned char* t = sqlite3_column_text(s_, c);
    return t ? std::string(reinterpret_cast<const char*>(t),
                           std::size_t(sqlite3_column_bytes(s_, c)))
             : std::string();
  }
  std::string bytes(int c) const {
    const void* b = sqlite3_column_blob(s_, c);
    return b ? std::string(static_cast<const char*>(b), std::size_t(sqlite3_column_bytes(s_, c)))
             : std::string();
  }

 private:
  Stmt& check(int rc) {
    if (rc != SQLITE_OK) db_.fail("binding a value");
    return *this;
  }
  const ExperimentDb& db_;
  sqlite3_stmt* s_ = nullptr;
};

namespace {
// BEGIN IMMEDIATE .. COMMIT, rolled back when left by an exception
class Transaction {
 public:
  explicit Transaction(sqlite3* h, const std::function<void(const char*)>& exec)
      : h_(h), exec_(exec) {
    exec_("BEGIN IMMEDIATE");
  }
  void commit() {
    exec_("COMMIT");
    done_ = true;
  }
  ~Transaction() {
    if (!done_) sqlite3_exec(h_, "ROLLBACK", nullptr, nullptr, nullptr);
  }

 private:
  sqlite3* h_;
  std::function<void(const char*)> exec_;
  bool done_ = false;
};
}  // namespace

void ExperimentDb::fail(const std::string& doing) const {
  throw DbError(where(doing + ": " + describe(sqlite3_extended_errcode(h_), h_)));
}

void ExperimentDb::exec(const char* sql) {
  char* msg = nullptr;
  const int rc = sqlite3_exec(h_, sql, nullptr, nullptr, &msg);
  if (rc != SQLITE_OK) {
    std::string m = msg ? msg : sqlite3_errstr(rc);
    sqlite3_free(msg);
    const int primary = rc & 0xff;
    if (primary == SQLITE_NOTADB || primary == SQLITE_CORRUPT)
      fail("executing " + one_line(std::string(sql).substr(0, 40)));
    throw DbError(where(one_line(m)));
  }
}

std::unique_ptr<ExperimentDb> ExperimentDb::open(const std::string& path, bool create) {
  struct stat st {};
  if (!create && ::stat(path.c_str(), &st) != 0)
    throw DbError(path + ": no such experiment database");
  sqlite3* h = nullptr;
  const int flags = SQLITE_OPEN_READWRITE | (create ? SQLITE_OPEN_CREATE : 0) | SQLITE_OPEN_NOMUTEX;
  const int rc = sqlite3_open_v2(path.c_str(), &h, flags, nullptr);
  if (rc != SQLITE_OK) {
    const std::string why = describe(rc, h);
    sqlite3_close(h);
    throw DbError(path + ": cannot open: " + why);
  }
  std::unique_ptr<ExperimentDb> db(new ExperimentDb(path, h));
  sqlite3_extended_result_codes(h, 1);
  sqlite3_busy_timeout(h, 10000);
  sqlite3_db_config(h, SQLITE_DBCONFIG_DEFENSIVE, 1, nullptr);
  // the first read of the file: a file that is not a database fails here
  int version = 0;
  {
    Stmt q(*db, "PRAGMA user_version");
    if (q.step("reading the schema version")) version = q.i32(0);
  }
  int tables = 0;
  {
    Stmt q(*db, "SELECT count(*) FROM sqlite_master");
    if (q.step("reading the schema")) tables = q.i32(0);
  }
  if (version != 0 && version != kSchemaVersion)
    throw DbError(db->where("schema version " + std::to_string(version) + ", this program reads " +
                            std::to_string(kSchemaVersion)));
  if (version == 0 && (tables > 0 || !create))
    throw DbError(db->where(tables > 0 ? "an SQLite database, but not an experiment database"
                                       : "an empty database, not an experiment database"));
  {
    // WAL: a writer never blocks a reader (a sqlite3 shell may watch a running experiment),
    // and a commit is one append to the log
    Stmt q(*db, "PRAGMA journal_mode=WAL");
    if (!q.step("setting WAL mode") || q.text(0) != "wal")
      throw DbError(db->where("cannot switch to WAL mode"));
  }
  // FULL: every committed episode survives a power cut too (one fsync of the log per episode)
  db->exec("PRAGMA synchronous=FULL");
  db->exec("PRAGMA foreign_keys=ON");
  if (version == 0) {
    Transaction t(h, [&](const char* s) { db->exec(s); });
    db->exec(kSchema);
    db->exec(("PRAGMA user_version=" + std::to_string(kSchemaVersion)).c_str());
    t.commit();
  } else {
    // every table of the schema must be there (a half-written file is refused here)
    Stmt q(*db,
           "SELECT count(*) FROM sqlite_master WHERE type='table' AND name IN "
           "('runs','episodes','tests','checkpoints','artifacts','resumes')");
    if (!q.step("reading the schema") || q.i32(0) != 6)
      throw DbError(db->where("tables of the experiment schema are missing"));
  }
  return db;
}

ExperimentDb::~ExperimentDb() { sqlite3_close(h_); }

long long ExperimentDb::begin_run(const RunRow& r) {
  Stmt q(*this,
         "INSERT INTO runs (config, config_resolved, seed, code_version, machine, started, status) "
         "VALUES (?, ?, ?, ?, ?, ?, 'running')");
  q.bind(1, r.config.dump())
      .bind(2, r.config_resolved.dump())
      .bind(3, (long long)r.seed)
      .bind(4, r.code_version)
      .bind(5, r.machine)
      .bind(6, r.started.empty() ? utc_now() : r.started);
  q.run("adding the run");
  return sqlite3_last_insert_rowid(h_);
}

std::optional<RunRow> ExperimentDb::last_run() {
  Stmt q(*this,
         "SELECT id, config, config_resolved, seed, code_version, machine, started, "
         "coalesce(finished, ''), status, coalesce(report, '') FROM runs ORDER BY id DESC LIMIT 1");
  if (!q.step("reading the runs")) return std::nullopt;
  RunRow r;
  r.id = q.i64(0);
  r.config = parse_json(q.text(1), "the run's config", *this);
  r.config_resolved = parse_json(q.text(2), "the run's resolved config", *this);
  r.seed = std::uint64_t(q.i64(3));
  r.code_version = q.text(4);
  r.machine = q.text(5);
  r.started = q.text(6);
  r.finished = q.text(7);
  r.status = q.text(8);
  r.report = parse_json(q.text(9), "the run's report", *this);
  return r;
}

void ExperimentDb::finish_run(long long run, const std::string& status,
                              const nlohmann::json& report) {
  Stmt q(*this, "UPDATE runs SET status = ?, finished = ?, report = ? WHERE id = ?");
  q.bind(1, status).bind(2, utc_now()).bind(3, report.dump()).bind(4, run);
  q.run("finishing the run");
}

void ExperimentDb::set_status(long long run, const std::string& status) {
  Stmt q(*this, "UPDATE runs SET status = ? WHERE id = ?");
  q.bind(1, status).bind(2, run);
  q.run("setting the run's status");
}

void ExperimentDb::insert_episode(long long run, const EpisodeRow& e) {
  Stmt q(*this,
         "INSERT INTO episodes (run, episode, sim_s, steps, reward_mean, reward_std, reward_sum, "
         "fell, speed_cm_s, actor_rate, critic_rate, mean_abs_d, critic_corr, critic_bias, "
         "critic_ev, actor_mean_deg, extra) "
         "VALUES (?, ?, ?, ?, ?, ?, ?, ?, ?, ?, ?, ?, ?, ?, ?, ?, ?)");
  q.bind(1, run)
      .bind(2, e.episode)
      .bind(3, e.sim_s)
      .bind(4, e.steps)
      .bind(5, e.reward_mean)
      .bind(6, e.reward_std)
      .bind(7, e.reward_sum)
      .bind(8, e.fell ? 1 : 0)
      .bind(9, e.speed_cm_s)
      .bind(10, e.actor_rate)
      .bind(11, e.critic_rate)
      .bind(12, e.mean_abs_D)
      .bind(13, e.critic_corr)
      .bind(14, e.critic_bias)
      .bind(15, e.critic_ev)
      .bind(16, e.actor_mean_deg);
  if (e.extra.is_null())
    q.null(17);
  else
    q.bind(17, e.extra.dump());
  q.run("adding the episode");
}

void ExperimentDb::insert_tests(long long run, const std::vector<TestRow>& tests) {
  for (const TestRow& x : tests) {
    Stmt q(*this,
           "INSERT INTO tests (run, episode, sim_s, steps, fell, reward_mean, score, "
           "speed_estimate_cm_s, speed_cm_s) VALUES (?, ?, ?, ?, ?, ?, ?, ?, ?)");
    q.bind(1, run)
        .bind(2, x.episode)
        .bind(3, x.sim_s)
        .bind(4, x.steps)
        .bind(5, x.fell ? 1 : 0)
        .bind(6, x.reward_mean)
        .bind(7, x.score)
        .bind(8, x.speed_est_cm_s)
        .bind(9, x.speed_cm_s);
    q.run("adding the test episode");
  }
}

void ExperimentDb::add_episodes(long long run, const std::vector<EpisodeRow>& episodes,
                                const std::vector<TestRow>& tests) {
  Transaction t(h_, [&](const char* s) { exec(s); });
  for (const EpisodeRow& e : episodes) insert_episode(run, e);
  insert_tests(run, tests);
  t.commit();
}

void ExperimentDb::commit_episodes(long long run, const std::vector<EpisodeRow>& episodes,
                                   const std::vector<TestRow>& tests, const CheckpointRow& c,
                                   int keep) {
  Transaction t(h_, [&](const char* s) { exec(s); });
  for (const EpisodeRow& e : episodes) insert_episode(run, e);
  insert_tests(run, tests);
  {
    Stmt q(*this,
           "INSERT OR REPLACE INTO checkpoints (run, episode, created, learner, replay, state) "
           "VALUES (?, ?, ?, ?, ?, ?)");
    q.bind(1, run).bind(2, c.episode).bind(3, utc_now()).bind(4, c.learner).blob(5, c.replay);
    q.bind(6, c.state);
    q.run("adding the checkpoint");
  }
  {
    // the newest `keep` checkpoints stay (a damaged newest one leaves the one before)
    Stmt q(*this,
           "DELETE FROM checkpoints WHERE run = ?1 AND episode NOT IN "
           "(SELECT episode FROM checkpoints WHERE run = ?1 ORDER BY episode DESC LIMIT ?2)");
    q.bind(1, run).bind(2, std::max(keep, 1));
    q.run("deleting old checkpoints");
  }
  t.commit();
}

void ExperimentDb::put_artifact(long long run, const std::string& name, const std::string& blob) {
  Stmt q(*this, "INSERT OR REPLACE INTO artifacts (run, name, data) VALUES (?, ?, ?)");
  q.bind(1, run).bind(2, name).blob(3, blob);
  q.run("storing the run's artifact");
}

std::optional<std::string> ExperimentDb::artifact(long long run, const std::string& name) {
  Stmt q(*this, "SELECT data FROM artifacts WHERE run = ? AND name = ?");
  q.bind(1, run).bind(2, name);
  if (!q.step(("reading the artifact " + name).c_str())) return std::nullopt;
  return q.bytes(0);
}

void ExperimentDb::add_resume(long long run, int episode) {
  Stmt q(*this, "INSERT INTO resumes (run, episode, at) VALUES (?, ?, ?)");
  q.bind(1, run).bind(2, episode).bind(3, utc_now());
  q.run("adding the resume");
}

std::vector<int> ExperimentDb::resumes(long long run) {
  Stmt q(*this, "SELECT episode FROM resumes WHERE run = ? ORDER BY rowid");
  q.bind(1, run);
  std::vector<int> out;
  while (q.step("reading the resumes")) out.push_back(q.i32(0));
  return out;
}

void ExperimentDb::rewind(long long run, int episode) {
  Transaction t(h_, [&](const char* s) { exec(s); });
  for (const char* sql : {"DELETE FROM episodes WHERE run = ? AND episode > ?",
                          "DELETE FROM tests WHERE run = ? AND episode > ?",
                          "DELETE FROM checkpoints WHERE run = ? AND episode > ?"}) {
    Stmt q(*this, sql);
    q.bind(1, run).bind(2, episode);
    q.run("rewinding the run");
  }
  {
    Stmt q(*this, "UPDATE runs SET status = 'running', finished = NULL WHERE id = ?");
    q.bind(1, run);
    q.run("rewinding the run");
  }
  add_resume(run, episode + 1);
  t.commit();
}

namespace {
// steps through a query's rows; a damaged page ends the read with a message (or throws)
template <class Row, class Read>
std::vector<Row> read_rows(const ExperimentDb& db, Stmt& q, const std::string& table,
                           ReadStatus* status, Read read) {
  std::vector<Row> rows;
  for (;;) {
    const int rc = q.try_step();
    if (rc == SQLITE_ROW) {
      rows.push_back(read(q));
      continue;
    }
    if (rc == SQLITE_DONE) break;
    const std::string after =
        rows.empty() ? "before the first row" : "after " + std::to_string(rows.size()) + " rows";
    const std::string msg =
        db.where(table + ": the read stopped " + after + ": " +
                 (((rc & 0xff) == SQLITE_CORRUPT) ? std::string("the database is corrupt")
                                                  : std::string(sqlite3_errstr(rc))));
    if (!status) throw DbError(msg);
    status->complete = false;
    status->error = msg;
    break;
  }
  return rows;
}
}  // namespace

std::vector<EpisodeRow> ExperimentDb::episodes(long long run, ReadStatus* status) {
  if (status) *status = {};
  Stmt q(*this,
         "SELECT episode, sim_s, steps, reward_mean, reward_std, reward_sum, fell, speed_cm_s, "
         "actor_rate, critic_rate, mean_abs_d, critic_corr, critic_bias, critic_ev, "
         "actor_mean_deg, coalesce(extra, '') FROM episodes WHERE run = ? ORDER BY episode");
  q.bind(1, run);
  return read_rows<EpisodeRow>(*this, q, "episodes", status, [](const Stmt& s) {
    EpisodeRow e;
    e.episode = s.i32(0);
    e.sim_s = s.num(1);
    e.steps = s.i32(2);
    e.reward_mean = s.num(3);
    e.reward_std = s.num(4);
    e.reward_sum = s.num(5);
    e.fell = s.i32(6) != 0;
    e.speed_cm_s = s.num(7);
    e.actor_rate = s.num(8);
    e.critic_rate = s.num(9);
    e.mean_abs_D = s.num(10);
    e.critic_corr = s.num(11);
    e.critic_bias = s.num(12);
    e.critic_ev = s.num(13);
    e.actor_mean_deg = s.num(14);
    const std::string extra = s.text(15);
    if (!extra.empty()) e.extra = nlohmann::json::parse(extra, nullptr, false);  // bad: discarded
    if (e.extra.is_discarded()) e.extra = nullptr;
    return e;
  });
}

std::vector<TestRow> ExperimentDb::tests(long long run, ReadStatus* status) {
  if (status) *status = {};
  Stmt q(*this,
         "SELECT episode, sim_s, steps, fell, reward_mean, score, speed_estimate_cm_s, speed_cm_s "
         "FROM tests WHERE run = ? ORDER BY episode");
  q.bind(1, run);
  return read_rows<TestRow>(*this, q, "tests", status, [](const Stmt& s) {
    TestRow t;
    t.episode = s.i32(0);
    t.sim_s = s.num(1);
    t.steps = s.i32(2);
    t.fell = s.i32(3) != 0;
    t.reward_mean = s.num(4);
    t.score = s.num(5);
    t.speed_est_cm_s = s.num(6);
    t.speed_cm_s = s.num(7);
    return t;
  });
}

std::vector<int> ExperimentDb::checkpoint_episodes(long long run, ReadStatus* status) {
  if (status) *status = {};
  Stmt q(*this, "SELECT episode FROM checkpoints WHERE run = ? ORDER BY episode DESC");
  q.bind(1, run);
  return read_rows<int>(*this, q, "checkpoints", status, [](const Stmt& s) { return s.i32(0); });
}

std::optional<CheckpointRow> ExperimentDb::checkpoint(long long run, int episode) {
  Stmt q(*this, "SELECT learner, replay, state FROM checkpoints WHERE run = ? AND episode = ?");
  q.bind(1, run).bind(2, episode);
  if (!q.step(("reading the checkpoint after episode " + std::to_string(episode)).c_str()))
    return std::nullopt;
  CheckpointRow c;
  c.episode = episode;
  c.learner = q.text(0);
  c.replay = q.bytes(1);
  c.state = q.text(2);
  return c;
}

std::string code_version() { return BIPEDLAB_CODE_VERSION; }

std::string machine_description() {
  char host[256] = {};
  if (::gethostname(host, sizeof host - 1) != 0) host[0] = '\0';
  std::string cpu;
  std::ifstream f("/proc/cpuinfo");
  for (std::string line; cpu.empty() && std::getline(f, line);)
    if (line.rfind("model name", 0) == 0) {
      const auto colon = line.find(':');
      if (colon != std::string::npos) cpu = line.substr(line.find_first_not_of(" \t", colon + 1));
    }
  return std::string(host[0] ? host : "unknown host") + ", " + (cpu.empty() ? "unknown CPU" : cpu);
}

std::string utc_now() {
  const std::time_t t = std::time(nullptr);
  std::tm tm{};
  gmtime_r(&t, &tm);
  char buf[32];
  std::strftime(buf, sizeof buf, "%Y-%m-%dT%H:%M:%SZ", &tm);
  return buf;
}

}  // namespace bipedlab::db
