#include "ui/replay_panel.h"

#include <QComboBox>
#include <QFileInfo>
#include <QFormLayout>
#include <QGroupBox>
#include <QHBoxLayout>
#include <QLabel>
#include <QListWidget>
#include <QPushButton>
#include <QSlider>
#include <QStyle>
#include <QToolButton>
#include <QVBoxLayout>
#include <algorithm>
#include <cmath>

#include "rec/session_recorder.h"
#include "ui/recording.h"

namespace bipedlab::ui {

namespace {
const double kSpeeds[] = {0.25, 0.5, 1.0, 2.0, 4.0};
constexpr int kTimeScale = 1000;  // slider units per second of timeline
constexpr int kMetaChars = 400;   // the meta shown in the panel (all of it in the tooltip)

QString html(const std::string& s) { return QString::fromStdString(s).toHtmlEscaped(); }
}  // namespace

ReplayPanel::ReplayPanel(const RobotDescription& robot, QWidget* parent)
    : QWidget(parent), robot_(robot) {
  // the scrub bar, placed by the window
  bar_ = new QWidget();
  auto* h = new QHBoxLayout(bar_);
  h->setContentsMargins(4, 2, 4, 2);
  auto* tag = new QLabel(" REPLAY ");
  tag->setStyleSheet("QLabel { background: #1565c0; color: white; font-weight: bold; }");
  h->addWidget(tag);
  back_ = new QToolButton();
  back_->setText("◀|");
  back_->setToolTip("one frame back");
  play_ = new QToolButton();
  play_->setCheckable(true);
  play_->setText("▶");
  play_->setToolTip("play / pause");
  fwd_ = new QToolButton();
  fwd_->setText("|▶");
  fwd_->setToolTip("one frame forward");
  speed_box_ = new QComboBox();
  for (double s : kSpeeds) speed_box_->addItem(QString("%1×").arg(s), s);
  speed_box_->setCurrentIndex(2);
  speed_box_->setToolTip("playback speed (robot time per wall time)");
  slider_ = new QSlider(Qt::Horizontal);
  slider_->setToolTip("the log's timeline: drag to a time");
  time_lbl_ = new QLabel("–");
  time_lbl_->setMinimumWidth(190);
  h->addWidget(back_);
  h->addWidget(play_);
  h->addWidget(fwd_);
  h->addWidget(speed_box_);
  h->addWidget(slider_, 1);
  h->addWidget(time_lbl_);
  bar_->setVisible(false);
  connect(back_, &QToolButton::clicked, this, [this] { step(-1); });
  connect(fwd_, &QToolButton::clicked, this, [this] { step(1); });
  connect(play_, &QToolButton::toggled, this, [this](bool on) { set_playing(on); });
  connect(speed_box_, QOverload<int>::of(&QComboBox::currentIndexChanged), this,
          [this](int i) { speed_ = speed_box_->itemData(i).toDouble(); });
  connect(slider_, &QSlider::valueChanged, this, [this](int v) {
    if (!updating_) go(static_cast<double>(v) / kTimeScale, true);
  });

  // the info panel
  auto* v = new QVBoxLayout(this);
  auto* hg = new QGroupBox("Session log");
  auto* hv = new QVBoxLayout(hg);
  header_lbl_ = new QLabel("no log open (File → Open session log…)");
  header_lbl_->setWordWrap(true);
  header_lbl_->setTextInteractionFlags(Qt::TextSelectableByMouse);
  hv->addWidget(header_lbl_);
  stop_lbl_ = new QLabel();
  stop_lbl_->setWordWrap(true);
  stop_lbl_->setStyleSheet("QLabel { background: #ffe0b2; color: #6d3a00; padding: 3px; }");
  stop_lbl_->setVisible(false);
  hv->addWidget(stop_lbl_);
  v->addWidget(hg);
  auto* ag = new QGroupBox("At the position");
  auto* av = new QVBoxLayout(ag);
  at_lbl_ = new QLabel("–");
  at_lbl_->setWordWrap(true);
  av->addWidget(at_lbl_);
  v->addWidget(ag);
  auto* mg = new QGroupBox("Episode markers (click: jump there)");
  auto* mv = new QVBoxLayout(mg);
  markers_ = new QListWidget();
  markers_->setMinimumHeight(70);
  markers_->setWordWrap(true);
  markers_->setHorizontalScrollBarPolicy(Qt::ScrollBarAlwaysOff);
  mv->addWidget(markers_);
  v->addWidget(mg, 1);
  auto* eg = new QGroupBox("Mode changes, commands, notes");
  auto* ev = new QVBoxLayout(eg);
  events_ = new QListWidget();
  events_->setMinimumHeight(70);
  events_->setWordWrap(true);
  events_->setHorizontalScrollBarPolicy(Qt::ScrollBarAlwaysOff);
  ev->addWidget(events_);
  v->addWidget(eg, 1);
  auto* rg = new QGroupBox("Estimator");
  auto* rv = new QVBoxLayout(rg);
  re_btn_ = new QPushButton("Re-run estimator");
  re_btn_->setToolTip(
      "run the estimator (resources/robot/estimator.json) over the log's raw data and draw its "
      "estimates over the recorded ones (Gravity and Velocity pages, dotted)");
  rv->addWidget(re_btn_);
  re_lbl_ = new QLabel();
  re_lbl_->setWordWrap(true);
  rv->addWidget(re_lbl_);
  v->addWidget(rg);
  live_btn_ = new QPushButton("Close the log (back to live)");
  v->addWidget(live_btn_);
  connect(re_btn_, &QPushButton::clicked, this, [this] {
    QString why;
    if (!start_reestimate(&why)) re_lbl_->setText(why);
  });
  connect(live_btn_, &QPushButton::clicked, this, [this] { emit close_requested(); });
  auto jump = [this](QListWidgetItem* it) {
    if (it) seek(it->data(Qt::UserRole).toDouble());
  };
  connect(markers_, &QListWidget::itemClicked, this, jump);
  connect(events_, &QListWidget::itemClicked, this, jump);
  fill();
}

ReplayPanel::~ReplayPanel() {
  if (pending_.valid()) pending_.wait();
}

QString ReplayPanel::path() const { return log_ ? QString::fromStdString(log_->path()) : ""; }

QString ReplayPanel::stop_message() const {
  return log_ ? QString::fromStdString(log_->stop_text()) : QString();
}

bool ReplayPanel::open(const QString& path, QString* why) {
  std::unique_ptr<ReplayLog> log;
  try {
    log = std::make_unique<ReplayLog>(path.toStdString());
  } catch (const std::exception& e) {
    if (why) *why = QString::fromStdString(e.what());
    return false;
  }
  if (log->frames() == 0) {
    if (why)
      *why = QString("%1 holds no state frames to replay (%2 records%3)")
                 .arg(path)
                 .arg(log->records())
                 .arg(log->complete() ? QString()
                                      : QString("; ") + QString::fromStdString(log->stop_text()));
    return false;
  }
  close();
  log_ = std::move(log);
  pos_ = 0.0;
  index_ = 0;
  fill();
  update_bar();
  emit position_changed(0, true);
  return true;
}

void ReplayPanel::close() {
  if (pending_.valid()) pending_.wait();
  pending_ = {};
  re_.reset();
  log_.reset();
  set_playing(false);
  fill();
}

void ReplayPanel::fill() {
  markers_->clear();
  events_->clear();
  re_lbl_->clear();
  re_btn_->setEnabled(log_ != nullptr);
  live_btn_->setEnabled(log_ != nullptr);
  bar_->setEnabled(log_ != nullptr);
  if (!log_) {
    header_lbl_->setText("no log open (File → Open session log…)");
    stop_lbl_->setVisible(false);
    at_lbl_->setText("–");
    return;
  }
  const nlohmann::json& info = log_->header().info;
  auto str = [&](const char* k) {
    const auto it = info.find(k);
    return it != info.end() && it->is_string() ? it->get<std::string>() : std::string("–");
  };
  const std::string hash = log_->header().robot_hash();
  QString robot = html(str("robot_name"));
  if (!hash.empty() && hash != robot_.hash())
    robot += " <span style='color:#b26a00'>(not this app's robot description)</span>";
  std::string meta = "{}";
  if (info.contains("meta")) meta = info["meta"].dump();
  const QString meta_short =
      meta.size() > kMetaChars ? html(meta.substr(0, kMetaChars)) + "…" : html(meta);
  const double dur = log_->duration();
  QString backend;
  if (log_->has_server_info())
    backend =
        QString("<br><b>backend</b> %1, server %2")
            .arg(html(log_->server_info().backend()), html(log_->server_info().server_version()));
  header_lbl_->setText(
      QString("<b>%1</b><br><b>robot</b> %2<br><b>source</b> %3<br><b>program</b> %4<br>"
              "<b>started</b> %5%6<br><b>meta</b> <tt>%7</tt><br>%8 frames over %9 s, %10 records, "
              "%11")
          .arg(html(QFileInfo(QString::fromStdString(log_->path())).fileName().toStdString()))
          .arg(robot)
          .arg(html(str("source")))
          .arg(html(str("program")))
          .arg(html(str("start_time")))
          .arg(backend)
          .arg(meta_short)
          .arg(log_->frames())
          .arg(dur, 0, 'f', 2)
          .arg(log_->records())
          .arg(QString::fromStdString(byte_size_text(log_->file_size()))));
  header_lbl_->setToolTip(QString::fromStdString(info.dump(2)));
  const QString stop = stop_message();
  stop_lbl_->setText(stop.isEmpty() ? QString() : QString("⚠ %1").arg(stop));
  stop_lbl_->setVisible(!stop.isEmpty());
  for (const ReplayMarker& m : log_->markers()) {
    auto* it = new QListWidgetItem(
        QString("%1 s  %2").arg(m.t, 7, 'f', 2).arg(QString::fromStdString(m.text)), markers_);
    it->setData(Qt::UserRole, m.t);
    it->setToolTip(QString::fromStdString(m.marker.to_json().dump()));
  }
  if (log_->markers().empty()) {
    auto* it = new QListWidgetItem("(none in this log)", markers_);
    it->setFlags(Qt::NoItemFlags);
  }
  for (const ReplayEvent& e : log_->events()) {
    auto* it = new QListWidgetItem(
        QString("%1 s  %2").arg(e.t, 7, 'f', 2).arg(QString::fromStdString(e.text)), events_);
    it->setData(Qt::UserRole, e.t);
  }
}

void ReplayPanel::update_bar() {
  updating_ = true;
  const double dur = log_ ? log_->duration() : 0.0;
  slider_->setRange(0, static_cast<int>(std::lround(dur * kTimeScale)));
  slider_->setSingleStep(10);
  slider_->setPageStep(1000);
  slider_->setValue(static_cast<int>(std::lround(pos_ * kTimeScale)));
  updating_ = false;
  if (log_) {
    const ReplayFrameIndex& ix = log_->index(index_);
    time_lbl_->setText(QString("%1 / %2 s · frame %3/%4")
                           .arg(pos_, 0, 'f', 2)
                           .arg(dur, 0, 'f', 2)
                           .arg(index_ + 1)
                           .arg(log_->frames()));
    time_lbl_->setToolTip(
        QString("robot time %1 s, cycle %2").arg(ix.time, 0, 'f', 3).arg(ix.cycle));
  } else {
    time_lbl_->setText("–");
  }
}

void ReplayPanel::go(double t, bool jump) {
  if (!log_) return;
  pos_ = std::clamp(t, 0.0, log_->duration());
  const std::size_t i = log_->at(pos_);
  const bool changed = i != index_;
  index_ = i;
  update_bar();
  if (changed || jump) emit position_changed(index_, jump);
}

void ReplayPanel::seek(double t) { go(t, true); }

void ReplayPanel::step(int frames) {
  if (!log_) return;
  set_playing(false);
  const long n = static_cast<long>(log_->frames());
  const long i = std::clamp(static_cast<long>(index_) + frames, 0L, n - 1);
  // one frame on: the plots append it; anything else rebuilds them
  go(log_->index(static_cast<std::size_t>(i)).t, frames != 1);
}

void ReplayPanel::set_playing(bool on) {
  on = on && log_ != nullptr;
  if (on && log_ && pos_ >= log_->duration()) go(0.0, true);  // at the end: from the start
  playing_ = on;
  if (play_->isChecked() != on) play_->setChecked(on);
  play_->setText(on ? "❚❚" : "▶");
}

void ReplayPanel::set_speed(double factor) {
  for (int i = 0; i < speed_box_->count(); ++i)
    if (std::fabs(speed_box_->itemData(i).toDouble() - factor) < 1e-9)
      speed_box_->setCurrentIndex(i);
}

void ReplayPanel::advance(double wall_s) {
  if (!playing_ || !log_) return;
  go(pos_ + wall_s * speed_, false);
  if (pos_ >= log_->duration()) set_playing(false);
}

void ReplayPanel::show_frame(const wire::StateFrame& f) {
  at_lbl_->setText(QString("robot time %1 s (cycle %2)<br><b>mode</b> %3<br>%4")
                       .arg(f.time(), 0, 'f', 3)
                       .arg(f.cycle())
                       .arg(html(rec::mode_text(f.mode())))
                       .arg(html(f.status())));
}

QString ReplayPanel::at_text() const { return at_lbl_->text(); }

bool ReplayPanel::start_reestimate(QString* why) {
  if (!log_) {
    if (why) *why = "no log open";
    return false;
  }
  if (pending_.valid()) {
    if (why) *why = "the estimator is already running over the log";
    return false;
  }
  EstimatorConfig cfg;
  try {
    cfg = EstimatorConfig::load(EstimatorConfig::default_path());
  } catch (const std::exception& e) {
    if (why) *why = QString("estimator config: %1").arg(e.what());
    return false;
  }
  const std::string path = log_->path();
  const std::size_t frames = log_->frames();
  const RobotDescription robot = robot_;
  pending_ = std::async(std::launch::async, [path, frames, robot, cfg] {
    return reestimate(path, frames, robot, cfg);
  });
  re_btn_->setEnabled(false);
  re_lbl_->setText("re-running the estimator over the log…");
  return true;
}

QString ReplayPanel::reestimate_text() const { return re_lbl_->text(); }

void ReplayPanel::poll() {
  if (!pending_.valid() || pending_.wait_for(std::chrono::seconds(0)) != std::future_status::ready)
    return;
  re_ = std::make_unique<Reestimate>(pending_.get());
  pending_ = {};
  re_btn_->setEnabled(log_ != nullptr);
  const QString text = QString::fromStdString(re_->ok ? re_->summary : re_->error);
  re_lbl_->setText(re_->ok ? QString("re-estimated (dotted in the plots): %1").arg(text)
                           : QString("the estimator could not run: %1").arg(text));
  emit reestimate_done(re_->ok, text);
}

}  // namespace bipedlab::ui
