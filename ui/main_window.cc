#include "ui/main_window.h"

#include <QCheckBox>
#include <QCloseEvent>
#include <QDockWidget>
#include <QGroupBox>
#include <QLabel>
#include <QLineEdit>
#include <QMenu>
#include <QMenuBar>
#include <QOpenGLContext>
#include <QPushButton>
#include <QScrollArea>
#include <QSettings>
#include <QShowEvent>
#include <QSplitter>
#include <QTabWidget>
#include <QVBoxLayout>

#include "ui/experiment_panel.h"
#include "ui/gait_editor.h"
#include "ui/identify_panel.h"
#include "ui/plot_panel.h"
#include "ui/policy_walker.h"
#include "ui/replay_panel.h"
#include "ui/robot_view.h"
#include "ui/servo_table.h"

namespace bipedlab::ui {

namespace {
// a panel in a frameless scroll area; `fit_width`: it scrolls only vertically
QScrollArea* scrolled(QWidget* w, bool fit_width) {
  auto* scroll = new QScrollArea();
  scroll->setWidget(w);
  scroll->setWidgetResizable(true);
  scroll->setFrameShape(QFrame::NoFrame);
  if (fit_width) scroll->setHorizontalScrollBarPolicy(Qt::ScrollBarAlwaysOff);
  return scroll;
}
}  // namespace

MainWindow::MainWindow(const WindowOptions& opts, QWidget* parent)
    : QMainWindow(parent), opts_(opts) {
  setWindowTitle("BipedLab");
  session_ = new Session(this);
  walker_ = std::make_unique<PolicyWalker>(session_->robot());
  walker_->set_recording(session_->recording());  // its targets go into a running recording
  status_ = std::make_unique<StatusBarController>(this);
  make_centre();
  // the controllers whose boxes make the robot panel
  connection_ = std::make_unique<ConnectionController>(session_, this);
  modes_ = std::make_unique<ModeController>(this, session_, walker_.get(), status_.get());
  recording_ = std::make_unique<RecordingController>(this, session_, walker_.get(), status_.get(),
                                                     opts_.persist);
  sim_ = std::make_unique<SimControls>(session_, status_.get());
  identify_ = new IdentifyPanel(session_);
  tabs_->addTab(scrolled(identify_, false), "Identify");
  make_docks();
  // the controllers of what the panels show
  views_ = std::make_unique<StateViews>(table_, plots_, view_, editor_);
  replay_ = std::make_unique<ReplayController>(replay_panel_, views_.get(), status_.get(),
                                               ReplayWindow{this, tabs_, replay_dock_, robot_dock_},
                                               opts_.persist);
  make_menus();
  wire_controllers();
  wire_panels();
  start();
}

MainWindow::~MainWindow() {
  timer_.stop();
  identify_->shutdown();  // its routine may drive the robot through the session's client
  recording_->stop();     // the log is closed cleanly before anything it records goes away
  modes_.reset();         // STOP's event filter goes before the walk it stops
  walker_.reset();        // its worker ends before the session's client closes
}

void MainWindow::make_centre() {
  const RobotDescription& robot = session_->robot();
  // the 3D view beside the plots
  split_ = new QSplitter(Qt::Horizontal);
  QOpenGLContext probe;  // the 3D view needs a GL context (not on the offscreen platform)
  if (opts_.view3d && probe.create()) {
    view_ = new RobotView(robot);
    split_->addWidget(view_);
  } else {
    auto* none = new QLabel("3D view unavailable: no OpenGL context on this display");
    none->setAlignment(Qt::AlignCenter);
    split_->addWidget(none);
  }
  plots_ = new PlotPanel(robot);
  split_->addWidget(plots_);
  split_->setSizes({560, 640});
  // the live view and the experiment panel: tabs of the centre
  tabs_ = new QTabWidget();
  tabs_->setDocumentMode(true);
  // the replay's scrub bar above the plots and the 3D view (shown while a log is open)
  replay_panel_ = new ReplayPanel(robot);
  auto* live = new QWidget();
  auto* lv = new QVBoxLayout(live);
  lv->setContentsMargins(0, 0, 0, 0);
  lv->setSpacing(0);
  lv->addWidget(replay_panel_->scrub_bar());
  lv->addWidget(split_, 1);
  tabs_->addTab(live, "Live");
  // scrolled: the panel's plots never make the window taller than the screen
  experiment_ = new ExperimentPanel(robot);
  tabs_->addTab(scrolled(experiment_, false), "Experiment");
  setCentralWidget(tabs_);
}

void MainWindow::make_docks() {
  const RobotDescription& robot = session_->robot();
  // left: connection and modes; the panel scrolls rather than making the window tall
  robot_dock_ = new QDockWidget("Robot", this);
  robot_dock_->setObjectName("dock_robot");
  QScrollArea* scroll = scrolled(make_robot_panel(), true);
  scroll->setMaximumWidth(350);
  scroll->setMinimumWidth(scroll->widget()->sizeHint().width() + 16);
  robot_dock_->setWidget(scroll);
  robot_dock_->setFeatures(QDockWidget::DockWidgetMovable | QDockWidget::DockWidgetFloatable);
  addDockWidget(Qt::LeftDockWidgetArea, robot_dock_);
  // the gait editor: a tab beside the robot panel
  auto* gdock = new QDockWidget("Gait editor", this);
  gdock->setObjectName("dock_gait");
  editor_ = new GaitEditor(robot);
  gdock->setWidget(scrolled(editor_, true));
  gdock->setFeatures(QDockWidget::DockWidgetMovable | QDockWidget::DockWidgetFloatable |
                     QDockWidget::DockWidgetClosable);
  addDockWidget(Qt::LeftDockWidgetArea, gdock);
  tabifyDockWidget(robot_dock_, gdock);
  // the replay's info panel: a tab beside them, in front while a log is open
  replay_dock_ = new QDockWidget("Replay", this);
  replay_dock_->setObjectName("dock_replay");
  replay_dock_->setWidget(scrolled(replay_panel_, true));
  replay_dock_->setFeatures(QDockWidget::DockWidgetMovable | QDockWidget::DockWidgetFloatable);
  addDockWidget(Qt::LeftDockWidgetArea, replay_dock_);
  tabifyDockWidget(robot_dock_, replay_dock_);
  robot_dock_->raise();
  // bottom: the servo table
  servo_dock_ = new QDockWidget("Servos", this);
  servo_dock_->setObjectName("dock_servos");
  table_ = new ServoTable(robot);
  servo_dock_->setWidget(table_);
  servo_dock_->setFeatures(QDockWidget::DockWidgetMovable | QDockWidget::DockWidgetFloatable);
  addDockWidget(Qt::BottomDockWidgetArea, servo_dock_);
}

QWidget* MainWindow::make_robot_panel() {
  // the connection, the modes, the session log and the 3D view's options, top to bottom
  auto* w = new QWidget();
  auto* v = new QVBoxLayout(w);
  v->addWidget(connection_->box());
  v->addWidget(modes_->box());
  v->addWidget(make_log_box());
  v->addWidget(make_view_box());
  v->addStretch(1);
  return w;
}

QWidget* MainWindow::make_log_box() {
  // recording the session, and opening a log to replay
  auto* g = new QGroupBox("Session log");
  auto* v = new QVBoxLayout(g);
  v->addWidget(recording_->button());
  auto* open = new QPushButton("Open session log…");
  open->setToolTip("replay a session log: the plots and the 3D view follow a scrub bar");
  open->setFocusPolicy(Qt::TabFocus);
  connect(open, &QPushButton::clicked, this, [this] { replay_->open_dialog(); });
  v->addWidget(open);
  return g;
}

QWidget* MainWindow::make_view_box() {
  // the view's options
  auto* g = new QGroupBox("3D view");
  auto* v = new QVBoxLayout(g);
  ghost_ = new QCheckBox("ground-truth ghost (sim)");
  ghost_->setToolTip("the simulator's true torso orientation, drawn translucent");
  ghost_->setChecked(false);
  connect(ghost_, &QCheckBox::toggled, this, [this](bool on) {
    if (view_) view_->set_ghost(on);
  });
  v->addWidget(ghost_);
  return g;
}

void MainWindow::make_menus() {
  QMenu* file = menuBar()->addMenu("&File");
  replay_->add_actions(file);
  file->addSeparator();
  recording_->add_action(file);
  file->addSeparator();
  file->addAction("&Quit", this, &QWidget::close, QKeySequence(QKeySequence::Quit));
  QMenu* robot = menuBar()->addMenu("&Robot");
  modes_->add_actions(robot);
  robot->addSeparator();
  robot->addAction("Identification routine…", this, &MainWindow::identify_routine);
  robot->addAction("Identify…", this, &MainWindow::identify);
  robot->addSeparator();
  sim_->add_menu(robot);
  QMenu* view = menuBar()->addMenu("&View");
  for (QDockWidget* d : findChildren<QDockWidget*>()) view->addAction(d->toggleViewAction());
  view->addAction("reset the 3D camera", this, [this] {
    if (view_) view_->reset_camera();
  });
}

void MainWindow::wire_controllers() {
  // the connection panel's buttons; STOP as an observer takes the lease at the next connection
  connect(connection_.get(), &ConnectionController::connect_requested, this,
          &MainWindow::connect_robot);
  connect(connection_.get(), &ConnectionController::disconnect_requested, this, [this] {
    recording_->stop();  // stopping the session closes its log
    session_->close();
  });
  connect(modes_.get(), &ModeController::lease_needed, connection_.get(),
          &ConnectionController::want_lease);
  connect(modes_.get(), &ModeController::learn_requested, this, &MainWindow::learn);
  // replay: the live session stops while a log stands in for it, and comes back after
  connect(replay_.get(), &ReplayController::leaving_live, this, [this] {
    recording_->stop();
    walker_->stop(wire::MODE_STOP);
    session_->close();
  });
  connect(replay_.get(), &ReplayController::opened, this,
          [this](const QString& path, const QString& robot) {
            connection_->set_replay(path, robot);
            recording_->set_replaying(true);
            update_link();
          });
  connect(replay_.get(), &ReplayController::closed, this, [this] {
    connection_->set_replay({});
    recording_->set_replaying(false);
    connect_robot();
  });
  connect(replay_.get(), &ReplayController::shown, this, &MainWindow::update_status);
  connect(session_, &Session::changed, this, &MainWindow::update_link);
}

void MainWindow::wire_panels() {
  // the experiment's end in the status bar; a recording marks its run
  connect(experiment_, &ExperimentPanel::finished, this, [this](bool, const QString& msg) {
    status_->say(QString("experiment: %1").arg(msg), 20000);
  });
  for (auto sig : {&IdentifyPanel::routine_finished, &IdentifyPanel::identify_finished})
    connect(identify_, sig, this, [this](bool, const QString& msg) {
      status_->say(QString("identify: %1").arg(msg), 20000);
    });
  recording_->mark(experiment_);
  // the servo table: a torque checkbox sends a ServoWrite; right-click injects a sim fault
  connect(table_, &ServoTable::torque_toggled, this, [this](int j, bool on) {
    wire::ServoWrite w;
    w.set_joint(static_cast<std::uint32_t>(j));
    w.set_set_torque_enable(true);
    w.set_torque_enable(on);
    if (!session_->send_servo_write(w))
      status_->say("torque: not the controller (take over to command)", 4000);
  });
  sim_->attach(table_);
  wire_gait_editor();
}

void MainWindow::wire_gait_editor() {
  connect(editor_, &GaitEditor::capture_requested, this, [this] {
    if (!views_->have_frame() || views_->latest().servos_size() != kNumJoints) {
      status_->say("capture: no frame from the robot yet", 4000);
      return;
    }
    JointVector q;
    for (int i = 0; i < kNumJoints; ++i) q[i] = views_->latest().servos(i).angle_rad();
    editor_->capture(q);
  });
  connect(editor_, &GaitEditor::send_posture, this, [this](const JointVector& q) {
    // the posture first, then the mode: the loop applies them in this order
    if (!session_->send_posture(q) || !session_->send_mode(wire::MODE_POSTURE))
      status_->say("posture: not the controller (take over to command)", 4000);
    else
      status_->say("sent: the edited posture (posture mode)", 3000);
  });
  connect(editor_, &GaitEditor::upload_gait, this, [this](const std::string& json) {
    try {
      Gait::parse(json, "the gait editor", session_->robot());  // the robot would refuse it
    } catch (const std::exception& e) {
      status_->say(QString("gait: %1").arg(e.what()), 6000);
      return;
    }
    if (!session_->send_gait(json))
      status_->say("gait: not the controller (take over to command)", 4000);
    else
      status_->say("sent: the edited gait (used at the next Walk)", 3000);
  });
  connect(editor_, &GaitEditor::edited, this, [this] {
    if (view_ && editor_->preview()) {
      view_->scene().pose(editor_->posture(editor_->current()));
      view_->update();
    }
  });
}

void MainWindow::start() {
  // the tick at 20 ms
  connect(&timer_, &QTimer::timeout, this, &MainWindow::tick);
  timer_.setTimerType(Qt::PreciseTimer);
  timer_.start(20);
  // the layout, the preferences, then what the options override
  resize(1500, 950);
  resizeDocks({servo_dock_}, {260}, Qt::Vertical);
  if (opts_.persist) load_settings();
  if (opts_.have_address) address_edit()->setText(QString::fromStdString(opts_.address));
  if (opts_.have_key_file) key_edit()->setText(QString::fromStdString(opts_.key_file));
  if (replay_dock_->isHidden()) replay_dock_->show();  // a saved layout may have hidden it
  recording_->refresh();
  update_link();
  // a log to replay, or the robot
  if (!opts_.replay.empty()) {
    QString why;
    if (!open_replay(QString::fromStdString(opts_.replay), &why, true))
      status_->say(QString("replay: %1").arg(why), 20000);
  } else if (opts_.autoconnect) {
    connect_robot();
  }
}

void MainWindow::connect_robot() {
  if (replay_->replaying()) return replay_->close();  // it connects
  connection_->open();
  update_link();
}

void MainWindow::learn() {
  tabs_->setCurrentIndex(1);  // the experiment panel
  if (experiment_->prompting())
    experiment_->answer_prompt(true);  // F10 is the operator prompt's Continue
  else if (!experiment_->running())
    experiment_->start_interactive();
}

void MainWindow::identify_routine() {
  tabs_->setCurrentIndex(2);  // the identify panel
  identify_->routine_interactive();
}

void MainWindow::identify() {
  tabs_->setCurrentIndex(2);
  identify_->identify_interactive();
}

void MainWindow::tick() {
  const auto t_start = std::chrono::steady_clock::now();
  ++ticks_;
  const double dt = last_tick_ == std::chrono::steady_clock::time_point{}
                        ? 0.0
                        : std::chrono::duration<double>(t_start - last_tick_).count();
  last_tick_ = t_start;
  // what the link brought since the last tick
  session_->poll();
  frames_.clear();
  session_->feed()->drain(frames_, stats_);
  recording_->check();                          // a log that failed stops at once
  if (ticks_ % 10 == 0) recording_->refresh();  // its indicator at 5 Hz
  if (replay_->replaying()) {
    // the log drives the window; a live link (only an emergency stop opens one) is not shown
    replay_->advance(dt);
  } else {
    views_->show_live(frames_);
    if (views_->follow_stale(stats_)) update_status();
  }
  // the plots at most every 40 ms (25 Hz: a 20 s window moves by a 500th of its width per
  // replot), so that their redraw leaves the 3D view the frame rate; a page not drawn now is
  // drawn at a later tick
  if (t_start - last_replot_ >= std::chrono::milliseconds(40)) {
    plots_->refresh();
    last_replot_ = t_start;
  }
  if (ticks_ % 10 == 0) update_status();  // the text figures at 5 Hz
  tick_ms_ +=
      std::chrono::duration<double, std::milli>(std::chrono::steady_clock::now() - t_start).count();
}

void MainWindow::update_status() {
  // the robot panel's figures, the robot's mode, the status bar's link indicator
  const wire::StateFrame* f = views_->have_frame() ? &views_->latest() : nullptr;
  connection_->show_figures(stats_, f);
  if (f) modes_->show_frame(*f);
  status_->show_link(session_->link(), views_->stale(), stats_, replay_->path(), view_);
}

void MainWindow::update_link() {
  // the link's state, and what the lease allows
  connection_->show_link(views_->stale());
  modes_->update_buttons();
  sim_->update_actions();
  identify_->refresh();
  update_status();
}

void MainWindow::load_settings() {
  QSettings s;
  connection_->load_settings(s);
  plots_->set_window(s.value("plots/window", 20).toInt());
  if (s.contains("plots/series")) plots_->set_selected(s.value("plots/series").toStringList());
  ghost_->setChecked(s.value("view/ghost", false).toBool());
  modes_->load_settings(s);
  if (s.contains("experiment/config")) {
    QString why;
    experiment_->set_config(s.value("experiment/config").toString(), &why);
  }
  if (s.contains("experiment/out")) experiment_->set_out_dir(s.value("experiment/out").toString());
  if (s.contains("window/geometry")) restoreGeometry(s.value("window/geometry").toByteArray());
  if (s.contains("window/state")) restoreState(s.value("window/state").toByteArray());
  if (s.contains("window/split")) split_->restoreState(s.value("window/split").toByteArray());
}

void MainWindow::save_settings() {
  QSettings s;
  connection_->save_settings(s);
  s.setValue("plots/window", plots_->window());
  s.setValue("plots/series", plots_->selected());
  s.setValue("view/ghost", ghost_->isChecked());
  modes_->save_settings(s);
  s.setValue("experiment/config", experiment_->config_path());
  s.setValue("experiment/out", experiment_->out_dir());
  s.setValue("window/geometry", saveGeometry());
  s.setValue("window/state", saveState());
  s.setValue("window/split", split_->saveState());
}

void MainWindow::showEvent(QShowEvent* e) {
  QMainWindow::showEvent(e);
  if (e->spontaneous()) return;  // the window system's (de-iconified): it decides the focus
  // without a window manager (a kiosk-style robot laptop, a test's Xvfb) nobody else gives the
  // window the focus, and keys go nowhere until a click; Qt's xcb plugin turns this into
  // XSetInputFocus once the window is mapped (with a manager: a request to activate it)
  raise();
  activateWindow();
}

void MainWindow::closeEvent(QCloseEvent* e) {
  recording_->stop();  // closing the app closes the log cleanly
  if (opts_.persist) save_settings();
  QMainWindow::closeEvent(e);
}

}  // namespace bipedlab::ui
