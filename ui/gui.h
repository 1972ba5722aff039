// gui: the desktop application's entry — the QApplication, the main window, and the
// screenshot mode (`bipedlab --screenshot FILE.png [--after S]`: the window on the embedded
// simulated robot, walking, written to a PNG).
#pragma once

#include <string>

namespace bipedlab::ui {

struct GuiOptions {
  std::string screenshot;  // write a PNG of the window and exit ("" = interactive)
  double after_s = 3.0;    // how long the robot walks before the screenshot
  std::string address;     // --connect HOST:PORT
  bool have_address = false;
  std::string key_file;  // --key FILE
  bool have_key_file = false;
  bool stats = false;  // with --screenshot: print the UI's figures (JSON) on stdout
  std::string series;  // comma-separated plot series to show ("" = the defaults)
  // with --screenshot: run this experiment config in the experiment panel (its initial gait
  // measured first), then write the window with the panel shown; results in `out` (default: a
  // new directory in /tmp)
  std::string experiment, out;
  // open this session log in replay mode (no live connection); with --screenshot the window
  // shows the log `after_s` seconds in
  std::string replay;
};

// run the desktop app; returns the exit status (2: bad input, 1: runtime failure)
int run_gui(int argc, char** argv, const GuiOptions& o);

}  // namespace bipedlab::ui
