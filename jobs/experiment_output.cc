#include "jobs/experiment_output.h"

#include <sys/stat.h>

#include <cerrno>
#include <cstring>
#include <fstream>
#include <utility>

namespace bipedlab {

rec::EpisodeMarker episode_marker(const EpisodeRecord& e) {
  rec::EpisodeMarker m;
  m.episode = e.episode;
  m.reward = e.reward_sum;
  m.steps = e.steps;
  m.fall = e.fell;
  m.speed_cm_s = e.speed_cm_s;
  m.extra = {{"reward_mean", e.reward_mean}, {"sim_s", e.sim_s}};
  return m;
}

bool holds_previous_run(const std::string& dir) {
  struct stat st {};
  return ::stat((dir + "/report.json").c_str(), &st) == 0;
}

bool make_run_dir(const std::string& dir, std::string* why) {
  if (dir.empty()) {
    if (why) *why = "expected a directory";
    return false;
  }
  if (::mkdir(dir.c_str(), 0755) != 0 && errno != EEXIST) {
    if (why) *why = "cannot create the directory " + dir + ": " + std::strerror(errno);
    return false;
  }
  struct stat st {};
  if (::stat(dir.c_str(), &st) != 0 || !S_ISDIR(st.st_mode)) {
    if (why) *why = dir + " is not a directory";
    return false;
  }
  return true;
}

PlotSpec learning_curve_plot(const std::vector<EpisodeRecord>& episodes) {
  PlotSpec lc{"Learning curve (thesis Fig 5.6)", "episode", "average reward per step", {}, false};
  PlotSeries ls{"average reward ± std", {}, {}, {}, PlotSeries::Style::kLineDots};
  for (const auto& e : episodes) {
    ls.x.push_back(e.episode);
    ls.y.push_back(e.reward_mean);
    ls.err.push_back(e.reward_std);
  }
  lc.series.push_back(ls);
  return lc;
}

PlotSpec before_after_plot(const WalkResult& initial, const WalkResult& optimized) {
  PlotSpec ba{"Initial vs optimized policy (thesis Figs 5.8-5.9)",
              "time (s)",
              "forward distance (m)",
              {},
              false};
  for (const auto& [name, w] :
       {std::pair<std::string, const WalkResult*>{"initial", &initial}, {"optimized", &optimized}})
    ba.series.push_back({name + " (" + std::to_string(w->speed_cm_s).substr(0, 4) + " cm/s)",
                         w->trace_t,
                         w->trace_x,
                         {},
                         PlotSeries::Style::kLine});
  return ba;
}

PlotSpec pca_state_plot(const PcaResult& pca) {
  PlotSpec pc{"Internal representation (PCA, thesis Fig 5.3)", "state PC1", "state PC2", {}, false};
  PlotSeries pts{"states along the walk", {}, {}, {}, PlotSeries::Style::kLineDots};
  for (Eigen::Index i = 0; i < pca.state_pc.rows(); ++i) {
    pts.x.push_back(pca.state_pc(i, 0));
    pts.y.push_back(pca.state_pc(i, 1));
  }
  pc.series.push_back(pts);
  return pc;
}

PlotSpec pca_action_plot(const PcaResult& pca) {
  PlotSpec pa{"State PC1 vs action PC1", "state PC1", "action PC1", {}, false};
  PlotSeries s{"(x, u) along the walk", {}, {}, {}, PlotSeries::Style::kLineDots};
  for (Eigen::Index i = 0; i < pca.state_pc.rows(); ++i) {
    s.x.push_back(pca.state_pc(i, 0));
    s.y.push_back(pca.action_pc[i]);
  }
  pa.series.push_back(s);
  return pa;
}

std::vector<std::string> write_experiment_outputs(const ExperimentResult& r,
                                                  const nlohmann::json& report,
                                                  const std::string& dir, const PlotWriter& plot,
                                                  std::vector<std::string>* problems) {
  std::vector<std::string> written;
  auto problem = [&](const std::string& p) {
    if (problems) problems->push_back(p);
  };
  auto saved = [&](const std::string& path, const std::function<void()>& save) {
    try {
      save();
      written.push_back(path);
    } catch (const std::exception& e) {
      problem(path + ": " + e.what());
    }
  };
  InversePolicy initial = r.policy;
  initial.actor = nullptr;
  saved(dir + "/policy_initial.json", [&] { initial.save(dir + "/policy_initial.json"); });
  saved(dir + "/policy_optimized.json", [&] { r.policy.save(dir + "/policy_optimized.json"); });
  {
    const std::string path = dir + "/episodes.csv";
    std::ofstream f(path);
    f << "episode,sim_s,steps,reward_mean,reward_std,reward_sum,fell,speed_cm_s,actor_rate,"
         "critic_rate,mean_abs_D,critic_corr,critic_bias,critic_ev,actor_mean_deg\n";
    for (const auto& e : r.episodes)
      f << e.episode << "," << e.sim_s << "," << e.steps << "," << e.reward_mean << ","
        << e.reward_std << "," << e.reward_sum << "," << (e.fell ? 1 : 0) << "," << e.speed_cm_s
        << "," << e.actor_rate << "," << e.critic_rate << "," << e.mean_abs_D << ","
        << e.critic_corr << "," << e.critic_bias << "," << e.critic_ev << "," << e.actor_mean_deg
        << "\n";
    if (f.flush())
      written.push_back(path);
    else
      problem(path + ": cannot write");
  }
  std::vector<std::pair<PlotSpec, std::string>> plots = {
      {learning_curve_plot(r.episodes), dir + "/learning_curve.png"},
      {before_after_plot(r.initial_long, r.optimized_long), dir + "/before_after.png"}};
  if (r.dataset.size() > 2) plots.push_back({pca_state_plot(pca_of(r.dataset)), dir + "/pca.png"});
  for (const auto& [spec, path] : plots) {
    std::string why;
    if (plot && plot(spec, path, &why))
      written.push_back(path);
    else
      problem(why.empty() ? path + ": not written" : why);
  }
  saved(dir + "/report.json",
        [&] { write_file_atomic(dir + "/report.json", report.dump(2) + "\n"); });
  return written;
}

}  // namespace bipedlab
