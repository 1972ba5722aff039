// experiment_store: an experiment run kept in DIR/experiment.db (db/experiment_db.h,
// docs/experiment-db.md) — the run's row (config, seed, code version, machine), the checkpoints
// (ExperimentHooks::checkpoint), each in one transaction with the episodes' rows since the one
// before, the final report; and the way back: the stored run's newest readable checkpoint, checked
// against the config given, as an ExperimentCheckpoint for ExperimentHooks::resume.
#pragma once

#include <memory>
#include <nlohmann/json.hpp>
#include <stdexcept>
#include <string>
#include <vector>

#include "core/robot.h"
#include "db/experiment_db.h"
#include "jobs/experiment.h"

namespace bipedlab {

// a resume that is refused as bad input (no database, a finished run, another config): what()
// is one line naming the directory or the differing key
class ResumeRefused : public std::runtime_error {
 public:
  using std::runtime_error::runtime_error;
};

// an episode and a test episode as rows of the experiment database
db::EpisodeRow episode_row(const EpisodeRecord& e);
db::TestRow test_row(const TestRecord& t);

// the first difference between two JSON documents as "key.path: stored A, given B" ("" when
// equal); objects by key (sorted), arrays by index. With `defaults` (a document of the same
// shape), a key absent from `stored` is no difference where `given` holds its default there: a
// run stored before the key existed ran with that default.
std::string json_difference(const nlohmann::json& stored, const nlohmann::json& given,
                            const std::string& path = "", const nlohmann::json* defaults = nullptr);

// what a resume continues from
struct ResumePoint {
  ExperimentConfig cfg;        // the stored run's config (its seed included)
  nlohmann::json config_file;  // the config file as it was given
  bool from_start = false;     // no usable checkpoint: the run starts again
  ExperimentCheckpoint checkpoint;
  std::vector<std::string> notes;  // where a damaged database stopped, skipped checkpoints
};

class ExperimentStore {
 public:
  static std::string db_path(const std::string& dir) { return dir + "/experiment.db"; }
  // removes DIR/experiment.db and its WAL files (a run started again with --force)
  static void remove(const std::string& dir);

  // a new run in DIR/experiment.db (created); throws db::DbError
  static std::unique_ptr<ExperimentStore> create(const std::string& dir,
                                                 const nlohmann::json& config_file,
                                                 const ExperimentConfig& cfg,
                                                 const RobotDescription& robot);
  // the unfinished run of DIR for a resume. `given` (a config file given again, with --seed
  // applied), `given_seed` (--seed alone; < 0: none) and `given_estimator` (--estimator alone,
  // absolute; empty: none), when given, must equal the stored ones.
  // Throws ResumeRefused (no database, no run, a finished run, a different config) or
  // db::DbError (a database it cannot read); only then it records the resume
  static std::unique_ptr<ExperimentStore> resume(const std::string& dir,
                                                 const ExperimentConfig* given,
                                                 long long given_seed,
                                                 const RobotDescription& robot, ResumePoint& out,
                                                 const std::string& given_estimator = "");

  // ExperimentHooks::checkpoint
  bool checkpoint(const ExperimentCheckpoint& c, std::string* why);
  // the run's end: status finished (ok) or failed, with the report
  void finish(bool ok, const nlohmann::json& report);
  // the episodes at which the run was resumed (the first episode each resumed process ran)
  std::vector<int> resumed();
  db::ExperimentDb& db() { return *db_; }
  long long run() const { return run_; }

 private:
  ExperimentStore(std::string dir, std::unique_ptr<db::ExperimentDb> db, long long run,
                  RobotDescription robot)
      : dir_(std::move(dir)), db_(std::move(db)), run_(run), robot_(robot) {}
  static std::string state_of(const ExperimentCheckpoint& c);  // the column state's JSON
  std::string dir_;
  std::unique_ptr<db::ExperimentDb> db_;
  long long run_ = 0;
  RobotDescription robot_;
  bool have_artifacts_ = false;
  std::size_t episodes_stored_ = 0, tests_stored_ = 0;
};

}  // namespace bipedlab
