// servo_table: the 18 servos, one row each — ID, joint, goal, present position, speed, load,
// temperature, voltage, decoded error bits, torque on/off (a checkbox that sends a ServoWrite).
// Warnings are coloured: temperature near the limit, error bits, a silent servo, stale data.
#pragma once

#include <QTableWidget>
#include <array>
#include <chrono>

#include "core/robot.h"
#include "net/bipedlab.pb.h"

namespace bipedlab::ui {

// the names of the set bits of an AX-12+ error byte, e.g. "overheat, overload"
QString error_bits_text(unsigned bits);

class ServoTable : public QTableWidget {
  Q_OBJECT

 public:
  enum Column { kId, kJoint, kGoal, kPosition, kSpeed, kLoad, kTemp, kVoltage, kErrors, kTorque };

  explicit ServoTable(const RobotDescription& robot, QWidget* parent = nullptr);
  // show a frame (at most every 100 ms the cells change; faster frames are skipped)
  void show_frame(const wire::StateFrame& f);
  // mark the shown values stale (frames stopped) or live again
  void set_stale(bool stale);
  bool stale() const { return stale_; }
  // whether a warning colour is on a cell (tests)
  bool warned(int row, int col) const;

 signals:
  // the operator clicked a torque checkbox
  void torque_toggled(int joint, bool on);

 private:
  void on_item_changed(QTableWidgetItem* it);
  void size_columns();
  void set_cell(int row, int col, const QString& text, int level);

  const RobotDescription& robot_;
  bool updating_ = false;
  bool stale_ = false;
  std::chrono::steady_clock::time_point last_show_{};
  // a torque click waits for the robot to agree (or 1 s) before the box follows the robot
  std::array<int, kNumJoints> pending_{};
  std::array<std::chrono::steady_clock::time_point, kNumJoints> pending_until_{};
  std::array<std::array<int, 10>, kNumJoints> level_{};  // 0 ok, 1 warning, 2 alarm
};

}  // namespace bipedlab::ui
