// operator_prompt: the operator's prompt in the desktop app. When the experiment panel's robot
// has no simulator resets (a real robot, a resident --as-hardware), its jobs ask the operator
// before each episode and after each fall (jobs/operated_link.h). The prompt is a bar in the
// panel — the text, the robot's state, Continue (F10) and Stop — and GuiOperator is the
// Operator that a job's worker thread asks through it (docs/operator.md).
#pragma once

#include <QFrame>
#include <atomic>
#include <memory>

#include "jobs/operator.h"

class QLabel;
class QPushButton;

namespace bipedlab::ui {

class OperatorPromptBar : public QFrame {
  Q_OBJECT

 public:
  explicit OperatorPromptBar(QWidget* parent = nullptr);
  // show a prompt (hidden until then; a new prompt replaces the shown one)
  void show_prompt(const QString& text, const QString& state);
  bool prompting() const { return prompting_; }
  QString text() const;
  // Continue (true) or Stop (false): hides the bar and emits answered; nothing without a prompt
  void answer(bool go);
  // the job ended while its prompt was shown
  void withdraw();

 signals:
  void answered(bool go);

 private:
  QLabel *text_ = nullptr, *state_ = nullptr;
  QPushButton *continue_ = nullptr, *stop_ = nullptr;
  bool prompting_ = false;
};

// the Operator of a job on a worker thread: each prompt is posted to the bar on the GUI thread,
// and ask() waits for its answer — or for the job's stop (then false, "stopped by the
// operator"). Made and used on the worker thread; the bar must outlive it
class GuiOperator : public Operator {
 public:
  GuiOperator(OperatorPromptBar* bar, const std::atomic<bool>& stop);
  ~GuiOperator() override;
  bool ask(const OperatorPrompt& p, std::string* why) override;

 private:
  struct Answer;
  OperatorPromptBar* bar_;
  const std::atomic<bool>& stop_;
  std::shared_ptr<Answer> answer_;
  QMetaObject::Connection connection_;
};

}  // namespace bipedlab::ui
