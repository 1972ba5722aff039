#include "jobs/operator.h"

#include <sys/wait.h>

#include <cstdlib>
#include <iostream>

namespace bipedlab {

const char* prompt_kind_name(OperatorPrompt::Kind k) {
  switch (k) {
    case OperatorPrompt::Kind::kEpisodeStart:
      return "episode_start";
    case OperatorPrompt::Kind::kFall:
      return "fall";
    case OperatorPrompt::Kind::kNotUpright:
      return "not_upright";
  }
  return "?";
}

namespace {

class TerminalOperator : public Operator {
 public:
  TerminalOperator(std::istream& in, std::ostream& out) : in_(in), out_(out) {}
  bool ask(const OperatorPrompt& p, std::string* why) override {
    out_ << "operator: " << p.text << " [" << p.state << "] (Enter: continue, s: stop) "
         << std::flush;
    std::string line;
    if (!std::getline(in_, line)) {
      if (why) *why = "the operator's input ended";
      return false;
    }
    if (line == "s" || line == "stop") {
      if (why) *why = "stopped by the operator";
      return false;
    }
    return true;
  }

 private:
  std::istream& in_;
  std::ostream& out_;
};

class CommandOperator : public Operator {
 public:
  explicit CommandOperator(std::string command) : command_(std::move(command)) {}
  bool ask(const OperatorPrompt& p, std::string* why) override {
    ::setenv("BIPEDLAB_PROMPT", p.text.c_str(), 1);
    ::setenv("BIPEDLAB_PROMPT_KIND", prompt_kind_name(p.kind), 1);
    ::setenv("BIPEDLAB_ROBOT_STATE", p.state.c_str(), 1);
    // the command's output must not mix with a --json report on stdout
    const int status = std::system(("{ " + command_ + "\n} 1>&2").c_str());
    if (status == 0) return true;
    if (why) {
      *why = "the operator command stopped the job (";
      if (status == -1)
        *why += "it could not be run)";
      else if (WIFEXITED(status))
        *why += "exit status " + std::to_string(WEXITSTATUS(status)) + ")";
      else
        *why += "killed by a signal)";
    }
    return false;
  }

 private:
  std::string command_;
};

}  // namespace

std::unique_ptr<Operator> terminal_operator(std::istream& in, std::ostream& out) {
  return std::make_unique<TerminalOperator>(in, out);
}

std::unique_ptr<Operator> command_operator(const std::string& command) {
  return std::make_unique<CommandOperator>(command);
}

}  // namespace bipedlab
