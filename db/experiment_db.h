// experiment_db: the database of experiment runs (docs/experiment-db.md) — one SQLite file in
// WAL mode holding the runs (config, seed, code version, machine, times, status), their
// learning episodes and test episodes, and a checkpoint after every episode from which a run
// continues after a crash. Plain C++17 + the SQLite3 C API + nlohmann-json; the rows are this
// layer's own structs (jobs/experiment_store converts from the experiment's records).
//
// Every failure is a DbError whose what() is one line naming the file. A truncated or
// corrupted file opens or fails with that line; reads return the rows up to the damage and say
// where they stopped (ReadStatus), never crash.
#pragma once

#include <cstdint>
#include <memory>
#include <nlohmann/json.hpp>
#include <optional>
#include <stdexcept>
#include <string>
#include <vector>

struct sqlite3;

namespace bipedlab::db {

class DbError : public std::runtime_error {
 public:
  using std::runtime_error::runtime_error;
};

// the schema's version (PRAGMA user_version); a file of another version is refused
constexpr int kSchemaVersion = 1;

struct RunRow {
  long long id = 0;
  nlohmann::json config;           // the config file as given (JSON)
  nlohmann::json config_resolved;  // every setting with its default filled in
  std::uint64_t seed = 0;
  std::string code_version;       // git describe at configure time, else the project's version
  std::string machine;            // hostname, CPU model
  std::string started, finished;  // UTC, ISO 8601 ("" while not finished)
  std::string status;             // running, finished, failed
  nlohmann::json report;          // the final report (null while not finished)
};

struct EpisodeRow {
  int episode = 0;
  double sim_s = 0.0;  // learning time at its end
  int steps = 0;
  double reward_mean = 0.0, reward_std = 0.0, reward_sum = 0.0;
  bool fell = false;
  double speed_cm_s = 0.0;
  double actor_rate = 0.0, critic_rate = 0.0, mean_abs_D = 0.0;
  // the critic against the episode's Monte-Carlo returns, the actor mean's RMS (degrees)
  double critic_corr = 0.0, critic_bias = 0.0, critic_ev = 0.0, actor_mean_deg = 0.0;
  nlohmann::json extra;  // any further figures of the episode (an object, or null)
};

struct TestRow {
  int episode = 0;
  double sim_s = 0.0;
  int steps = 0;
  bool fell = false;
  double reward_mean = 0.0, score = 0.0, speed_est_cm_s = 0.0, speed_cm_s = 0.0;
};

// what a run needs to continue after `episode` learning episodes (0: before the first)
struct CheckpointRow {
  int episode = 0;
  std::string learner;  // Learner::to_json() as text
  std::string replay;   // ReplayBuffer::serialize() (binary)
  std::string state;    // the experiment loop's state (JSON text)
};

// where a read stopped: complete, or the reason and the last row read before the damage
struct ReadStatus {
  bool complete = true;
  std::string error;  // one line naming the file
};

class ExperimentDb {
 public:
  // opens (create: creates when missing) and sets WAL mode, synchronous=FULL, the schema;
  // throws DbError naming the file (not a database, corrupt, another schema version, I/O)
  static std::unique_ptr<ExperimentDb> open(const std::string& path, bool create);
  ~ExperimentDb();
  ExperimentDb(const ExperimentDb&) = delete;
  ExperimentDb& operator=(const ExperimentDb&) = delete;
  const std::string& path() const { return path_; }

  // a new run (status running, started now); returns its id
  long long begin_run(const RunRow& run);
  // the newest run, if any (its report and configs parsed)
  std::optional<RunRow> last_run();
  void finish_run(long long run, const std::string& status, const nlohmann::json& report);
  void set_status(long long run, const std::string& status);

  // one transaction: the episodes' rows and the tests done since the previous checkpoint (none,
  // one or several: checkpoints may skip episodes), and the checkpoint; checkpoints older than
  // the newest `keep` are deleted in it
  void commit_episodes(long long run, const std::vector<EpisodeRow>& episodes,
                       const std::vector<TestRow>& tests, const CheckpointRow& checkpoint,
                       int keep = 2);
  // one transaction: a finished run's episodes and tests without checkpoints (a sweep's jobs)
  void add_episodes(long long run, const std::vector<EpisodeRow>& episodes,
                    const std::vector<TestRow>& tests);
  // a named blob of a run stored once (the fitted policy, the recorded dataset)
  void put_artifact(long long run, const std::string& name, const std::string& blob);
  std::optional<std::string> artifact(long long run, const std::string& name);
  // a resume of the run at `episode` (the first episode it runs), now
  void add_resume(long long run, int episode);
  std::vector<int> resumes(long long run);
  // resuming from the checkpoint after `episode`: the rows after it go (a newer checkpoint was
  // unreadable), in one transaction with the resume's row
  void rewind(long long run, int episode);

  // rows in episode order, up to any damage (status says where the read stopped)
  std::vector<EpisodeRow> episodes(long long run, ReadStatus* status = nullptr);
  std::vector<TestRow> tests(long long run, ReadStatus* status = nullptr);
  // the episodes of the stored checkpoints, newest first
  std::vector<int> checkpoint_episodes(long long run, ReadStatus* status = nullptr);
  std::optional<CheckpointRow> checkpoint(long long run, int episode);

  // the text of a message naming this file
  std::string where(const std::string& what) const { return path_ + ": " + what; }

 private:
  ExperimentDb(std::string path, sqlite3* h) : path_(std::move(path)), h_(h) {}
  void exec(const char* sql);
  void insert_episode(long long run, const EpisodeRow& e);
  void insert_tests(long long run, const std::vector<TestRow>& tests);
  [[noreturn]] void fail(const std::string& doing) const;
  friend class Stmt;
  std::string path_;
  sqlite3* h_ = nullptr;
};

// `git describe` of the sources at configure time, else the project's version
std::string code_version();
// "hostname, CPU model" (from /proc/cpuinfo)
std::string machine_description();
// now, UTC, ISO 8601 with seconds
std::string utc_now();

}  // namespace bipedlab::db
