// state_views: the window's views of the robot's state — the servo table, the plots and the 3D
// view — and the frame they show: the live stream's newest (the 3D view at ≤ 30 Hz, not while
// the gait editor previews a posture in it) or a replayed log's at its position; stale once
// the frames stop for 300 ms while something is shown.
#pragma once

#include <chrono>
#include <vector>

#include "core/estimator.h"
#include "net/bipedlab.pb.h"
#include "ui/feed.h"

namespace bipedlab::ui {

class GaitEditor;
class PlotPanel;
class RobotView;
class ServoTable;

class StateViews {
 public:
  // `view` is nullptr without OpenGL
  StateViews(ServoTable* table, PlotPanel* plots, RobotView* view, const GaitEditor* editor);

  // the frames drained from the live stream this tick (oldest first; none: nothing changes)
  void show_live(const std::vector<wire::StateFrame>& frames);
  // a replayed stretch up to the position: all into the plots (with the re-run estimates, one
  // per frame, when given), the last one in the table and the 3D view
  void show_replayed(const std::vector<wire::StateFrame>& frames,
                     const std::vector<Estimate>* reestimated);
  // stale: frames stopped (or never came on this link) while something is shown; true if that
  // changed
  bool follow_stale(const LinkStats& stats);
  void set_stale(bool stale);
  // nothing shown any more (the plots emptied)
  void forget();

  bool have_frame() const { return have_frame_; }
  const wire::StateFrame& latest() const { return latest_; }
  bool stale() const { return stale_; }
  PlotPanel* plots() const { return plots_; }

 private:
  ServoTable* table_;
  PlotPanel* plots_;
  RobotView* view_;
  const GaitEditor* editor_;
  wire::StateFrame latest_;
  bool have_frame_ = false, stale_ = false;
  std::chrono::steady_clock::time_point next_view_{};  // when the 3D view's next frame is due
};

}  // namespace bipedlab::ui
