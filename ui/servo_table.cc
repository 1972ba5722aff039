#include "ui/servo_table.h"

#include <QHeaderView>
#include <cmath>

#include "core/ax12.h"

namespace bipedlab::ui {

namespace {
constexpr double kDeg = 180.0 / M_PI;
const QColor kWarn(255, 200, 90);    // orange: near a limit
const QColor kAlarm(240, 110, 100);  // red: error bits, at the limit, silent
const QColor kStaleText(150, 150, 150);
}  // namespace

QString error_bits_text(unsigned bits) {
  static const char* names[] = {"input voltage", "angle limit", "overheat",   "range",
                                "checksum",      "overload",    "instruction"};
  QStringList out;
  for (unsigned b = 0; b < 7; ++b)
    if (bits & (1u << b)) out << names[b];
  if (bits & 0x80u) out << "bit 7";
  return out.join(", ");
}

ServoTable::ServoTable(const RobotDescription& robot, QWidget* parent)
    : QTableWidget(kNumJoints, 10, parent), robot_(robot) {
  setHorizontalHeaderLabels({"ID", "joint", "goal °", "position °", "speed °/s", "load %",
                             "temp °C", "volt V", "errors", "torque"});
  verticalHeader()->setVisible(false);
  verticalHeader()->setDefaultSectionSize(fontMetrics().height() + 4);
  setEditTriggers(QAbstractItemView::NoEditTriggers);
  setSelectionBehavior(QAbstractItemView::SelectRows);
  setSelectionMode(QAbstractItemView::SingleSelection);
  setAlternatingRowColors(true);
  pending_.fill(-1);
  updating_ = true;
  for (int r = 0; r < kNumJoints; ++r) {
    const Joint& j = robot.joint(r);
    for (int c = 0; c < columnCount(); ++c) {
      auto* it = new QTableWidgetItem();
      it->setTextAlignment(c == kJoint || c == kErrors ? int(Qt::AlignLeft | Qt::AlignVCenter)
                                                       : int(Qt::AlignRight | Qt::AlignVCenter));
      it->setFlags(Qt::ItemIsEnabled | Qt::ItemIsSelectable);
      setItem(r, c, it);
    }
    item(r, kId)->setText(QString::number(j.id));
    item(r, kId)->setToolTip(QString("thesis index %1, bus %2").arg(r).arg(j.bus));
    item(r, kJoint)->setText(QString::fromStdString(j.name));
    auto* t = item(r, kTorque);
    t->setFlags(Qt::ItemIsEnabled | Qt::ItemIsSelectable | Qt::ItemIsUserCheckable);
    t->setCheckState(Qt::Unchecked);
    t->setToolTip("torque on/off: an operator override sent to the servo (ServoWrite)");
  }
  size_columns();
  updating_ = false;
  connect(this, &QTableWidget::itemChanged, this, &ServoTable::on_item_changed);
}

// the columns sized once, to the widest text each can show: a column that resizes to its
// contents re-lays out the text of every row at every changed cell, which took most of the UI
// thread's time. The user can still drag them; the errors column takes the rest of the width
void ServoTable::size_columns() {
  const QStringList widest = {"",     "",    "-300.0", "-300.0", "-1000",
                              "-100", "100", "12.6",   "",       "off"};
  for (int c = 0; c < columnCount(); ++c)
    if (!widest[c].isEmpty()) item(0, c)->setText(widest[c]);
  resizeColumnsToContents();
  for (int c = 0; c < columnCount(); ++c)
    if (!widest[c].isEmpty()) item(0, c)->setText(QString());
  horizontalHeader()->setSectionResizeMode(QHeaderView::Interactive);
  horizontalHeader()->setSectionResizeMode(kErrors, QHeaderView::Stretch);
}

void ServoTable::on_item_changed(QTableWidgetItem* it) {
  if (updating_ || it->column() != kTorque) return;
  const int r = it->row();
  const bool on = it->checkState() == Qt::Checked;
  pending_[static_cast<std::size_t>(r)] = on ? 1 : 0;
  pending_until_[static_cast<std::size_t>(r)] =
      std::chrono::steady_clock::now() + std::chrono::seconds(1);
  emit torque_toggled(r, on);
}

void ServoTable::set_cell(int row, int col, const QString& text, int level) {
  QTableWidgetItem* it = item(row, col);
  if (it->text() != text) it->setText(text);
  int& lv = level_[static_cast<std::size_t>(row)][static_cast<std::size_t>(col)];
  if (lv != level) {
    lv = level;
    it->setBackground(level == 2 ? QBrush(kAlarm) : level == 1 ? QBrush(kWarn) : QBrush());
  }
}

bool ServoTable::warned(int row, int col) const {
  return level_[static_cast<std::size_t>(row)][static_cast<std::size_t>(col)] > 0;
}

void ServoTable::show_frame(const wire::StateFrame& f) {
  const auto now = std::chrono::steady_clock::now();
  if (now - last_show_ < std::chrono::milliseconds(100) && !stale_) return;  // 10 Hz is enough
  last_show_ = now;
  if (f.servos_size() != kNumJoints) return;
  if (stale_) set_stale(false);
  updating_ = true;
  const int tlim = robot_.temperature_limit();
  const double vnom = robot_.nominal_voltage();
  for (int r = 0; r < kNumJoints; ++r) {
    const wire::ServoFrame& s = f.servos(r);
    const Joint& j = robot_.joint(r);
    const auto goal = static_cast<int>(s.goal_position());
    set_cell(r, kGoal, QString::number(j.angle_from_position(goal) * kDeg, 'f', 1), 0);
    set_cell(r, kPosition, QString::number(s.angle_rad() * kDeg, 'f', 1), 0);
    // whole numbers as integers: no "-0"
    set_cell(r, kSpeed, QString::number(std::lround(s.velocity_rad_s() * kDeg)), 0);
    const double load =
        100.0 * ax12::load_fraction_from_raw(static_cast<std::uint16_t>(s.present_load()));
    set_cell(r, kLoad, QString::number(std::lround(load)), std::abs(load) > 80 ? 1 : 0);
    const int temp = static_cast<int>(s.temperature_c());
    set_cell(r, kTemp, QString::number(temp), temp >= tlim ? 2 : temp >= tlim - 10 ? 1 : 0);
    const double volt = s.voltage_dv() / 10.0;
    set_cell(r, kVoltage, QString::number(volt, 'f', 1),
             volt < 0.8 * vnom || volt > 1.2 * vnom ? 1 : 0);
    QString err = error_bits_text(s.error());
    if (!s.responding()) err = err.isEmpty() ? "no answer" : "no answer, " + err;
    if (s.torque_limit() == 0) err = err.isEmpty() ? "shut down" : err + " (shut down)";
    set_cell(r, kErrors, err, err.isEmpty() ? 0 : 2);
    // the torque box follows the robot unless the operator just clicked it
    auto& pend = pending_[static_cast<std::size_t>(r)];
    if (pend >= 0 &&
        (pend == int(s.torque_enabled()) || now > pending_until_[static_cast<std::size_t>(r)]))
      pend = -1;
    const bool on = pend >= 0 ? pend == 1 : s.torque_enabled();
    QTableWidgetItem* t = item(r, kTorque);
    const Qt::CheckState cs = on ? Qt::Checked : Qt::Unchecked;
    if (t->checkState() != cs) t->setCheckState(cs);
    const QString tt = on ? "on" : "off";
    if (t->text() != tt) t->setText(tt);
  }
  updating_ = false;
}

void ServoTable::set_stale(bool stale) {
  if (stale == stale_) return;
  stale_ = stale;
  updating_ = true;
  // stale values stay readable, greyed and italic, with a tooltip saying why
  for (int r = 0; r < rowCount(); ++r) {
    for (int c = kGoal; c < columnCount(); ++c) {
      QTableWidgetItem* it = item(r, c);
      QFont fnt = it->font();
      fnt.setItalic(stale);
      it->setFont(fnt);
      it->setForeground(stale ? QBrush(kStaleText) : QBrush());
      it->setToolTip(stale ? "stale: no frames from the robot"
                     : c == kTorque
                         ? "torque on/off: an operator override sent to the servo (ServoWrite)"
                         : QString());
    }
  }
  updating_ = false;
}

}  // namespace bipedlab::ui
