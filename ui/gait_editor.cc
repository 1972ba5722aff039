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
#include <QSlider>
#include <QSpinBox>
#include <QVBoxLayout>
#include <cmath>
#include <fstream>
#include <nlohmann/json.hpp>

namespace bipedlab::ui {

namespace {
constexpr double kDeg = 180.0 / M_PI;
constexpr int kTenths = 10;  // slider steps per degree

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
  intervals_ = new QSpinBox();
  intervals_->setRange(1, 1000);
  intervals_->setToolTip("N_i: interpolation intervals between consecutive postures");
  interval_s_ = new QDoubleSpinBox();
  interval_s_->setRange(0.01, 10.0);
  interval_s_->setDecimals(3);
  interval_s_->setSingleStep(0.005);
  interval_s_->setSuffix(" s");
  form->addRow("name", name_);
  form->addRow("intervals N_i", intervals_);
  form->addRow("interval", interval_s_);
  v->addLayout(form);
  auto* half = new QPushButton("p3, p4 ← mirror of p1, p2");
  v->addWidget(half);
  auto* send = new QHBoxLayout();
  auto* to_robot = new QPushButton("Send posture");
  to_robot->setToolTip("move the robot to this posture (posture mode)");
  auto* upload = new QPushButton("Upload gait");
  upload->setToolTip("the robot walks this gait at the next Walk");
  send->addWidget(to_robot);
  send->addWidget(upload);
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
    show_posture();
    emit edited();
  });
  connect(capture, &QPushButton::clicked, this, &GaitEditor::capture_requested);
  connect(mirror, &QPushButton::clicked, this, &GaitEditor::mirror_current);
  connect(half, &QPushButton::clicked, this, &GaitEditor::mirror_second_half);
  connect(to_robot, &QPushButton::clicked, this, [this] { emit send_posture(posture(current())); });
  connect(upload, &QPushButton::clicked, this, [this] { emit upload_gait(to_json()); });
  connect(load, &QPushButton::clicked, this, &GaitEditor::open_dialog);
  connect(save, &QPushButton::clicked, this, &GaitEditor::save_dialog);
  connect(preview_, &QCheckBox::toggled, this, &GaitEditor::edited);
  connect(intervals_, QOverload<int>::of(&QSpinBox::valueChanged), this,
          [this](int n) { gait_.intervals = n; });
  connect(interval_s_, QOverload<double>::of(&QDoubleSpinBox::valueChanged), this,
          [this](double s) { gait_.interval_s = s; });
  connect(name_, &QLineEdit::textChanged, this,
          [this](const QString& t) { gait_.name = t.toStdString(); });
  set_gait(gait_);
}

int GaitEditor::current() const { return which_->currentIndex(); }
void GaitEditor::set_current(int k) { which_->setCurrentIndex(k); }
bool GaitEditor::preview() const { return preview_->isChecked(); }

void GaitEditor::set_gait(const Gait& g) {
  gait_ = g;
  updating_ = true;
  name_->setText(QString::fromStdString(g.name));
  intervals_->setValue(g.intervals);
  interval_s_->setValue(g.interval_s);
  updating_ = false;
  show_posture();
  emit edited();
}

void GaitEditor::show_posture() {
  updating_ = true;
  const JointVector& q = gait_.postures[static_cast<std::size_t>(current())];
  for (int i = 0; i < kNumJoints; ++i) {
    const double deg = q[i] * kDeg;
    sliders_[static_cast<std::size_t>(i)]->setValue(static_cast<int>(std::lround(deg * kTenths)));
    values_[static_cast<std::size_t>(i)]->setValue(deg);
  }
  updating_ = false;
}

void GaitEditor::on_value(int joint, double deg) {
  auto& q = gait_.postures[static_cast<std::size_t>(current())];
  q[joint] = robot_.joint(joint).clamp(deg / kDeg);
  show_posture();  // slider and value agree
  emit edited();
}

void GaitEditor::set_posture(int k, const JointVector& q) {
  gait_.postures[static_cast<std::size_t>(k)] = robot_.clamp(q);
  if (k == current()) show_posture();
  emit edited();
}

void GaitEditor::mirror_current() { set_posture(current(), mirror_joints(posture(current()))); }

void GaitEditor::mirror_second_half() {
  set_posture(3, mirror_joints(posture(1)));
  set_posture(4, mirror_joints(posture(2)));
}

void GaitEditor::capture(const JointVector& measured) { set_posture(current(), measured); }

std::string GaitEditor::to_json() const {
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
    set_gait(Gait::load(path.toStdString(), robot_));
    return true;
  } catch (const std::exception& e) {
    if (why) *why = e.what();
    return false;
  }
}

bool GaitEditor::save_file(const QString& path, QString* why) const {
  std::ofstream f(path.toStdString());
  f << to_json();
  if (!f) {
    if (why) *why = path + ": cannot write";
    return false;
  }
  return true;
}

void GaitEditor::open_dialog() {
  const QString path = QFileDialog::getOpenFileName(this, "Load a gait", QString(),
                                                    "gait files (*.json);;all files (*)");
  if (path.isEmpty()) return;
  QString why;
  if (!load_file(path, &why)) QMessageBox::critical(this, "Invalid gait file", why);
}

void GaitEditor::save_dialog() {
  const QString path =
      QFileDialog::getSaveFileName(this, "Save the gait", QString(), "gait files (*.json)");
  if (path.isEmpty()) return;
  QString why;
  if (!save_file(path, &why)) QMessageBox::critical(this, "Cannot save", why);
}

}  // namespace bipedlab::ui
