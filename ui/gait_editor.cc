#include "ui/gait_editor.h"

#include <QCheckBox>
#include <QComboBox>
#include <QDoubleSpinBox>
#include <QFileDialog>
#include <QFormLayout>
#include <QGridLayout>
#include <QHBoxLayout>
#include <QLabel>
#include <QLineEdit>
#include <QMessageBox>
#include <QPushButton>
#include <QSignalBlocker>
#include <QSlider>
#include <QSpinBox>
#include <QVBoxLayout>
#include <cmath>
#include <fstream>
#include <nlohmann/json.hpp>

#include "core/config.h"

namespace bipedlab::ui {

namespace {
constexpr double kDeg = 180.0 / M_PI;
constexpr int kTenths = 10;  // slider steps per degree

// a gait or motion file's "format" (a ConfigError naming the file if it has neither)
std::string file_format(const std::string& path) {
  return ConfigNode::load_file(path).choice("format", {"bipedlab-gait", "bipedlab-motion"});
}
}  // namespace

GaitEditor::GaitEditor(const RobotDescription& robot, QWidget* parent)
    : QWidget(parent), robot_(robot), gait_(Gait::load(Gait::default_path(), robot)) {
  auto* v = new QVBoxLayout(this);
  auto* top = new QHBoxLayout();
  which_ = new QComboBox();
  which_->addItems({"p0 (standing)", "p1", "p2", "p3", "p4"});
  auto* capture = new QPushButton("Capture");
  capture->setToolTip("this posture becomes the robot's measured one");
  auto* mirror = new QPushButton("Mirror");
  mirror->setToolTip("this posture becomes its mirror image (left ↔ right)");
  top->addWidget(which_, 1);
  top->addWidget(capture);
  top->addWidget(mirror);
  v->addLayout(top);

  // one slider and one value per joint, within the joint's limits
  auto* grid = new QGridLayout();
  grid->setVerticalSpacing(1);
  for (int i = 0; i < kNumJoints; ++i) {
    const Joint& j = robot.joint(i);
    auto* name = new QLabel(QString::fromStdString(j.name));
    auto* s = new QSlider(Qt::Horizontal);
    s->setRange(static_cast<int>(std::ceil(j.min_rad * kDeg * kTenths)),
                static_cast<int>(std::floor(j.max_rad * kDeg * kTenths)));
    auto* d = new QDoubleSpinBox();
    d->setRange(j.min_rad * kDeg, j.max_rad * kDeg);
    d->setDecimals(1);
    d->setSingleStep(0.5);
    d->setSuffix("°");
    d->setKeyboardTracking(false);
    d->setObjectName(QString::fromStdString("deg/" + j.name));
    grid->addWidget(name, i, 0);
    grid->addWidget(s, i, 1);
    grid->addWidget(d, i, 2);
    sliders_.push_back(s);
    values_.push_back(d);
    connect(s, &QSlider::valueChanged, this, [this, i](int t) {
      if (!updating_) on_value(i, static_cast<double>(t) / kTenths);
    });
    connect(d, QOverload<double>::of(&QDoubleSpinBox::valueChanged), this, [this, i](double deg) {
      if (!updating_) on_value(i, deg);
    });
  }
  v->addLayout(grid);

  auto* form = new QFormLayout();
  name_ = new QLineEdit();
  form->addRow("name", name_);
  v->addLayout(form);
  v->addWidget(make_gait_timing());
  v->addWidget(make_motion_timing());
  half_ = new QPushButton("p3, p4 ← mirror of p1, p2");
  v->addWidget(half_);
  auto* send = new QHBoxLayout();
  auto* to_robot = new QPushButton("Send posture");
  to_robot->setToolTip("move the robot to this posture (posture mode)");
  upload_ = new QPushButton("Upload gait");
  upload_->setToolTip("the robot walks this gait at the next Walk");
  send->addWidget(to_robot);
  send->addWidget(upload_);
  v->addLayout(send);
  auto* files = new QHBoxLayout();
  auto* load = new QPushButton("Load…");
  auto* save = new QPushButton("Save…");
  files->addWidget(load);
  files->addWidget(save);
  v->addLayout(files);
  preview_ = new QCheckBox("preview in the 3D view");
  preview_->setToolTip("the 3D view shows the edited posture instead of the robot");
  v->addWidget(preview_);
  v->addStretch(1);

  connect(which_, QOverload<int>::of(&QComboBox::currentIndexChanged), this, [this] {
    if (current() < 0) return;  // the list being refilled
    show_posture();
    emit edited();
  });
  connect(capture, &QPushButton::clicked, this, &GaitEditor::capture_requested);
  connect(mirror, &QPushButton::clicked, this, &GaitEditor::mirror_current);
  connect(half_, &QPushButton::clicked, this, &GaitEditor::mirror_second_half);
  connect(to_robot, &QPushButton::clicked, this, [this] { emit send_posture(posture(current())); });
  connect(upload_, &QPushButton::clicked, this, [this] {
    if (!motion_) emit upload_gait(gait_json());
  });
  connect(load, &QPushButton::clicked, this, &GaitEditor::open_dialog);
  connect(save, &QPushButton::clicked, this, &GaitEditor::save_dialog);
  connect(preview_, &QCheckBox::toggled, this, &GaitEditor::edited);
  connect(name_, &QLineEdit::textChanged, this,
          [this](const QString& t) { (motion_ ? motion_->name : gait_.name) = t.toStdString(); });
  set_gait(gait_);
}

QWidget* GaitEditor::make_gait_timing() {
  gait_timing_ = new QWidget();
  auto* form = new QFormLayout(gait_timing_);
  form->setContentsMargins(0, 0, 0, 0);
  intervals_ = new QSpinBox();
  intervals_->setRange(1, 1000);
  intervals_->setToolTip("N_i: interpolation intervals between consecutive postures");
  interval_s_ = new QDoubleSpinBox();
  interval_s_->setRange(0.01, 10.0);
  interval_s_->setDecimals(3);
  interval_s_->setSingleStep(0.005);
  interval_s_->setSuffix(" s");
  form->addRow("intervals N_i", intervals_);
  form->addRow("interval", interval_s_);
  connect(intervals_, QOverload<int>::of(&QSpinBox::valueChanged), this,
          [this](int n) { gait_.intervals = n; });
  connect(interval_s_, QOverload<double>::of(&QDoubleSpinBox::valueChanged), this,
          [this](double s) { gait_.interval_s = s; });
  return gait_timing_;
}

QWidget* GaitEditor::make_motion_timing() {
  motion_timing_ = new QWidget();
  auto* form = new QFormLayout(motion_timing_);
  form->setContentsMargins(0, 0, 0, 0);
  duration_ = new QDoubleSpinBox();
  duration_->setObjectName("duration");
  duration_->setRange(0.01, 60.0);  // Motion::load's range
  duration_->setDecimals(3);
  duration_->setSingleStep(0.05);
  duration_->setSuffix(" s");
  duration_->setKeyboardTracking(false);
  duration_->setToolTip("the time to move to this posture from the one before");
  form->addRow("duration", duration_);
  connect(duration_, QOverload<double>::of(&QDoubleSpinBox::valueChanged), this, [this](double s) {
    if (!updating_) set_duration(current(), s);
  });
  return motion_timing_;
}

int GaitEditor::current() const { return which_->currentIndex(); }
void GaitEditor::set_current(int k) { which_->setCurrentIndex(k); }
bool GaitEditor::preview() const { return preview_->isChecked(); }

void GaitEditor::set_gait(const Gait& g) {
  gait_ = g;
  motion_.reset();
  updating_ = true;
  name_->setText(QString::fromStdString(g.name));
  intervals_->setValue(g.intervals);
  interval_s_->setValue(g.interval_s);
  updating_ = false;
  list_postures();
}

void GaitEditor::set_motion(const Motion& m) {
  motion_ = m;
  updating_ = true;
  name_->setText(QString::fromStdString(m.name));
  updating_ = false;
  list_postures();
}

void GaitEditor::list_postures() {
  {
    const QSignalBlocker block(which_);
    which_->clear();
    if (!motion_) which_->addItems({"p0 (standing)", "p1", "p2", "p3", "p4"});
    for (std::size_t k = 0; motion_ && k < motion_->segments.size(); ++k)
      which_->addItem(QString("%1: %2").arg(k + 1).arg(
          QString::fromStdString(motion_->segments[k].comment).left(40)));
    which_->setCurrentIndex(0);
  }
  gait_timing_->setVisible(!motion_);
  half_->setVisible(!motion_);
  upload_->setVisible(!motion_);
  motion_timing_->setVisible(motion_.has_value());
  show_posture();
  emit edited();
}

int GaitEditor::count() const {
  return motion_ ? static_cast<int>(motion_->segments.size()) : Gait::kPostures + 1;
}

JointVector& GaitEditor::edited_posture(int k) {
  const auto i = static_cast<std::size_t>(k);
  return motion_ ? motion_->segments.at(i).q : gait_.postures.at(i);
}

JointVector GaitEditor::posture(int k) const {
  const auto i = static_cast<std::size_t>(k);
  return motion_ ? motion_->segments.at(i).q : gait_.postures.at(i);
}

void GaitEditor::set_duration(int k, double s) {
  if (!motion_) return;
  motion_->segments.at(static_cast<std::size_t>(k)).duration_s = s;
  if (k == current()) show_posture();
  emit edited();
}

void GaitEditor::show_posture() {
  updating_ = true;
  const JointVector q = posture(current());
  if (motion_)
    duration_->setValue(motion_->segments[static_cast<std::size_t>(current())].duration_s);
  for (int i = 0; i < kNumJoints; ++i) {
    const double deg = q[i] * kDeg;
    sliders_[static_cast<std::size_t>(i)]->setValue(static_cast<int>(std::lround(deg * kTenths)));
    values_[static_cast<std::size_t>(i)]->setValue(deg);
  }
  updating_ = false;
}

void GaitEditor::on_value(int joint, double deg) {
  edited_posture(current())[joint] = robot_.joint(joint).clamp(deg / kDeg);
  show_posture();  // slider and value agree
  emit edited();
}

void GaitEditor::set_posture(int k, const JointVector& q) {
  edited_posture(k) = robot_.clamp(q);
  if (k == current()) show_posture();
  emit edited();
}

void GaitEditor::mirror_current() { set_posture(current(), mirror_joints(posture(current()))); }

void GaitEditor::mirror_second_half() {
  if (motion_) return;  // a gait's symmetry
  set_posture(3, mirror_joints(posture(1)));
  set_posture(4, mirror_joints(posture(2)));
}

void GaitEditor::capture(const JointVector& measured) { set_posture(current(), measured); }

std::string GaitEditor::to_json() const { return motion_ ? motion_->to_json(robot_) : gait_json(); }

std::string GaitEditor::gait_json() const {
  nlohmann::ordered_json j;
  j["format"] = "bipedlab-gait";
  j["version"] = 1;
  j["name"] = gait_.name;
  j["comment"] = "written by the gait editor of bipedlab; angles in degrees, MJCF sense";
  j["intervals"] = gait_.intervals;
  j["interval_s"] = gait_.interval_s;
  nlohmann::ordered_json ps;
  for (int k = 0; k <= Gait::kPostures; ++k) {
    nlohmann::ordered_json p;
    for (int i = 0; i < kNumJoints; ++i)
      p[robot_.joint(i).name] =
          std::round(gait_.postures[static_cast<std::size_t>(k)][i] * kDeg * 100) / 100;
    ps["p" + std::to_string(k)] = p;
  }
  j["postures_deg"] = ps;
  return j.dump(2) + "\n";
}

bool GaitEditor::load_file(const QString& path, QString* why) {
  try {
    const std::string p = path.toStdString();
    if (file_format(p) == "bipedlab-motion")
      set_motion(Motion::load(p, robot_));
    else
      set_gait(Gait::load(p, robot_));
    return true;
  } catch (const std::exception& e) {
    if (why) *why = e.what();
    return false;
  }
}

bool GaitEditor::save_file(const QString& path, QString* why) const {
  const std::string text = to_json();
  try {  // what is written must load again (a posture outside the limits cannot be saved)
    if (motion_)
      Motion::parse(text, path.toStdString(), robot_);
    else
      Gait::parse(text, path.toStdString(), robot_);
  } catch (const std::exception& e) {
    if (why) *why = e.what();
    return false;
  }
  std::ofstream f(path.toStdString());
  f << text;
  if (!f) {
    if (why) *why = path + ": cannot write";
    return false;
  }
  return true;
}

void GaitEditor::open_dialog() {
  const QString path = QFileDialog::getOpenFileName(
      this, "Load a gait or a motion", QString(), "gait and motion files (*.json);;all files (*)");
  if (path.isEmpty()) return;
  QString why;
  if (!load_file(path, &why)) QMessageBox::critical(this, "Invalid gait or motion file", why);
}

void GaitEditor::save_dialog() {
  const QString what = motion_ ? "motion" : "gait";
  const QString path =
      QFileDialog::getSaveFileName(this, "Save the " + what, QString(), what + " files (*.json)");
  if (path.isEmpty()) return;
  QString why;
  if (!save_file(path, &why)) QMessageBox::critical(this, "Cannot save", why);
}

}  // namespace bipedlab::ui
