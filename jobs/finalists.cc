#include "jobs/finalists.h"

#include <filesystem>
#include <fstream>

#include "core/config.h"
#include "db/experiment_db.h"
#include "jobs/experiment_store.h"

namespace bipedlab {

namespace {

// the newest checkpoint's loop state of DIR's newest run (a finished run's is the learning's last)
nlohmann::json newest_state(const std::string& dir) {
  const std::string path = ExperimentStore::db_path(dir);
  if (!std::filesystem::exists(path))
    throw ConfigError(dir + ": no experiment.db (not a run's --out)");
  auto d = db::ExperimentDb::open(path, false);
  const auto run = d->last_run();
  if (!run) throw ConfigError(path + ": no run in it");
  if (run->status != "finished")
    throw ConfigError(path + ": the run is " + run->status + ", not finished (--resume it first)");
  const std::vector<int> eps = d->checkpoint_episodes(run->id);
  const auto ck = eps.empty() ? std::nullopt : d->checkpoint(run->id, eps.front());
  if (!ck) throw ConfigError(path + ": the run has no checkpoint");
  return nlohmann::json::parse(ck->state);
}

// report.json's re-test of the finalist tested after `episode`, as it was tested (not the
// initial policy's entry, nor one of learn.retest.scales' scaled copies); null without one
nlohmann::json retest_of(const std::string& dir, int episode) {
  std::ifstream in(dir + "/report.json");
  if (!in) return nullptr;
  const nlohmann::json report = nlohmann::json::parse(in, nullptr, false);
  if (report.is_discarded() || !report.contains("retest")) return nullptr;
  for (const auto& r : report["retest"])
    if (!r.value("initial", false) && r.value("scale", 1.0) == 1.0 &&
        r.value("episode", -2) == episode)
      return r;
  return nullptr;
}

}  // namespace

std::vector<FinalistPolicy> finalist_policies(const std::string& dir) {
  const nlohmann::json state = newest_state(dir);
  if (!state.contains("finalists") || state["finalists"].empty())
    throw ConfigError(dir + ": the run has no re-tested finalists (learn.retest.finalists 0)");
  const nlohmann::json shipped = ConfigNode::load_file(dir + "/policy_optimized.json").json();
  if (!shipped.contains("actor") || !shipped["actor"].is_object())
    throw ConfigError(dir + "/policy_optimized.json: no learned actor in it");
  std::vector<FinalistPolicy> out;
  for (const auto& f : state["finalists"]) {
    FinalistPolicy p;
    p.test = f.at("test");
    p.episode = p.test.at("episode").get<int>();
    p.retest = retest_of(dir, p.episode);
    p.policy = shipped;
    p.policy["actor"]["actor"] = f.at("actor");
    out.push_back(std::move(p));
  }
  return out;
}

}  // namespace bipedlab
