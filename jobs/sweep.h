// sweep: `mpirun -np N bipedlab --headless sweep FILE --out DIR` — the configurations × seeds
// of a sweep file (docs/sweep.md) run as experiments (jobs/experiment.h) across Open MPI ranks.
// Rank 0 validates the file, broadcasts it (or an abort), hands out the jobs one at a time to
// whichever worker is free, and alone writes what comes back: each run's files, the experiment
// database and the comparison report (mean ± std per configuration). Each worker runs its job on
// its own embedded lockstep simulated robot. Only this library includes <mpi.h>
// (cmake/Layering.cmake); the parts below without MPI (the sweep file, the job messages, the
// summary) are plain functions so they can be tested and reused without a launcher.
#pragma once

#include <cstdint>
#include <nlohmann/json.hpp>
#include <string>
#include <vector>

#include "core/cli.h"
#include "core/plot_spec.h"
#include "jobs/experiment.h"
#include "jobs/experiment_output.h"

namespace bipedlab {

// one experiment of a sweep: a configuration with one seed
struct SweepJob {
  int index = 0;  // 0-based, in the order configs (by name) × seeds
  std::string config;
  std::uint64_t seed = 0;
};

// a validated sweep file: every configuration resolved (base + its merge patch) and accepted by
// ExperimentConfig::parse
struct SweepSpec {
  std::string origin;  // the sweep file, for messages
  // name → the resolved experiment config (JSON, without the seed), in name order
  std::vector<std::pair<std::string, nlohmann::json>> configs;
  std::vector<std::uint64_t> seeds;
  // the embedded robots' estimator config ("estimator": a file; empty: the default file)
  std::string estimator;

  std::vector<SweepJob> jobs() const;
  // the job's experiment config text (the resolved config with "seed": job.seed) and parsed
  std::string job_config_text(const SweepJob& job) const;
  ExperimentConfig job_config(const SweepJob& job) const;

  // throws ConfigError naming the file and the key: unknown keys, a missing or unreadable
  // base, an override the experiment's parser refuses, no configs, no or repeated seeds,
  // repeated or unusable config names. A relative base path is taken from the sweep file's
  // directory if it exists there, else from the current directory.
  static SweepSpec load(const std::string& path);
  static SweepSpec parse(const std::string& text, const std::string& origin,
                         const std::string& base_dir);
  // what rank 0 broadcasts (the workers never read the file)
  nlohmann::json to_json() const;
  static SweepSpec from_json(const nlohmann::json& j);
};

// a finished job as rank 0 receives it: the experiment's result, as much of it as the run's
// files need (report, episodes, tests, the long walks' traces, the policy, the dataset)
struct SweepOutcome {
  SweepJob job;
  int rank = 0;      // which rank ran it
  std::string host;  // and on which machine
  bool ok = false;
  std::string error;
  double wall_seconds = 0.0;  // of the job on its rank
  // for the experiment database: the worker's code version and machine, and when it ran (UTC)
  std::string code_version, machine, started, finished;
  ExperimentResult result;
};

// the job message a worker sends back (CBOR of a JSON object); decode throws
// std::runtime_error on a message that is not one
std::vector<std::uint8_t> encode_outcome(const SweepOutcome& o);
SweepOutcome decode_outcome(const std::vector<std::uint8_t>& bytes);

// run one job on a fresh embedded lockstep simulated robot, as `bipedlab --headless experiment`
// does with the same config and seed; never throws (a failure is in the outcome)
SweepOutcome run_sweep_job(const SweepSpec& spec, const SweepJob& job, int rank);

// the comparison report of the jobs done so far (DIR/sweep.json, docs/sweep.md)
nlohmann::json sweep_summary(const SweepSpec& spec, const std::vector<SweepOutcome>& done,
                             int total_jobs);
// mean ± std per configuration of the final optimized speed and initial speed, and of the
// improvement (one plot each, error bars: the sample std over the seeds)
PlotSpec sweep_speed_plot(const nlohmann::json& summary);
PlotSpec sweep_improvement_plot(const nlohmann::json& summary);

// the headless command (its help: app/command_help.cc); under an MPI launcher it calls MPI_Init and
// MPI_Finalize itself, without one it runs the jobs in this process and never starts MPI. Rank
// 0 draws the runs' and the sweep's plots with png (the program's renderer; empty: no plots)
int cmd_sweep(const Args& args, const PlotWriter& png);

}  // namespace bipedlab
