#include "ui/state_views.h"

#include "ui/gait_editor.h"
#include "ui/plot_panel.h"
#include "ui/robot_view.h"
#include "ui/servo_table.h"

namespace bipedlab::ui {

namespace {
constexpr auto kStaleAfter = std::chrono::milliseconds(300);    // 30 missed frames
constexpr auto kViewPeriod = std::chrono::microseconds(33333);  // the 3D view at ≤ 30 Hz
}  // namespace

StateViews::StateViews(ServoTable* table, PlotPanel* plots, RobotView* view,
                       const GaitEditor* editor)
    : table_(table), plots_(plots), view_(view), editor_(editor) {}

void StateViews::show_live(const std::vector<wire::StateFrame>& frames) {
  if (frames.empty()) return;
  latest_ = frames.back();
  have_frame_ = true;
  plots_->append(frames);
  table_->show_frame(latest_);
  // the 3D view at its own pace, on deadlines a period apart: paced by the time since its last
  // frame, the 50 Hz tick drew it at every other tick (25 Hz); a view that fell behind by more
  // than a period starts afresh. The gait editor's preview keeps the view for itself
  const auto now = std::chrono::steady_clock::now();
  if (view_ && !editor_->preview() && now >= next_view_) {
    next_view_ = now - next_view_ > kViewPeriod ? now + kViewPeriod : next_view_ + kViewPeriod;
    view_->show_frame(latest_);
  }
}

void StateViews::show_replayed(const std::vector<wire::StateFrame>& frames,
                               const std::vector<Estimate>* reestimated) {
  if (frames.empty()) return;
  plots_->append(frames, reestimated);
  latest_ = frames.back();
  have_frame_ = true;
  table_->show_frame(latest_);
  // a replayed position is posed at once
  if (view_ && !editor_->preview()) view_->show_frame(latest_);
}

bool StateViews::follow_stale(const LinkStats& stats) {
  const bool stale =
      have_frame_ && (!stats.any || std::chrono::steady_clock::now() - stats.last > kStaleAfter);
  if (stale == stale_) return false;
  set_stale(stale);
  return true;
}

void StateViews::set_stale(bool stale) {
  stale_ = stale;
  table_->set_stale(stale);
  plots_->set_stale(stale);
  if (view_) view_->set_stale(stale);
}

void StateViews::forget() {
  have_frame_ = false;
  plots_->clear();
}

}  // namespace bipedlab::ui
