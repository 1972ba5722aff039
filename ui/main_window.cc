#include "ui/main_window.h"

#include <QAction>
#include <QApplication>
#include <QCheckBox>
#include <QCloseEvent>
#include <QComboBox>
#include <QDir>
#include <QDockWidget>
#include <QFileDialog>
#include <QFileInfo>
#include <QFormLayout>
#include <QGroupBox>
#include <QHBoxLayout>
#include <QKeyEvent>
#include <QLabel>
#include <QLineEdit>
#include <QMenu>
#include <QMenuBar>
#include <QMessageBox>
#include <QOpenGLContext>
#include <QPointer>
#include <QPushButton>
#include <QScrollArea>
#include <QSettings>
#include <QShortcut>
#include <QSplitter>
#include <QStatusBar>
#include <QTabWidget>
#include <QToolButton>
#include <QVBoxLayout>

#include "ui/experiment_panel.h"
#include "ui/gait_editor.h"
#include "ui/plot_panel.h"
#include "ui/policy_walker.h"
#include "ui/replay_panel.h"
#include "ui/robot_view.h"
#include "ui/servo_table.h"

namespace bipedlab::ui {

namespace {
constexpr auto kStaleAfter = std::chrono::milliseconds(300);  // 30 missed frames
constexpr auto kViewPeriod = std::chrono::milliseconds(33);   // the 3D view at ≤ 30 Hz
constexpr Qt::Key kLearnKey = Qt::Key_F10;
const QKeySequence kRecordKey(Qt::CTRL | Qt::Key_R);

struct ModeDef {
  wire::ModeKind mode;
  const char* text;
  Qt::Key key;
  const char* tip;
};
const ModeDef kModes[] = {
    {wire::MODE_RELAX, "Relax", Qt::Key_F5, "torque off on every servo"},
    {wire::MODE_HOME, "Home", Qt::Key_F6, "move to the home posture (all joints 0)"},
    {wire::MODE_STAND, "Stand", Qt::Key_F7, "move to the gait's standing posture p0"},
    {wire::MODE_GAIT, "Walk", Qt::Key_F8, "the initial gait (p0, then p1..p4)"},
    {wire::MODE_EXTERNAL, "Walk (learned policy)", Qt::Key_F9,
     "walk with the loaded policy file (Robot → Load policy…): this app sends the joint targets "
     "every control step (external mode); Esc stops"},
    {wire::MODE_STOP, "STOP", Qt::Key_Escape, "hold where the robot is — Esc, from anywhere"},
};

const char* mode_text(int m) {
  switch (m) {
    case wire::MODE_STOP:
      return "stop";
    case wire::MODE_RELAX:
      return "relax";
    case wire::MODE_HOME:
      return "home";
    case wire::MODE_STAND:
      return "stand";
    case wire::MODE_POSTURE:
      return "posture";
    case wire::MODE_GAIT:
      return "walk (gait)";
    case wire::MODE_EXTERNAL:
      return "external (learned policy)";
    case wire::MODE_CALIBRATE:
      return "calibrate IMU";
  }
  return "?";
}
}  // namespace

MainWindow::MainWindow(const WindowOptions& opts, QWidget* parent)
    : QMainWindow(parent), opts_(opts) {
  setWindowTitle("BipedLab");
  session_ = new Session(this);
  const RobotDescription& robot = session_->robot();

  // centre: the 3D view beside the plots
  split_ = new QSplitter(Qt::Horizontal);
  QOpenGLContext probe;  // the 3D view needs a GL context (not on the offscreen platform)
  if (opts.view3d && probe.create()) {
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
  replay_ = new ReplayPanel(robot);
  auto* live = new QWidget();
  auto* lv = new QVBoxLayout(live);
  lv->setContentsMargins(0, 0, 0, 0);
  lv->setSpacing(0);
  lv->addWidget(replay_->scrub_bar());
  lv->addWidget(split_, 1);
  tabs_->addTab(live, "Live");
  experiment_ = new ExperimentPanel(robot);
  // scrolled: the panel's plots never make the window taller than the screen
  auto* escroll = new QScrollArea();
  escroll->setWidget(experiment_);
  escroll->setWidgetResizable(true);
  escroll->setFrameShape(QFrame::NoFrame);
  tabs_->addTab(escroll, "Experiment");
  setCentralWidget(tabs_);
  walker_ = std::make_unique<PolicyWalker>(robot);
  walker_->set_recording(session_->recording());  // its targets go into a running recording
  connect(walker_.get(), &PolicyWalker::progress, this,
          [this](const QString& l) { statusBar()->showMessage(l, 12000); });
  connect(walker_.get(), &PolicyWalker::finished, this, [this](const QString& summary, bool) {
    statusBar()->showMessage(summary, 20000);
    update_policy_label();
  });
  connect(experiment_, &ExperimentPanel::finished, this, [this](bool ok, const QString& msg) {
    statusBar()->showMessage(QString("experiment: %1").arg(msg), 20000);
    if (recorder_)
      recorder_->note(QString("experiment panel: the run ended%1: %2")
                          .arg(ok ? "" : " without a result")
                          .arg(msg)
                          .toStdString());
  });
  // a recording marks the experiment panel's run and its episodes (its own simulated robot:
  // the markers' robot time is the session robot's, the episode's own time is sim_s)
  connect(experiment_, &ExperimentPanel::started, this, [this](const QString& cfg, int seed) {
    if (recorder_)
      recorder_->note(QString("experiment panel: run of %1 (seed %2) started on the panel's own "
                              "simulated robot")
                          .arg(cfg)
                          .arg(seed)
                          .toStdString());
  });
  connect(experiment_, &ExperimentPanel::episode_finished, this, [this](const EpisodeRecord& e) {
    if (!recorder_) return;
    rec::EpisodeMarker m;
    m.episode = e.episode;
    m.reward = e.reward_sum;
    m.steps = e.steps;
    m.fall = e.fell;
    m.speed_cm_s = e.speed_cm_s;
    m.extra = {{"reward_mean", e.reward_mean},
               {"sim_s", e.sim_s},
               {"source", "experiment panel"},
               {"config", experiment_->config_path().toStdString()}};
    recorder_->episode(m);
  });

  // left: connection and modes; bottom: the servo table
  auto* left = new QDockWidget("Robot", this);
  left->setObjectName("dock_robot");
  // the panel scrolls rather than making the window tall (small screens)
  auto* scroll = new QScrollArea();
  scroll->setWidget(make_robot_panel());
  scroll->setWidgetResizable(true);
  scroll->setFrameShape(QFrame::NoFrame);
  scroll->setHorizontalScrollBarPolicy(Qt::ScrollBarAlwaysOff);
  scroll->setMaximumWidth(350);
  scroll->setMinimumWidth(scroll->widget()->sizeHint().width() + 16);
  left->setWidget(scroll);
  left->setFeatures(QDockWidget::DockWidgetMovable | QDockWidget::DockWidgetFloatable);
  addDockWidget(Qt::LeftDockWidgetArea, left);
  robot_dock_ = left;
  // the gait editor: a tab beside the robot panel
  auto* gdock = new QDockWidget("Gait editor", this);
  gdock->setObjectName("dock_gait");
  editor_ = new GaitEditor(robot);
  auto* gscroll = new QScrollArea();
  gscroll->setWidget(editor_);
  gscroll->setWidgetResizable(true);
  gscroll->setFrameShape(QFrame::NoFrame);
  gscroll->setHorizontalScrollBarPolicy(Qt::ScrollBarAlwaysOff);
  gdock->setWidget(gscroll);
  gdock->setFeatures(QDockWidget::DockWidgetMovable | QDockWidget::DockWidgetFloatable |
                     QDockWidget::DockWidgetClosable);
  addDockWidget(Qt::LeftDockWidgetArea, gdock);
  tabifyDockWidget(left, gdock);
  // the replay's info panel: a tab beside them, in front while a log is open
  replay_dock_ = new QDockWidget("Replay", this);
  replay_dock_->setObjectName("dock_replay");
  auto* rscroll = new QScrollArea();
  rscroll->setWidget(replay_);
  rscroll->setWidgetResizable(true);
  rscroll->setFrameShape(QFrame::NoFrame);
  rscroll->setHorizontalScrollBarPolicy(Qt::ScrollBarAlwaysOff);
  replay_dock_->setWidget(rscroll);
  replay_dock_->setFeatures(QDockWidget::DockWidgetMovable | QDockWidget::DockWidgetFloatable);
  addDockWidget(Qt::LeftDockWidgetArea, replay_dock_);
  tabifyDockWidget(left, replay_dock_);
  left->raise();
  connect(replay_, &ReplayPanel::position_changed, this, &MainWindow::show_replay);
  connect(replay_, &ReplayPanel::close_requested, this, &MainWindow::close_replay);
  connect(replay_, &ReplayPanel::reestimate_done, this, [this](bool ok, const QString& text) {
    statusBar()->showMessage(QString("re-run estimator: %1").arg(text), 15000);
    if (!ok) return;
    for (const QString& k : plots_->reestimate_series()) {
      // the re-estimated series of the estimates the page shows
      const QString recorded = QString(k).replace("_re/", "/");
      plots_->set_series_on(k, plots_->series_on(recorded));
    }
    show_replay(replay_->index(), true);  // redraw the window with the overlay
  });
  connect(editor_, &GaitEditor::capture_requested, this, [this] {
    if (!have_frame_ || latest_.servos_size() != kNumJoints) {
      statusBar()->showMessage("capture: no frame from the robot yet", 4000);
      return;
    }
    JointVector q;
    for (int i = 0; i < kNumJoints; ++i) q[i] = latest_.servos(i).angle_rad();
    editor_->capture(q);
  });
  connect(editor_, &GaitEditor::send_posture, this, [this](const JointVector& q) {
    // the posture first, then the mode: the loop applies them in this order
    if (!session_->send_posture(q) || !session_->send_mode(wire::MODE_POSTURE))
      statusBar()->showMessage("posture: not the controller (take over to command)", 4000);
    else
      statusBar()->showMessage("sent: the edited posture (posture mode)", 3000);
  });
  connect(editor_, &GaitEditor::upload_gait, this, [this](const std::string& json) {
    try {
      Gait::parse(json, "the gait editor", session_->robot());  // the robot would refuse it
    } catch (const std::exception& e) {
      statusBar()->showMessage(QString("gait: %1").arg(e.what()), 6000);
      return;
    }
    if (!session_->send_gait(json))
      statusBar()->showMessage("gait: not the controller (take over to command)", 4000);
    else
      statusBar()->showMessage("sent: the edited gait (used at the next Walk)", 3000);
  });
  connect(editor_, &GaitEditor::edited, this, [this] {
    if (view_ && editor_->preview()) {
      view_->scene().pose(editor_->posture(editor_->current()));
      view_->update();
    }
  });

  auto* bottom = new QDockWidget("Servos", this);
  bottom->setObjectName("dock_servos");
  table_ = new ServoTable(robot);
  bottom->setWidget(table_);
  bottom->setFeatures(QDockWidget::DockWidgetMovable | QDockWidget::DockWidgetFloatable);
  addDockWidget(Qt::BottomDockWidgetArea, bottom);
  connect(table_, &ServoTable::torque_toggled, this, [this](int j, bool on) {
    wire::ServoWrite w;
    w.set_joint(static_cast<std::uint32_t>(j));
    w.set_set_torque_enable(true);
    w.set_torque_enable(on);
    if (!session_->send_servo_write(w))
      statusBar()->showMessage("torque: not the controller (take over to command)", 4000);
  });
  table_->setContextMenuPolicy(Qt::CustomContextMenu);
  connect(table_, &QWidget::customContextMenuRequested, this, [this](const QPoint& p) {
    const int row = table_->rowAt(p.y());
    if (row < 0) return;
    QMenu m;
    m.addSection(QString("inject a fault (sim): %1").arg(table_->item(row, 1)->text()));
    m.addAction("error bits: angle limit", this, [this, row] { sim_fault(row, 1, 0x02); });
    m.addAction("error bits: input voltage", this, [this, row] { sim_fault(row, 1, 0x01); });
    m.addAction("overheat", this, [this, row] { sim_fault(row, 2, 0); });
    m.addAction("silence (no answer)", this, [this, row] { sim_fault(row, 3, 0); });
    m.addAction("clear the fault", this, [this, row] { sim_fault(row, 0, 0); });
    for (QAction* a : m.actions()) a->setEnabled(session_->controller());
    m.exec(table_->viewport()->mapToGlobal(p));
  });

  sb_link_ = new QLabel();
  sb_fps_ = new QLabel();
  rec_lbl_ = new QLabel();
  rec_lbl_->setStyleSheet(
      "QLabel { background: #d32f2f; color: white; font-weight: bold; padding: 1px 4px; }");
  rec_lbl_->setVisible(false);
  statusBar()->addPermanentWidget(rec_lbl_);
  statusBar()->addPermanentWidget(sb_fps_);
  statusBar()->addPermanentWidget(sb_link_);
  make_menus();

  // STOP: Esc from any panel (an application-wide shortcut), and an application event filter
  // for the widgets that keep Esc for themselves (an open menu, a line edit's completer)
  auto* esc = new QShortcut(QKeySequence(Qt::Key_Escape), this);
  esc->setContext(Qt::ApplicationShortcut);
  connect(esc, &QShortcut::activated, this, &MainWindow::stop);
  qApp->installEventFilter(this);

  connect(session_, &Session::changed, this, &MainWindow::update_link);
  connect(&timer_, &QTimer::timeout, this, &MainWindow::tick);
  timer_.setTimerType(Qt::PreciseTimer);
  timer_.start(20);

  resize(1500, 950);
  resizeDocks({bottom}, {260}, Qt::Vertical);
  if (opts_.persist) load_settings();
  if (opts_.have_address) address_->setText(QString::fromStdString(opts_.address));
  if (opts_.have_key_file) key_->setText(QString::fromStdString(opts_.key_file));
  if (replay_dock_->isHidden()) replay_dock_->show();  // a saved layout may have hidden it
  update_policy_label();
  update_recording();
  update_link();
  if (!opts_.replay.empty()) {
    QString why;
    if (!open_replay(QString::fromStdString(opts_.replay), &why, true))
      statusBar()->showMessage(QString("replay: %1").arg(why), 20000);
  } else if (opts_.autoconnect) {
    connect_robot();
  }
}

MainWindow::~MainWindow() {
  qApp->removeEventFilter(this);
  timer_.stop();
  stop_recording();  // the log is closed cleanly before anything it records goes away
  walker_.reset();   // its worker ends before the session's client closes
}

QWidget* MainWindow::make_robot_panel() {
  auto* w = new QWidget();
  auto* v = new QVBoxLayout(w);

  // connection
  auto* cg = new QGroupBox("Connection");
  auto* cf = new QFormLayout();
  address_ = new QLineEdit();
  address_->setPlaceholderText("embedded simulated robot");
  address_->setToolTip("HOST:PORT of a bipedlab-resident; empty: start the simulated robot here");
  cf->addRow("robot", address_);
  auto* kr = new QHBoxLayout();
  key_ = new QLineEdit();
  key_->setPlaceholderText("~/.config/bipedlab/key");
  key_->setToolTip("the shared key file (64 hex digits, mode 0600)");
  auto* browse = new QToolButton();
  browse->setText("…");
  connect(browse, &QToolButton::clicked, this, [this] {
    const QString f = QFileDialog::getOpenFileName(this, "Key file", key_->text());
    if (!f.isEmpty()) key_->setText(f);
  });
  kr->addWidget(key_);
  kr->addWidget(browse);
  cf->addRow("key file", kr);
  role_ = new QComboBox();
  role_->addItems({"controller", "observer"});
  role_->setToolTip("the controller commands the robot (one at a time); observers watch");
  force_ = new QCheckBox("take over");
  force_->setToolTip("take the controller lease from a live controller");
  auto* rr = new QHBoxLayout();
  rr->addWidget(role_);
  rr->addWidget(force_);
  cf->addRow("role", rr);
  auto* br = new QHBoxLayout();
  connect_btn_ = new QPushButton("Connect");
  take_btn_ = new QPushButton("Take over");
  take_btn_->setToolTip("reconnect as the controller, taking the lease");
  br->addWidget(connect_btn_);
  br->addWidget(take_btn_);
  cf->addRow(br);
  connect(connect_btn_, &QPushButton::clicked, this, [this] {
    if (replaying_ || session_->link() == Link::kOff || session_->link() == Link::kFailed) {
      connect_robot();
    } else {
      stop_recording();  // stopping the session closes its log
      session_->close();
    }
  });
  connect(take_btn_, &QPushButton::clicked, this, [this] {
    role_->setCurrentIndex(0);
    force_->setChecked(true);
    connect_robot();
  });
  link_lbl_ = new QLabel();
  link_lbl_->setAlignment(Qt::AlignCenter);
  link_lbl_->setAutoFillBackground(true);
  cf->addRow("link", link_lbl_);
  // the message under the form: a wrapped label sizes itself badly inside a form row
  auto* cv = new QVBoxLayout();
  msg_lbl_ = new QLabel();
  msg_lbl_->setWordWrap(true);
  msg_lbl_->setSizePolicy(QSizePolicy::Preferred, QSizePolicy::Minimum);
  cv->addWidget(msg_lbl_);
  auto* sf = new QFormLayout();
  rate_lbl_ = new QLabel("–");
  lat_lbl_ = new QLabel("–");
  drop_lbl_ = new QLabel("–");
  time_lbl_ = new QLabel("–");
  robot_lbl_ = new QLabel("–");
  robot_lbl_->setWordWrap(true);
  sf->addRow("rate", rate_lbl_);
  sf->addRow("latency", lat_lbl_);
  sf->addRow("dropped", drop_lbl_);
  sf->addRow("robot time", time_lbl_);
  sf->addRow("robot", robot_lbl_);
  bus_lbl_ = new QLabel("–");
  bus_lbl_->setWordWrap(true);
  bus_lbl_->setToolTip(
      "the servo bus since the resident started: reads that timed out, checksum errors, status "
      "packets with an error byte, the longest bus cycle (real robot; the sim has no bus)");
  sf->addRow("bus", bus_lbl_);
  fault_lbl_ = new QLabel();
  fault_lbl_->setWordWrap(true);
  fault_lbl_->setStyleSheet(
      "QLabel { background: #c62828; color: white; font-weight: bold; padding: 3px; }");
  fault_lbl_->setVisible(false);
  sf->addRow(fault_lbl_);
  cv->addLayout(sf);
  auto* outer = new QVBoxLayout();
  outer->addLayout(cf);
  outer->addLayout(cv);
  cg->setLayout(outer);
  v->addWidget(cg);

  // modes
  auto* mg = new QGroupBox("Mode");
  auto* mv = new QVBoxLayout(mg);
  for (const ModeDef& d : kModes) {
    auto* b = new QPushButton(
        QString("%1   [%2]").arg(d.text, QKeySequence(d.key).toString(QKeySequence::NativeText)));
    b->setToolTip(d.tip);
    b->setFocusPolicy(Qt::TabFocus);
    if (d.mode == wire::MODE_STOP) {
      b->setMinimumHeight(44);
      b->setStyleSheet(
          "QPushButton { background: #c62828; color: white; font-weight: bold; font-size: 15px; }");
      connect(b, &QPushButton::clicked, this, &MainWindow::stop);
    } else {
      const wire::ModeKind m = d.mode;
      connect(b, &QPushButton::clicked, this, [this, m] { send_mode(m); });
    }
    mode_btn_[d.mode] = b;
    mv->addWidget(b);
    if (d.mode == wire::MODE_EXTERNAL) {
      policy_lbl_ = new QLabel();
      policy_lbl_->setWordWrap(true);
      policy_lbl_->setStyleSheet("color: #555;");
      mv->addWidget(policy_lbl_);
      learn_btn_ = new QPushButton(
          QString("Learn   [%1]").arg(QKeySequence(kLearnKey).toString(QKeySequence::NativeText)));
      learn_btn_->setToolTip(
          "the experiment panel's run: record, fit, check, learn, evaluate — on the panel's own "
          "simulated robot");
      learn_btn_->setFocusPolicy(Qt::TabFocus);
      connect(learn_btn_, &QPushButton::clicked, this, &MainWindow::learn);
      mv->addWidget(learn_btn_);
    }
  }
  {
    // the IMU calibration (a minute standing and tilting in place, then stand): deliberately
    // without a shortcut; STOP (Esc) aborts it
    auto* b = new QPushButton("Calibrate IMU");
    b->setToolTip(
        "gyro bias standing still (30 s), then the accelerometer bias over five static postures; "
        "the robot must be free to tilt and untouched. The resident applies and saves the result");
    b->setFocusPolicy(Qt::TabFocus);
    connect(b, &QPushButton::clicked, this, [this] { send_mode(wire::MODE_CALIBRATE); });
    mode_btn_[wire::MODE_CALIBRATE] = b;
    mv->addWidget(b);
  }
  mode_lbl_ = new QLabel("–");
  status_lbl_ = new QLabel("–");
  status_lbl_->setWordWrap(true);
  auto* mf = new QFormLayout();
  mf->addRow("mode", mode_lbl_);
  mf->addRow("supervisor", status_lbl_);
  mv->addLayout(mf);
  v->addWidget(mg);

  // recording the session
  auto* rg = new QGroupBox("Session log");
  auto* rv = new QVBoxLayout(rg);
  rec_btn_ = new QPushButton();
  rec_btn_->setToolTip(
      "record the live session into a session log (.blog): every frame received, every command "
      "sent, mode changes, the experiment panel's episodes (docs/session-log.md)");
  rec_btn_->setFocusPolicy(Qt::TabFocus);
  connect(rec_btn_, &QPushButton::clicked, this, &MainWindow::toggle_recording);
  rv->addWidget(rec_btn_);
  auto* open_btn = new QPushButton("Open session log…");
  open_btn->setToolTip("replay a session log: the plots and the 3D view follow a scrub bar");
  open_btn->setFocusPolicy(Qt::TabFocus);
  connect(open_btn, &QPushButton::clicked, this, [this] { open_log_act_->trigger(); });
  rv->addWidget(open_btn);
  v->addWidget(rg);

  // the view's options
  auto* vg = new QGroupBox("3D view");
  auto* vv = new QVBoxLayout(vg);
  ghost_ = new QCheckBox("ground-truth ghost (sim)");
  ghost_->setToolTip("the simulator's true torso orientation, drawn translucent");
  ghost_->setChecked(false);
  connect(ghost_, &QCheckBox::toggled, this, [this](bool on) {
    if (view_) view_->set_ghost(on);
  });
  vv->addWidget(ghost_);
  v->addWidget(vg);
  v->addStretch(1);
  return w;
}

void MainWindow::make_menus() {
  QMenu* file = menuBar()->addMenu("&File");
  open_log_act_ = file->addAction("&Open session log…", this, [this] {
    QSettings s;
    const QString dir =
        opts_.persist ? s.value("replay/dir", QDir::homePath()).toString() : QDir::homePath();
    const QString f = QFileDialog::getOpenFileName(this, "Open a session log", dir,
                                                   "Session logs (*.blog);;All files (*)");
    if (f.isEmpty()) return;
    if (opts_.persist) s.setValue("replay/dir", QFileInfo(f).absolutePath());
    open_replay(f, nullptr, true);
  });
  open_log_act_->setShortcut(QKeySequence::Open);
  close_log_act_ =
      file->addAction("&Close session log (back to live)", this, &MainWindow::close_replay);
  file->addSeparator();
  rec_act_ = file->addAction("&Record session", this, &MainWindow::toggle_recording);
  rec_act_->setCheckable(true);
  rec_act_->setShortcut(kRecordKey);
  rec_act_->setShortcutContext(Qt::ApplicationShortcut);
  file->addSeparator();
  file->addAction("&Quit", this, &QWidget::close, QKeySequence(QKeySequence::Quit));
  QMenu* robot = menuBar()->addMenu("&Robot");
  for (const ModeDef& d : kModes) {
    if (d.mode == wire::MODE_STOP) {
      // no shortcut of its own: the application-wide Esc fires it (two would be ambiguous)
      robot->addAction("STOP\tEsc", this, &MainWindow::stop);
      continue;
    }
    const wire::ModeKind m = d.mode;
    QAction* a = robot->addAction(d.text, this, [this, m] { send_mode(m); });
    a->setShortcut(QKeySequence(d.key));
    a->setShortcutContext(Qt::ApplicationShortcut);
  }
  QAction* learn = robot->addAction("Learn (experiment panel)", this, &MainWindow::learn);
  learn->setShortcut(QKeySequence(kLearnKey));
  learn->setShortcutContext(Qt::ApplicationShortcut);
  robot->addAction("Load policy…", this, [this] {
    const QString f =
        QFileDialog::getOpenFileName(this, "Policy file", walker_->path(), "Policy (*.json)");
    if (f.isEmpty()) return;
    QString why;
    if (!load_policy(f, &why)) QMessageBox::critical(this, "Invalid policy file", why);
  });
  robot->addSeparator();
  QMenu* sim = robot->addMenu("&Simulation");
  sim_actions_.push_back(sim->addAction("reset the robot (seed 1)", this, &MainWindow::sim_reset));
  sim_actions_.push_back(
      sim->addAction("push the torso forward (3 N, 0.2 s)", this, [this] { sim_push(3.0, 0.0); }));
  sim_actions_.push_back(
      sim->addAction("push the torso sideways (3 N, 0.2 s)", this, [this] { sim_push(0.0, 3.0); }));
  QMenu* view = menuBar()->addMenu("&View");
  for (QDockWidget* d : findChildren<QDockWidget*>()) view->addAction(d->toggleViewAction());
  view->addAction("reset the 3D camera", this, [this] {
    if (view_) view_->reset_camera();
  });
}

void MainWindow::connect_robot() {
  if (replaying_) return close_replay();  // it connects
  Endpoint ep;
  ep.address = address_->text().trimmed().toStdString();
  ep.key_file = key_->text().trimmed().toStdString();
  ep.controller = role_->currentIndex() == 0;
  ep.force = force_->isChecked();
  ep.ground_truth = true;
  // what is shown stays, marked stale, until the new link brings frames
  session_->open(ep);
  update_link();
}

void MainWindow::send_mode(wire::ModeKind m) {
  if (m == wire::MODE_STOP) return stop();
  if (m == wire::MODE_EXTERNAL) return walk_learned();
  if (walker_->running() && session_->controller()) {
    // the walk ends before its next step and sends this mode as its last act
    walker_->stop(m);
    statusBar()->showMessage(QString("ending the learned walk, then %1").arg(mode_text(m)), 3000);
    return;
  }
  if (!session_->send_mode(m))
    statusBar()->showMessage(
        QString("%1: not the controller (take over to command)").arg(mode_text(m)), 4000);
  else
    statusBar()->showMessage(QString("sent: %1").arg(mode_text(m)), 2000);
}

void MainWindow::stop() {
  // one Esc may reach the filter once per widget it propagates through: act once
  walker_->stop(wire::MODE_STOP);  // the learned walk sends no more targets
  const auto now = std::chrono::steady_clock::now();
  if (now - last_stop_ < std::chrono::milliseconds(200)) return;
  last_stop_ = now;
  const bool direct = session_->controller();
  session_->emergency_stop();
  statusBar()->showMessage(
      direct ? "STOP sent" : "STOP: taking the controller lease to stop the robot", 4000);
  if (!direct) {
    role_->setCurrentIndex(0);
    force_->setChecked(true);
  }
}

bool MainWindow::load_policy(const QString& path, QString* why) {
  if (!walker_->load(path, why)) {
    statusBar()->showMessage(QString("policy: %1").arg(why ? *why : QString()), 8000);
    return false;
  }
  update_policy_label();
  update_link();
  statusBar()->showMessage(QString("policy loaded: %1").arg(path), 4000);
  return true;
}

void MainWindow::update_policy_label() {
  if (!walker_->has_policy()) {
    policy_lbl_->setText("no policy loaded (Robot → Load policy…)");
    return;
  }
  const LearnedPolicy& lp = walker_->policy();
  policy_lbl_->setText(QString("policy: %1 (%2 state%3)%4")
                           .arg(QFileInfo(walker_->path()).fileName())
                           .arg(state_set_name(lp.policy.state))
                           .arg(lp.actor ? ", + learned actor" : "")
                           .arg(walker_->running() ? " — walking" : ""));
  policy_lbl_->setToolTip(walker_->path());
}

void MainWindow::walk_learned() {
  if (!session_->controller()) {
    statusBar()->showMessage("walk (learned policy): not the controller (take over to command)",
                             4000);
    return;
  }
  QString why;
  if (!walker_->start(session_->shared_client(), &why)) {
    statusBar()->showMessage(QString("walk (learned policy): %1").arg(why), 6000);
    return;
  }
  statusBar()->showMessage(
      QString("walking with %1 (stand 1 s, then external mode)").arg(walker_->path()), 4000);
  update_policy_label();
}

void MainWindow::learn() {
  tabs_->setCurrentIndex(1);  // the experiment panel
  if (!experiment_->running()) experiment_->start_interactive();
}

bool MainWindow::eventFilter(QObject* obj, QEvent* e) {
  // Esc that a widget kept for itself (it accepted the shortcut override) still stops
  if (e->type() == QEvent::KeyPress && static_cast<QKeyEvent*>(e)->key() == Qt::Key_Escape &&
      obj->isWidgetType()) {
    auto* ke = static_cast<QKeyEvent*>(e);
    // a widget of this window, or of a dialog or menu it opened
    bool ours = false;
    for (QObject* o = obj; o && !ours; o = o->parent()) ours = o == this;
    if (ours && !ke->isAutoRepeat() && ke->modifiers() == Qt::NoModifier) stop();
  }
  return QMainWindow::eventFilter(obj, e);
}

void MainWindow::sim_fault(int joint, int kind, unsigned bits) {
  wire::SimControl c;
  c.mutable_fault()->set_joint(static_cast<std::uint32_t>(joint));
  c.mutable_fault()->set_kind(static_cast<wire::SimFault::Kind>(kind));
  c.mutable_fault()->set_bits(bits);
  if (!session_->send_sim_control(c)) statusBar()->showMessage("fault: not the controller", 4000);
}

void MainWindow::sim_push(double fx, double fy) {
  wire::SimControl c;
  auto* f = c.mutable_force();
  f->set_body("torso");
  f->mutable_force()->set_x(fx);
  f->mutable_force()->set_y(fy);
  f->set_duration_s(0.2);
  if (!session_->send_sim_control(c)) statusBar()->showMessage("push: not the controller", 4000);
}

void MainWindow::sim_reset() {
  wire::SimControl c;
  c.mutable_reset()->set_seed(1);
  if (!session_->send_sim_control(c)) statusBar()->showMessage("reset: not the controller", 4000);
}

void MainWindow::tick() {
  const auto t_start = std::chrono::steady_clock::now();
  ++ticks_;
  const double dt = last_tick_ == std::chrono::steady_clock::time_point{}
                        ? 0.0
                        : std::chrono::duration<double>(t_start - last_tick_).count();
  last_tick_ = t_start;
  session_->poll();
  frames_.clear();
  session_->feed()->drain(frames_, stats_);
  if (recorder_ && !recorder_->ok()) recording_failed(QString::fromStdString(recorder_->error()));
  if (ticks_ % 10 == 0) update_recording();
  if (replaying_) {
    // the log drives the window; a live link (only an emergency stop opens one) is not shown
    replay_->poll();
    replay_->advance(std::min(dt, 0.2));
    plots_->refresh();
    if (ticks_ % 10 == 0) update_status();
    tick_ms_ +=
        std::chrono::duration<double, std::milli>(std::chrono::steady_clock::now() - t_start)
            .count();
    return;
  }
  const auto now = std::chrono::steady_clock::now();
  if (!frames_.empty()) {
    latest_ = frames_.back();
    have_frame_ = true;
    plots_->append(frames_);
    table_->show_frame(latest_);
    if (view_ && !editor_->preview() && now - last_view_ >= kViewPeriod) {
      last_view_ = now;
      view_->show_frame(latest_);
    }
  }
  // stale: frames stopped (or never came on this link) while something is shown
  const bool stale = have_frame_ && (!stats_.any || now - stats_.last > kStaleAfter);
  if (stale != stale_) {
    stale_ = stale;
    table_->set_stale(stale);
    plots_->set_stale(stale);
    if (view_) view_->set_stale(stale);
    update_status();
  }
  plots_->refresh();
  if (ticks_ % 10 == 0) update_status();  // the text figures at 5 Hz
  tick_ms_ +=
      std::chrono::duration<double, std::milli>(std::chrono::steady_clock::now() - t_start).count();
}

void MainWindow::update_status() {
  const bool live = session_->link() == Link::kLive && !replaying_;
  if (stats_.any) {
    rate_lbl_->setText(QString("%1 Hz").arg(stats_.rate_hz, 0, 'f', 0));
    lat_lbl_->setText(QString("%1 ms").arg(stats_.latency_ms, 0, 'f', 2));
    drop_lbl_->setText(QString("%1 (gaps %2, server %3)")
                           .arg(stats_.gaps + stats_.server_dropped + stats_.overflowed)
                           .arg(stats_.gaps)
                           .arg(stats_.server_dropped));
  }
  if (have_frame_) {
    time_lbl_->setText(
        QString("%1 s (cycle %2)").arg(latest_.time(), 0, 'f', 2).arg(latest_.cycle()));
    mode_lbl_->setText(mode_text(latest_.mode()));
    update_bus();
    status_lbl_->setText(QString::fromStdString(latest_.status()));
    // the calibration's end (the result, or why it failed) stays in the status bar a while;
    // what the robot reported when the window connected is not news
    const bool cal_end =
        latest_.has_calibration() && (latest_.calibration().state() == wire::CAL_DONE ||
                                      latest_.calibration().state() == wire::CAL_FAILED);
    const std::string cal_text = cal_end ? latest_.calibration().text() : std::string();
    if (!cal_seen_) {
      cal_seen_ = true;
      shown_cal_text_ = cal_text;
    } else if (cal_text != shown_cal_text_) {
      shown_cal_text_ = cal_text;
      if (!cal_text.empty()) statusBar()->showMessage(QString::fromStdString(cal_text), 20000);
    }
    if (shown_mode_ != latest_.mode()) {
      // the robot's current mode is the highlighted button
      shown_mode_ = latest_.mode();
      for (auto& [m, b] : mode_btn_) {
        if (m == wire::MODE_STOP) continue;
        b->setStyleSheet(
            m == shown_mode_ ? "QPushButton { background: #a5d6a7; font-weight: bold; }" : "");
      }
    }
  }
  QString quality = "–";
  QColor col(200, 200, 200);
  if (stale_) {
    quality = "STALE";
    col = QColor(230, 90, 80);
  } else if (live && stats_.any) {
    const bool good = stats_.rate_hz >= 90 && stats_.latency_ms < 20;
    quality = good ? "good" : "degraded";
    col = good ? QColor(140, 210, 140) : QColor(250, 200, 90);
  }
  sb_link_->setText(replaying_
                        ? QString(" replay: %1 ").arg(QFileInfo(replay_->path()).fileName())
                        : QString(" link: %1 · %2 ").arg(link_name(session_->link()), quality));
  QPalette pal = sb_link_->palette();
  pal.setColor(QPalette::Window, col);
  sb_link_->setAutoFillBackground(true);
  sb_link_->setPalette(pal);
  if (view_) sb_fps_->setText(QString(" 3D: %1 fps ").arg(view_->fps(), 0, 'f', 0));
}

void MainWindow::update_bus() {
  const wire::Counters& c = latest_.counters();
  QString bus = QString("timeouts %1 · checksum %2 · device errors %3")
                    .arg(c.bus_timeouts())
                    .arg(c.bus_checksum_errors())
                    .arg(c.bus_device_errors());
  if (c.bus_cycle_ms_max() > 0)
    bus += QString(" · longest cycle %1 ms").arg(c.bus_cycle_ms_max(), 0, 'f', 1);
  bus_lbl_->setText(bus);
  const bool bad = c.bus_timeouts() + c.bus_checksum_errors() + c.bus_device_errors() > 0;
  bus_lbl_->setStyleSheet(bad ? "color: #b26a00;" : "");
  const QString fault = QString::fromStdString(c.backend_fault());
  if (fault.isEmpty() != fault_lbl_->text().isEmpty() || fault != fault_lbl_->text()) {
    fault_lbl_->setText(fault.isEmpty() ? QString() : QString("⚠ backend fault: %1").arg(fault));
    fault_lbl_->setVisible(!fault.isEmpty());
  }
}

void MainWindow::update_link() {
  const Link l = session_->link();
  QString text = link_name(l);
  QColor col;
  switch (l) {
    case Link::kLive:
      col = stale_ ? QColor(230, 90, 80) : QColor(140, 210, 140);
      text = session_->controller() ? "live · controller" : "live · observer";
      break;
    case Link::kStarting:
      col = QColor(250, 220, 120);
      break;
    case Link::kRetrying:
      col = QColor(250, 170, 90);
      break;
    case Link::kFailed:
      col = QColor(230, 90, 80);
      break;
    case Link::kOff:
      col = QColor(200, 200, 200);
      break;
  }
  link_lbl_->setText(text);
  QPalette pal = link_lbl_->palette();
  pal.setColor(QPalette::Window, col);
  link_lbl_->setPalette(pal);
  msg_lbl_->setText(session_->message());
  connect_btn_->setText(l == Link::kOff || l == Link::kFailed ? "Connect" : "Disconnect");
  const bool ctl = session_->controller();
  for (auto& [m, b] : mode_btn_)
    if (m != wire::MODE_STOP) b->setEnabled(ctl);
  mode_btn_[wire::MODE_EXTERNAL]->setEnabled(ctl && walker_->has_policy());
  const bool sim = ctl && session_->server_info().backend() == "sim";
  for (QAction* a : sim_actions_) a->setEnabled(sim);
  take_btn_->setEnabled(l == Link::kLive && !ctl);
  if (l == Link::kLive) {
    const auto info = session_->server_info();
    robot_lbl_->setText(QString("%1 — %2").arg(QString::fromStdString(info.backend()),
                                               QString::fromStdString(info.robot_name())));
    // an emergency stop may have switched the role: the panel says what the session does
    role_->setCurrentIndex(session_->endpoint().controller ? 0 : 1);
  }
  if (replaying_) {
    if (l != Link::kLive) {
      link_lbl_->setText("replay");
      pal.setColor(QPalette::Window, QColor(144, 202, 249));
      link_lbl_->setPalette(pal);
    }
    msg_lbl_->setText(
        QString("replaying %1 — the live connection is not used (Connect leaves "
                "the replay)%2")
            .arg(replay_->path())
            .arg(l == Link::kLive ? QString("; %1").arg(session_->message()) : QString()));
    connect_btn_->setText("Connect");
  }
  if (close_log_act_) close_log_act_->setEnabled(replaying_);
  update_status();
}

void MainWindow::load_settings() {
  QSettings s;
  address_->setText(s.value("connection/address").toString());
  key_->setText(s.value("connection/key_file").toString());
  role_->setCurrentIndex(s.value("connection/role", 0).toInt() == 1 ? 1 : 0);
  plots_->set_window(s.value("plots/window", 20).toInt());
  if (s.contains("plots/series")) plots_->set_selected(s.value("plots/series").toStringList());
  ghost_->setChecked(s.value("view/ghost", false).toBool());
  if (s.contains("policy/file")) {
    QString why;
    if (!walker_->load(s.value("policy/file").toString(), &why))
      statusBar()->showMessage(QString("the saved policy did not load: %1").arg(why), 8000);
    update_policy_label();
  }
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
  s.setValue("connection/address", address_->text().trimmed());
  s.setValue("connection/key_file", key_->text().trimmed());
  s.setValue("connection/role", role_->currentIndex());
  s.setValue("plots/window", plots_->window());
  s.setValue("plots/series", plots_->selected());
  s.setValue("view/ghost", ghost_->isChecked());
  if (walker_->has_policy()) s.setValue("policy/file", walker_->path());
  s.setValue("experiment/config", experiment_->config_path());
  s.setValue("experiment/out", experiment_->out_dir());
  s.setValue("window/geometry", saveGeometry());
  s.setValue("window/state", saveState());
  s.setValue("window/split", split_->saveState());
}

void MainWindow::closeEvent(QCloseEvent* e) {
  stop_recording();  // closing the app closes the log cleanly
  if (opts_.persist) save_settings();
  QMainWindow::closeEvent(e);
}

void MainWindow::error_dialog(const QString& title, const QString& text) {
  last_dialog_ = text;
  // not modal: the window (and STOP) keeps working, a test is not held up
  auto* box = new QMessageBox(QMessageBox::Warning, title, text, QMessageBox::Ok, this);
  box->setAttribute(Qt::WA_DeleteOnClose);
  box->open();
}

// --- recording ---

bool MainWindow::start_recording(const QString& path, QString* why) {
  auto refuse = [&](const QString& w) {
    if (why) *why = w;
    return false;
  };
  if (replaying_)
    return refuse("a session log is open for replay: close it (back to live) to record");
  if (recorder_) return refuse(QString("already recording to %1").arg(rec_path_));
  if (path.isEmpty()) return refuse("no file to record to");
  rec::SessionInfo info = rec::SessionInfo::for_robot(session_->robot(), "bipedlab (desktop app)");
  const wire::ServerInfo si = session_->server_info();
  info.source = session_->where().toStdString();
  if (!si.backend().empty()) info.source += " — " + si.backend() + " " + si.robot_name();
  info.meta = {{"role", session_->controller() ? "controller" : "observer"},
               {"link", link_name(session_->link())}};
  if (walker_->has_policy()) info.meta["policy"] = walker_->path().toStdString();
  std::shared_ptr<rec::SessionRecorder> r;
  try {
    r = std::make_shared<rec::SessionRecorder>(path.toStdString(), info);
  } catch (const std::exception& e) {
    return refuse(QString::fromStdString(e.what()));
  }
  // the log's own thread reports the first failure (full disk, ...): said at once, on the GUI
  // thread; the recording is stopped there (what was written stays readable)
  QPointer<MainWindow> self(this);
  r->writer().on_error([self](const std::string& e) {
    const QString msg = QString::fromStdString(e);
    QMetaObject::invokeMethod(
        self.data(),
        [self, msg] {
          if (self) self->recording_failed(msg);
        },
        Qt::QueuedConnection);
  });
  rec_error_.clear();
  recorder_ = r;
  rec_path_ = path;
  rec_t0_ = std::chrono::steady_clock::now();
  r->note("recording started in the desktop app");
  session_->set_recorder(r);
  update_recording();
  statusBar()->showMessage(QString("recording the session to %1").arg(path), 5000);
  return true;
}

bool MainWindow::stop_recording() {
  if (!recorder_) return true;
  session_->set_recorder(nullptr);  // the client's thread and the walk record no more
  std::shared_ptr<rec::SessionRecorder> r = std::move(recorder_);
  recorder_.reset();
  if (r->ok()) r->note("recording stopped in the desktop app");
  const bool ok = r->close();
  const rec::WriterStats st = r->stats();
  if (ok)
    statusBar()->showMessage(QString("recorded %1 frames, %2 records (%3) to %4")
                                 .arg(r->frames())
                                 .arg(st.records)
                                 .arg(QString::fromStdString(byte_size_text(st.bytes_written)))
                                 .arg(rec_path_),
                             10000);
  update_recording();
  return ok;
}

void MainWindow::recording_failed(const QString& why) {
  if (!recorder_) return;  // stopped already (the handler and the tick both report it)
  const rec::WriterStats st = recorder_->stats();
  rec_error_ = why;
  stop_recording();
  const std::uint64_t kept = st.records > st.lost ? st.records - st.lost : 0;
  error_dialog("Recording stopped",
               QString("Recording stopped: %1\n\nThe log keeps what was written before: %2 "
                       "(about %3 records; it reads back to its last whole record).")
                   .arg(why)
                   .arg(rec_path_)
                   .arg(kept));
  statusBar()->showMessage(QString("recording stopped: %1").arg(why), 30000);
}

void MainWindow::toggle_recording() {
  if (recorder_) {
    stop_recording();
    return;
  }
  update_recording();  // the menu item's check follows the recording, not the click
  if (replaying_) {
    statusBar()->showMessage("recording: close the replayed log first (back to live)", 5000);
    return;
  }
  QSettings s;
  QString dir = QDir::home().filePath("bipedlab-sessions");
  if (opts_.persist) dir = s.value("recording/dir", dir).toString();
  QDir().mkpath(dir);
  QString f = QFileDialog::getSaveFileName(
      this, "Record the session to",
      QDir(dir).filePath(QString::fromStdString(default_recording_name())),
      "Session logs (*.blog)");
  if (f.isEmpty()) return;
  if (!f.endsWith(".blog")) f += ".blog";
  if (opts_.persist) s.setValue("recording/dir", QFileInfo(f).absolutePath());
  QString why;
  if (!start_recording(f, &why)) error_dialog("Cannot record the session", why);
}

void MainWindow::update_recording() {
  const bool on = recorder_ != nullptr;
  if (on) {
    const rec::WriterStats st = recorder_->stats();
    const double secs =
        std::chrono::duration<double>(std::chrono::steady_clock::now() - rec_t0_).count();
    rec_lbl_->setText(QString(" ● %1 ").arg(
        QString::fromStdString(recording_indicator(secs, st.records, st.bytes_written))));
    rec_lbl_->setToolTip(rec_path_);
  }
  rec_lbl_->setVisible(on);
  rec_btn_->setText(QString("%1   [%2]")
                        .arg(on ? "■ Stop recording" : "● Record…")
                        .arg(kRecordKey.toString(QKeySequence::NativeText)));
  rec_btn_->setStyleSheet(on ? "QPushButton { background: #d32f2f; color: white; }" : "");
  rec_btn_->setEnabled(!replaying_);
  rec_act_->setEnabled(!replaying_);
  if (rec_act_->isChecked() != on) rec_act_->setChecked(on);
}

// --- replay ---

bool MainWindow::open_replay(const QString& path, QString* why, bool dialog) {
  QString err;
  // the panel keeps a previous log when this one does not open
  const bool was = replaying_;
  replaying_ = true;  // the first position is shown as a replay
  const auto t0 = std::chrono::steady_clock::now();
  const bool opened = replay_->open(path, &err);
  replay_open_ms_ =
      std::chrono::duration<double, std::milli>(std::chrono::steady_clock::now() - t0).count();
  if (!opened) {
    replaying_ = was;
    if (why) *why = err;
    if (dialog) error_dialog("Cannot open the session log", err);
    statusBar()->showMessage(QString("cannot open the session log: %1").arg(err), 15000);
    return false;
  }
  // a new log: no re-estimated series until its own re-run
  for (const QString& k : plots_->reestimate_series()) plots_->set_series_on(k, false);
  if (!was) {
    stop_recording();
    walker_->stop(wire::MODE_STOP);
    session_->close();  // the live connection is not used while replaying
  }
  stale_ = false;
  table_->set_stale(false);
  plots_->set_stale(false);
  if (view_) view_->set_stale(false);
  replay_->scrub_bar()->show();
  replay_dock_->raise();
  // a tabified dock raised before the window is shown stays behind: once more when it is
  QTimer::singleShot(0, replay_dock_, [this] {
    if (replaying_) replay_dock_->raise();
  });
  {
    const ReplayLog* log = replay_->log();
    const QString robot = QString::fromStdString(log->header().robot_name());
    robot_lbl_->setText(log->has_server_info()
                            ? QString("%1 — %2 (the log's)")
                                  .arg(QString::fromStdString(log->server_info().backend()), robot)
                            : QString("%1 (the log's)").arg(robot));
  }
  tabs_->setTabText(0, "Replay");
  tabs_->setCurrentIndex(0);
  setWindowTitle(QString("BipedLab — replay of %1").arg(QFileInfo(path).fileName()));
  const QString stop = replay_->stop_message();
  if (!stop.isEmpty()) {
    statusBar()->showMessage(stop, 30000);
    if (dialog) error_dialog("The session log is cut short", stop);
  } else {
    statusBar()->showMessage(QString("replaying %1: %2 frames, indexed in %3 ms")
                                 .arg(path)
                                 .arg(replay_->log()->frames())
                                 .arg(replay_open_ms_, 0, 'f', 0),
                             8000);
  }
  update_recording();
  update_link();
  return true;
}

void MainWindow::close_replay() {
  if (!replaying_) return;
  replay_->close();
  replaying_ = false;
  shown_any_ = false;
  have_frame_ = false;
  plots_->clear();
  for (const QString& k : plots_->reestimate_series()) plots_->set_series_on(k, false);
  replay_->scrub_bar()->hide();
  robot_dock_->raise();
  tabs_->setTabText(0, "Live");
  setWindowTitle("BipedLab");
  update_recording();
  connect_robot();
}

void MainWindow::show_replay(std::size_t index, bool jump) {
  ReplayLog* log = replay_->log();
  if (!log || index >= log->frames()) return;
  if (!jump && shown_any_ && index == shown_index_) return;
  const auto t0 = std::chrono::steady_clock::now();
  // the next frames in order are appended; anything else redraws the plots' window up to here
  std::size_t first = shown_index_ + 1;
  if (jump || !shown_any_ || index < first) {
    plots_->clear();
    first = log->from(log->index(index).t - plots_->window());
  }
  const Reestimate* re = replay_->reestimated();
  std::vector<wire::StateFrame> frames;
  std::vector<Estimate> est;
  frames.reserve(index + 1 - first);
  std::string why;
  for (std::size_t i = first; i <= index; ++i) {
    wire::StateFrame f;
    if (!log->frame(i, f, &why)) {
      statusBar()->showMessage(QString::fromStdString(why), 10000);
      break;
    }
    frames.push_back(std::move(f));
    if (re) est.push_back(re->estimates[i]);
  }
  if (frames.empty()) return;
  plots_->append(frames, re ? &est : nullptr);
  latest_ = frames.back();
  have_frame_ = true;
  shown_index_ = first + frames.size() - 1;
  shown_any_ = true;
  table_->show_frame(latest_);
  if (view_ && !editor_->preview()) view_->show_frame(latest_);
  replay_->show_frame(latest_);
  update_status();
  replay_show_ms_ =
      std::chrono::duration<double, std::milli>(std::chrono::steady_clock::now() - t0).count();
}

}  // namespace bipedlab::ui
