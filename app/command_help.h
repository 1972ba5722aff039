// command_help: the help of bipedlab's headless commands, one entry per command (its options,
// defaults and an example), from which both `bipedlab --help` (the whole program) and
// `bipedlab --headless COMMAND --help` (that command alone) are printed
#pragma once

#include <string>
#include <vector>

namespace bipedlab {

struct CommandHelp {
  const char* name;     // "walk"
  const char* text;     // its lines of the program's help: synopsis and options
  const char* example;  // one command line a user can run as it is
  bool robot = false;   // runs on a robot: the robot options' note applies
};

// every headless command, in the order of the program's help
const std::vector<CommandHelp>& headless_commands();
// the command named `name`, or null
const CommandHelp* find_command(const std::string& name);
// the whole program's help (`bipedlab --help`)
std::string program_usage();
// one command's help (`bipedlab --headless COMMAND --help`)
std::string command_usage(const CommandHelp& c);

}  // namespace bipedlab
