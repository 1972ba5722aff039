// sim_controls: the simulated robot's controls — Robot → Simulation (reset the robot, push the
// torso) and the servo table's fault menu (right-click a row: error bits, overheat, silence,
// clear) — sent as SimControl messages by the controller of a simulated robot.
#pragma once

#include <QObject>
#include <vector>

class QAction;
class QMenu;
class QPoint;

namespace bipedlab::ui {

class ServoTable;
class Session;
class StatusBarController;

class SimControls : public QObject {
  Q_OBJECT

 public:
  SimControls(Session* session, StatusBarController* status);

  // the Simulation submenu of the Robot menu
  void add_menu(QMenu* robot);
  // the table's right-click menu: inject a fault into a row's servo, or clear it
  void attach(ServoTable* table);
  // enabled for the controller of a simulated robot
  void update_actions();

  // SimFault of `kind` (0 clear, 1 error bits, 2 overheat, 3 silence) on a joint
  void fault(int joint, int kind, unsigned bits);
  // a force on the torso for 0.2 s (N)
  void push(double fx, double fy);
  // reset the simulated robot (seed 1)
  void reset();

 private:
  void fault_menu(ServoTable* table, const QPoint& p);

  Session* session_;
  StatusBarController* status_;
  std::vector<QAction*> actions_;
};

}  // namespace bipedlab::ui
