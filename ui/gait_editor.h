// gait_editor: the gait's postures p0..p4 as joint sliders — mirror left/right, capture the
// robot's measured posture, preview in the 3D view, send to the robot as a posture, the
// interval count and length, save and load gait files (resources/gaits/*.json format), upload
// the gait for Walk. It edits a motion file (resources/motions/*.json, the get-up motions) the
// same way, with a duration per posture instead of the gait's timing; Load decides by the
// file's "format". A file that does not validate opens an error dialog naming the field.
#pragma once

#include <QWidget>
#include <array>
#include <optional>
#include <vector>

#include "core/gait.h"
#include "core/motion.h"
#include "core/robot.h"

class QCheckBox;
class QComboBox;
class QDoubleSpinBox;
class QLineEdit;
class QPushButton;
class QSlider;
class QSpinBox;

namespace bipedlab::ui {

class GaitEditor : public QWidget {
  Q_OBJECT

 public:
  explicit GaitEditor(const RobotDescription& robot, QWidget* parent = nullptr);

  const Gait& gait() const { return gait_; }
  void set_gait(const Gait& g);
  // a motion instead of the gait (set_gait or loading a gait file goes back to the gait)
  void set_motion(const Motion& m);
  const std::optional<Motion>& motion() const { return motion_; }
  int count() const;    // postures: 5 for the gait, the motion's segments
  int current() const;  // the posture being edited, 0..count()-1
  void set_current(int k);
  JointVector posture(int k) const;
  void set_posture(int k, const JointVector& q);
  // the motion's posture k's duration (s); no effect on a gait
  void set_duration(int k, double s);
  // the edited posture becomes its mirror image
  void mirror_current();
  // p3, p4 become the mirror images of p1, p2 (the initial gait's symmetry)
  void mirror_second_half();
  // the edited posture becomes the robot's measured one
  void capture(const JointVector& measured);
  bool preview() const;

  // the gait as a gait file's text (every joint of every posture listed, degrees), or the
  // motion as a motion file's text (Motion::to_json)
  std::string to_json() const;
  // load a gait or motion file; false with the validation error (naming the field) in *why
  bool load_file(const QString& path, QString* why);
  // write to_json(), checked to load again first; false with the reason in *why
  bool save_file(const QString& path, QString* why) const;

 signals:
  void edited();                              // a posture or the timing changed
  void send_posture(const JointVector& q);    // the operator asked to move there
  void upload_gait(const std::string& json);  // the operator asked to use this gait
  void capture_requested();                   // the window answers with capture()

 private:
  QWidget* make_gait_timing();
  QWidget* make_motion_timing();
  JointVector& edited_posture(int k);
  void list_postures();  // the posture choice and the widgets of the gait or the motion
  void show_posture();
  void on_value(int joint, double deg);
  std::string gait_json() const;
  void open_dialog();
  void save_dialog();

  const RobotDescription& robot_;
  Gait gait_;
  std::optional<Motion> motion_;  // set: the motion is edited, not the gait
  QComboBox* which_ = nullptr;
  QLineEdit* name_ = nullptr;
  QWidget* gait_timing_ = nullptr;
  QSpinBox* intervals_ = nullptr;
  QDoubleSpinBox* interval_s_ = nullptr;
  QWidget* motion_timing_ = nullptr;
  QDoubleSpinBox* duration_ = nullptr;
  QPushButton* half_ = nullptr;
  QPushButton* upload_ = nullptr;
  QCheckBox* preview_ = nullptr;
  std::vector<QSlider*> sliders_;
  std::vector<QDoubleSpinBox*> values_;
  bool updating_ = false;
};

}  // namespace bipedlab::ui
