// util: helpers of the desktop app's tests — a window on the embedded robot, an independent
// observer of the robot's state, waiting with the GUI's event loop running.
#pragma once

#include <QApplication>
#include <QTest>
#include <chrono>
#include <functional>
#include <memory>

#include "net/auth.h"
#include "net/client.h"
#include "ui/main_window.h"

namespace bipedlab::test {

// the key every test process shares (its own XDG_CONFIG_HOME, set by ctest)
inline std::string test_key() { return net::load_or_create_key(net::default_key_path()); }

// run the event loop until pred() holds or the timeout passes (machines are slow: be generous)
inline bool wait_until(const std::function<bool()>& pred, double timeout_s) {
  const auto t0 = std::chrono::steady_clock::now();
  while (!pred()) {
    if (std::chrono::steady_clock::now() - t0 > std::chrono::duration<double>(timeout_s))
      return false;
    QTest::qWait(20);
  }
  return true;
}

// an observer of the robot, independent of the window's own client: what the robot does
class Observer {
 public:
  explicit Observer(std::uint16_t port) {
    net::ClientOptions o;
    o.port = port;
    o.key = test_key();
    o.name = "test-observer";
    c_ = std::make_unique<net::Client>(o);
    ok_ = c_->connect(10.0);
  }
  bool ok() const { return ok_; }
  std::string error() const { return c_->error(); }
  // wait (GUI running) for a frame satisfying pred; the last frame seen is kept in last()
  bool wait(const std::function<bool(const wire::StateFrame&)>& pred, double timeout_s) {
    return wait_until(
        [&] {
          if (!c_->latest_state(last_)) return false;
          return pred(last_);
        },
        timeout_s);
  }
  const wire::StateFrame& last() const { return last_; }

 private:
  std::unique_ptr<net::Client> c_;
  wire::StateFrame last_;
  bool ok_ = false;
};

// a window for tests: no saved preferences, no 3D view unless asked
inline std::unique_ptr<ui::MainWindow> make_window(bool autoconnect = true, bool view3d = false,
                                                   const std::string& address = "") {
  ui::WindowOptions o;
  o.persist = false;
  o.autoconnect = autoconnect;
  o.view3d = view3d;
  o.address = address;
  o.have_address = true;
  auto w = std::make_unique<ui::MainWindow>(o);
  w->resize(1400, 900);
  w->show();
  return w;
}

// a window live as the controller of its embedded robot
inline std::unique_ptr<ui::MainWindow> controller_window(bool view3d = false) {
  auto w = make_window(true, view3d);
  if (!wait_until([&] { return w->session()->controller() && w->have_frame(); }, 60.0))
    qWarning("the window did not come live: %s", qPrintable(w->session()->message()));
  return w;
}

}  // namespace bipedlab::test
