#include "ui/sim_controls.h"

#include <QAction>
#include <QMenu>

#include "ui/servo_table.h"
#include "ui/session.h"
#include "ui/status_bar_controller.h"

namespace bipedlab::ui {

SimControls::SimControls(Session* session, StatusBarController* status)
    : session_(session), status_(status) {}

void SimControls::add_menu(QMenu* robot) {
  QMenu* sim = robot->addMenu("&Simulation");
  actions_.push_back(sim->addAction("reset the robot (seed 1)", this, &SimControls::reset));
  actions_.push_back(
      sim->addAction("push the torso forward (3 N, 0.2 s)", this, [this] { push(3.0, 0.0); }));
  actions_.push_back(
      sim->addAction("push the torso sideways (3 N, 0.2 s)", this, [this] { push(0.0, 3.0); }));
}

void SimControls::attach(ServoTable* table) {
  table->setContextMenuPolicy(Qt::CustomContextMenu);
  connect(table, &QWidget::customContextMenuRequested, this,
          [this, table](const QPoint& p) { fault_menu(table, p); });
}

void SimControls::fault_menu(ServoTable* table, const QPoint& p) {
  const int row = table->rowAt(p.y());
  if (row < 0) return;
  QMenu m;
  m.addSection(QString("inject a fault (sim): %1").arg(table->item(row, 1)->text()));
  m.addAction("error bits: angle limit", this, [this, row] { fault(row, 1, 0x02); });
  m.addAction("error bits: input voltage", this, [this, row] { fault(row, 1, 0x01); });
  m.addAction("overheat", this, [this, row] { fault(row, 2, 0); });
  m.addAction("silence (no answer)", this, [this, row] { fault(row, 3, 0); });
  m.addAction("clear the fault", this, [this, row] { fault(row, 0, 0); });
  for (QAction* a : m.actions()) a->setEnabled(session_->controller());
  m.exec(table->viewport()->mapToGlobal(p));
}

void SimControls::update_actions() {
  const bool sim = session_->controller() && session_->server_info().backend() == "sim";
  for (QAction* a : actions_) a->setEnabled(sim);
}

void SimControls::fault(int joint, int kind, unsigned bits) {
  wire::SimControl c;
  c.mutable_fault()->set_joint(static_cast<std::uint32_t>(joint));
  c.mutable_fault()->set_kind(static_cast<wire::SimFault::Kind>(kind));
  c.mutable_fault()->set_bits(bits);
  if (!session_->send_sim_control(c)) status_->say("fault: not the controller", 4000);
}

void SimControls::push(double fx, double fy) {
  wire::SimControl c;
  auto* f = c.mutable_force();
  f->set_body("torso");
  f->mutable_force()->set_x(fx);
  f->mutable_force()->set_y(fy);
  f->set_duration_s(0.2);
  if (!session_->send_sim_control(c)) status_->say("push: not the controller", 4000);
}

void SimControls::reset() {
  wire::SimControl c;
  c.mutable_reset()->set_seed(1);
  if (!session_->send_sim_control(c)) status_->say("reset: not the controller", 4000);
}

}  // namespace bipedlab::ui
