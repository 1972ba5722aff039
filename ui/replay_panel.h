// replay_panel: a session log in the app (docs/ui.md, "Replay"). The panel holds the opened
// ReplayLog and the replay's position on its timeline; it shows the log's header (robot,
// source, program, meta), where a cut-short log stops, the frame at the position (time, cycle,
// mode, status), the episode markers and the events (mode changes, commands, notes) — a click
// jumps there — and runs the estimator over the log ("Re-run estimator", a worker thread).
// Its scrub bar (slider, play/pause, speed 0.25×-4×, one frame back / forward) is a separate
// widget the window places above the plots and the 3D view; the window shows the frames the
// panel's position_changed names, so the plots, the 3D view and the servo table move together.
#pragma once

#include <QString>
#include <QWidget>
#include <future>
#include <memory>

#include "core/robot.h"
#include "ui/replay_log.h"

class QComboBox;
class QLabel;
class QListWidget;
class QPushButton;
class QSlider;
class QToolButton;

namespace bipedlab::ui {

class ReplayPanel : public QWidget {
  Q_OBJECT

 public:
  explicit ReplayPanel(const RobotDescription& robot, QWidget* parent = nullptr);
  ~ReplayPanel() override;  // waits for a re-estimation in flight

  // open a log; false with one line naming the file and the problem (not a log, ...); a log
  // cut short opens to its last valid record and stop_message() says where it stops
  bool open(const QString& path, QString* why);
  void close();
  bool is_open() const { return log_ != nullptr; }
  ReplayLog* log() { return log_.get(); }
  QString path() const;
  // "" for a complete log
  QString stop_message() const;

  // the position on the log's timeline (s from its first frame) and the frame shown there
  double position() const { return pos_; }
  std::size_t index() const { return index_; }
  void seek(double t);  // a jump (the slider, a marker, an event)
  void step(int frames);
  void set_playing(bool on);
  bool playing() const { return playing_; }
  void set_speed(double factor);  // 0.25, 0.5, 1, 2, 4
  double speed() const { return speed_; }
  // while playing: move on by wall_s × speed (the window's timer calls it)
  void advance(double wall_s);
  // the window read the frame at the position: show its time, cycle, mode and status
  void show_frame(const wire::StateFrame& f);
  QString at_text() const;

  // run the estimator over the log on a worker thread; poll() (each tick) takes the result
  bool start_reestimate(QString* why);
  bool reestimating() const { return pending_.valid(); }
  const Reestimate* reestimated() const { return re_ && re_->ok ? re_.get() : nullptr; }
  QString reestimate_text() const;
  void poll();

  QWidget* scrub_bar() const { return bar_; }
  QSlider* slider() const { return slider_; }
  QToolButton* play_button() const { return play_; }
  QComboBox* speed_box() const { return speed_box_; }
  QListWidget* marker_list() const { return markers_; }
  QListWidget* event_list() const { return events_; }
  QPushButton* reestimate_button() const { return re_btn_; }
  QLabel* header_label() const { return header_lbl_; }

 signals:
  // the frame to show changed; `jump`: not the next frames in order (rebuild the plots)
  void position_changed(std::size_t index, bool jump);
  void reestimate_done(bool ok, const QString& summary);
  void close_requested();  // "Back to live"

 private:
  void go(double t, bool jump);
  void update_bar();
  void fill();

  RobotDescription robot_;
  std::unique_ptr<ReplayLog> log_;
  double pos_ = 0.0, speed_ = 1.0;
  std::size_t index_ = 0;
  bool playing_ = false, updating_ = false;
  std::future<Reestimate> pending_;
  std::unique_ptr<Reestimate> re_;
  QWidget* bar_ = nullptr;
  QSlider* slider_ = nullptr;
  QToolButton *play_ = nullptr, *back_ = nullptr, *fwd_ = nullptr;
  QComboBox* speed_box_ = nullptr;
  QLabel *time_lbl_ = nullptr, *header_lbl_ = nullptr, *stop_lbl_ = nullptr, *at_lbl_ = nullptr;
  QLabel* re_lbl_ = nullptr;
  QListWidget *markers_ = nullptr, *events_ = nullptr;
  QPushButton *re_btn_ = nullptr, *live_btn_ = nullptr;
};

}  // namespace bipedlab::ui
