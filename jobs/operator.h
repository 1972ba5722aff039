// operator: the person beside a robot that has no simulator resets (a real robot, or the
// hardware-like simulator of bipedlab-resident --as-hardware). A job that needs the robot back
// on its feet asks them with a one-line prompt and waits for their answer: continue (the robot
// stands in p0 again) or stop. The terminal's operator answers on stdin; a script's operator is
// a command run at each prompt (docs/operator.md).
#pragma once

#include <iosfwd>
#include <memory>
#include <string>

namespace bipedlab {

// what the operator is asked to do
struct OperatorPrompt {
  enum class Kind {
    kEpisodeStart,  // before an episode: the robot standing in p0 at the start
    kFall,          // the robot fell: stand it up in p0
    kNotUpright,    // after a continue the robot did not stand upright and still
  };
  Kind kind = Kind::kEpisodeStart;
  std::string text;   // one line, e.g. "Robot fell: stand it up in p0, then press Continue"
  std::string state;  // the robot's state, e.g. "tilt 82°, feet: none, mode stop"
};
// "episode_start", "fall", "not_upright"
const char* prompt_kind_name(OperatorPrompt::Kind k);

class Operator {
 public:
  virtual ~Operator() = default;
  // blocks until the operator answers: true to continue; false to stop (the reason in *why)
  virtual bool ask(const OperatorPrompt& p, std::string* why) = 0;
};

// the terminal's operator: the prompt on `out`, the answer a line on `in` (empty or "c":
// continue; "s", "stop" or the end of the input: stop)
std::unique_ptr<Operator> terminal_operator(std::istream& in, std::ostream& out);

// a script's operator: at each prompt `command` runs through /bin/sh with BIPEDLAB_PROMPT
// (the text), BIPEDLAB_PROMPT_KIND (prompt_kind_name) and BIPEDLAB_ROBOT_STATE in its
// environment; exit status 0 continues, anything else stops. Its output goes to stderr
std::unique_ptr<Operator> command_operator(const std::string& command);

}  // namespace bipedlab
