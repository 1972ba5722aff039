// gait_editor: the gait's postures p0..p4 as joint sliders — mirror left/right, capture the
// robot's measured posture, preview in the 3D view, send to the robot as a posture, the
// interval count and length, save and load gait files (resources/gaits/*.json format), upload
// the gait for Walk. A gait file that does not validate opens an error dialog naming the field.
#pragma once

#include <QWidget>
#include <array>
#include <vector>

#include "core/gait.h"
#include "core/robot.h"

class QCheckBox;
class QComboBox;
class QDoubleSpinBox;
class QLineEdit;
class QSlider;
class QSpinBox;

namespace bipedlab::ui {

class GaitEditor : public QWidget {
  Q_OBJECT

 public:
  explicit GaitEditor(const RobotDescription& robot, QWidget* parent = nullptr);

  const Gait& gait() const { return gait_; }
  void set_gait(const Gait& g);
  int current() const;  // the posture being edited, 0..4
  void set_current(int k);
  JointVector posture(int k) const { return gait_.postures[static_cast<std::size_t>(k)]; }
  void set_posture(int k, const JointVector& q);
  // the edited posture becomes its mirror image
  void mirror_current();
  // p3, p4 become the mirror images of p1, p2 (the initial gait's symmetry)
  void mirror_second_half();
  // the edited posture becomes the robot's measured one
  void capture(const JointVector& measured);
  bool preview() const;

  // the gait as a gait file's text (every joint of every posture listed, degrees)
  std::string to_json() const;
  // load a gait file; false with the validation error (naming the field) in *why
  bool load_file(const QString& path, QString* why);
  bool save_file(const QString& path, QString* why) const;

 signals:
  void edited();                              // a posture or the timing changed
  void send_posture(const JointVector& q);    // the operator asked to move there
  void upload_gait(const std::string& json);  // the operator asked to use this gait
  void capture_requested();                   // the window answers with capture()

 private:
  void show_posture();
  void on_value(int joint, double deg);
  void open_dialog();
  void save_dialog();

  const RobotDescription& robot_;
  Gait gait_;
  QComboBox* which_ = nullptr;
  QLineEdit* name_ = nullptr;
  QSpinBox* intervals_ = nullptr;
  QDoubleSpinBox* interval_s_ = nullptr;
  QCheckBox* preview_ = nullptr;
  std::vector<QSlider*> sliders_;
  std::vector<QDoubleSpinBox*> values_;
  bool updating_ = false;
};

}  // namespace bipedlab::ui
