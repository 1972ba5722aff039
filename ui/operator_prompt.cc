#include "ui/operator_prompt.h"

#include <QHBoxLayout>
#include <QLabel>
#include <QPushButton>
#include <QVBoxLayout>
#include <chrono>
#include <condition_variable>
#include <mutex>

#include "jobs/stoppable_link.h"

namespace bipedlab::ui {

OperatorPromptBar::OperatorPromptBar(QWidget* parent) : QFrame(parent) {
  setFrameShape(QFrame::StyledPanel);
  setStyleSheet("OperatorPromptBar { background: #fff4c2; border: 1px solid #d9b300; }");
  auto* h = new QHBoxLayout(this);
  auto* v = new QVBoxLayout();
  text_ = new QLabel();
  text_->setWordWrap(true);
  text_->setStyleSheet("font-weight: bold;");
  state_ = new QLabel();
  state_->setStyleSheet("color: #555;");
  v->addWidget(text_);
  v->addWidget(state_);
  h->addLayout(v, 1);
  continue_ = new QPushButton("Continue   [F10]");
  continue_->setToolTip("the robot stands upright in p0: go on (the job waits until it is still)");
  stop_ = new QPushButton("Stop run");
  stop_->setToolTip("end the job here (an experiment can be resumed from its database)");
  h->addWidget(continue_);
  h->addWidget(stop_);
  connect(continue_, &QPushButton::clicked, this, [this] { answer(true); });
  connect(stop_, &QPushButton::clicked, this, [this] { answer(false); });
  hide();
}

void OperatorPromptBar::show_prompt(const QString& text, const QString& state) {
  text_->setText(text);
  state_->setText("robot: " + state);
  prompting_ = true;
  show();
}

QString OperatorPromptBar::text() const { return prompting_ ? text_->text() : QString(); }

void OperatorPromptBar::answer(bool go) {
  if (!prompting_) return;
  withdraw();
  emit answered(go);
}

void OperatorPromptBar::withdraw() {
  prompting_ = false;
  hide();
}

struct GuiOperator::Answer {
  std::mutex mu;
  std::condition_variable cv;
  int value = -1;  // -1: none yet; 0 stop; 1 continue
};

GuiOperator::GuiOperator(OperatorPromptBar* bar, const std::atomic<bool>& stop)
    : bar_(bar), stop_(stop), answer_(std::make_shared<Answer>()) {
  auto a = answer_;
  connection_ = QObject::connect(bar_, &OperatorPromptBar::answered, bar_, [a](bool go) {
    std::lock_guard<std::mutex> lk(a->mu);
    a->value = go ? 1 : 0;
    a->cv.notify_all();
  });
}

GuiOperator::~GuiOperator() { QObject::disconnect(connection_); }

bool GuiOperator::ask(const OperatorPrompt& p, std::string* why) {
  {
    std::lock_guard<std::mutex> lk(answer_->mu);
    answer_->value = -1;
  }
  const QString text = QString::fromStdString(p.text), state = QString::fromStdString(p.state);
  OperatorPromptBar* bar = bar_;
  QMetaObject::invokeMethod(
      bar, [bar, text, state] { bar->show_prompt(text, state); }, Qt::QueuedConnection);
  std::unique_lock<std::mutex> lk(answer_->mu);
  while (answer_->value < 0 && !stop_.load())
    answer_->cv.wait_for(lk, std::chrono::milliseconds(50));
  if (answer_->value == 1) return true;
  if (answer_->value < 0)  // the job was stopped elsewhere: the prompt goes with it
    QMetaObject::invokeMethod(
        bar, [bar] { bar->withdraw(); }, Qt::QueuedConnection);
  if (why) *why = kStoppedByOperator;
  return false;
}

}  // namespace bipedlab::ui
