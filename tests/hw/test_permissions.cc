// A serial device the user may not open: the error names the device and says "permission
// denied" — from the config check, from the bus itself, and from the resident on the command
// line (exit status 2, one line). The tests run as root, who may open anything: a child process
// drops to nobody (65534) first, and the device is a pseudo-terminal owned by root, mode 0600.
// As another user the pty is made mode 0000 instead (skipped only if that user can still open
// it, e.g. with CAP_DAC_OVERRIDE).
#include <fcntl.h>
#include <grp.h>
#include <gtest/gtest.h>
#include <poll.h>
#include <signal.h>
#include <sys/stat.h>
#include <sys/wait.h>
#include <unistd.h>

#include <algorithm>
#include <cctype>
#include <chrono>
#include <cstdlib>
#include <functional>
#include <string>

#include "core/config.h"
#include "hw/bus.h"
#include "hw/hw_config.h"
#include "support.h"

using namespace bipedlab;
using namespace bipedlab::hw;

namespace {
constexpr uid_t kNobody = 65534;

std::string lower(std::string s) {
  std::transform(s.begin(), s.end(), s.begin(),
                 [](unsigned char c) { return static_cast<char>(std::tolower(c)); });
  return s;
}

// a pseudo-terminal: the master stays open while the test runs
struct Pty {
  int master = -1;
  std::string path;
  Pty() {
    master = ::posix_openpt(O_RDWR | O_NOCTTY);
    if (master >= 0 && ::grantpt(master) == 0 && ::unlockpt(master) == 0) path = ::ptsname(master);
  }
  ~Pty() {
    if (master >= 0) ::close(master);
  }
};

struct Child {
  int status = -1;  // waitpid's status
  std::string out;  // what the child wrote to its pipe (its stderr when it exec'd)
};

// run `fn(fd)` in a child process — as nobody when `drop` — and collect what it writes to fd
// (10 s at most, then the child is killed)
Child in_child(bool drop, const std::function<void(int)>& fn) {
  int p[2];
  Child r;
  if (::pipe(p) != 0) return r;
  const pid_t pid = ::fork();
  if (pid == 0) {
    ::close(p[0]);
    if (drop && (::setgroups(0, nullptr) != 0 || ::setgid(kNobody) != 0 || ::setuid(kNobody) != 0))
      ::_exit(100);
    fn(p[1]);
    ::_exit(0);
  }
  ::close(p[1]);
  const auto end = std::chrono::steady_clock::now() + std::chrono::seconds(10);
  char buf[4096];
  for (;;) {
    pollfd pf{p[0], POLLIN, 0};
    const auto left = std::chrono::duration_cast<std::chrono::milliseconds>(
                          end - std::chrono::steady_clock::now())
                          .count();
    if (left <= 0) {
      ::kill(pid, SIGKILL);
      r.out += "\n(killed after 10 s)";
      break;
    }
    if (::poll(&pf, 1, static_cast<int>(left)) <= 0) continue;
    const ssize_t n = ::read(p[0], buf, sizeof buf);
    if (n <= 0) break;
    r.out.append(buf, static_cast<std::size_t>(n));
  }
  ::close(p[0]);
  ::waitpid(pid, &r.status, 0);
  return r;
}

void put(int fd, const std::string& s) {
  const std::string line = s + "\n";
  if (::write(fd, line.data(), line.size()) < 0) ::_exit(101);
}
}  // namespace

TEST(Permissions, SerialDeviceWithoutAccessIsNamed) {
  const bool root = ::geteuid() == 0;
  Pty locked, open;
  ASSERT_FALSE(locked.path.empty());
  ASSERT_FALSE(open.path.empty());
  // root's pty, mode 0600: nobody may open it; as another user, our own pty with mode 0000
  if (root) {
    ASSERT_EQ(::chown(locked.path.c_str(), 0, 0), 0);
  }
  ASSERT_EQ(::chmod(locked.path.c_str(), root ? 0600 : 0000), 0);
  ASSERT_EQ(::chmod(open.path.c_str(), 0666), 0);
  if (!root && ::access(locked.path.c_str(), R_OK | W_OK) == 0)
    GTEST_SKIP() << "not root, and " << locked.path << " stays accessible (CAP_DAC_OVERRIDE?)";

  // a hardware file naming it for bus 1 (readable by nobody)
  const std::string dir = test::make_temp_dir();
  ASSERT_EQ(::chmod(dir.c_str(), 0755), 0);
  const std::string cfg = dir + "/hardware.json";
  test::write_file(cfg, R"({"format": "bipedlab-hardware", "version": 1,
    "buses": [{"bus": 1, "device": ")" +
                            locked.path + R"("}, {"bus": 2, "device": ")" + open.path + R"("}],
    "imu": {"type": "none"}})");
  ::chmod(cfg.c_str(), 0644);
  const std::string key = dir + "/key";
  test::write_file(key, std::string(64, 'a') + "\n");
  ::chmod(key.c_str(), 0600);
  if (root) {
    ASSERT_EQ(::chown(key.c_str(), kNobody, kNobody), 0);
  }

  // 1. the startup check and the bus itself, in a child without the access
  Child c = in_child(root, [&](int fd) {
    put(fd, ::access(locked.path.c_str(), R_OK | W_OK) == 0 ? "ACCESSIBLE" : "denied");
    try {
      HardwareConfig::load(cfg).check_devices();
      put(fd, "check: no error");
    } catch (const ConfigError& e) {
      put(fd, std::string("check: ") + e.what());
    }
    PortOptions o;
    o.device = locked.path;
    Bus bus(o);
    std::string err;
    put(fd, bus.open(&err) ? "bus: opened" : "bus: " + err);
  });
  ASSERT_TRUE(WIFEXITED(c.status) && WEXITSTATUS(c.status) == 0) << c.out;
  EXPECT_NE(c.out.find("denied\n"), std::string::npos) << c.out;
  EXPECT_NE(c.out.find("check: " + cfg + ": bus 1: " + locked.path + ": permission denied"),
            std::string::npos)
      << c.out;
  EXPECT_NE(c.out.find("bus: " + locked.path + ": permission denied"), std::string::npos) << c.out;

  // 2. the resident on the command line: exit status 2 and one line naming the device — when
  // serving, and with --scan of that bus
  const std::string resident = std::string(BIPEDLAB_BINARY_DIR) + "/app/bipedlab-resident";
  ASSERT_EQ(::access(resident.c_str(), X_OK), 0) << resident << " not built";
  auto run = [&](std::vector<std::string> args) {
    return in_child(root, [&](int fd) {
      ::dup2(fd, 2);
      const int null = ::open("/dev/null", O_WRONLY);
      ::dup2(null, 1);
      ::setenv("HOME", dir.c_str(), 1);
      std::vector<char*> argv;
      argv.push_back(const_cast<char*>(resident.c_str()));
      for (auto& a : args) argv.push_back(a.data());
      argv.push_back(nullptr);
      ::execv(resident.c_str(), argv.data());
      ::_exit(102);
    });
  };
  // the unprivileged child must reach the binary: a build tree under a private directory (e.g.
  // a clone in `mktemp -d`, mode 0700) is closed to nobody, and execv would fail for that reason
  if (root) {
    const Child probe =
        in_child(true, [&](int) { ::_exit(::access(resident.c_str(), X_OK) == 0 ? 0 : 103); });
    if (WIFEXITED(probe.status) && WEXITSTATUS(probe.status) == 103)
      GTEST_SKIP() << "user nobody cannot reach " << resident
                   << " (a parent directory is private): the resident's part is not run";
  }
  for (const auto& args : {std::vector<std::string>{"--backend", "dynamixel", "--hw-config", cfg,
                                                    "--key", key, "--port", "0"},
                           std::vector<std::string>{"--backend", "dynamixel", "--hw-config", cfg,
                                                    "--scan", "--bus", locked.path}}) {
    Child r = run(args);
    const std::string what = args.back();
    ASSERT_TRUE(WIFEXITED(r.status)) << what << ": " << r.out;
    EXPECT_EQ(WEXITSTATUS(r.status), 2) << what << ": " << r.out;
    EXPECT_EQ(std::count(r.out.begin(), r.out.end(), '\n'), 1) << what << ": " << r.out;
    EXPECT_NE(r.out.find(locked.path), std::string::npos) << what << ": " << r.out;
    EXPECT_NE(lower(r.out).find("permission denied"), std::string::npos) << what << ": " << r.out;
  }
  std::system(("rm -rf '" + dir + "'").c_str());
}
