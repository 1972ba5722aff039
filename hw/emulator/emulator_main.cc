// bipedlab-bus-emulator: emulated AX-12+ buses on pseudo-terminals (tests, benchmarks, trying
// the resident without a robot). Prints "bus N PATH" per bus on stdout (and to --pty-file),
// then takes fault commands on stdin, one per line (docs/hardware.md).
#include <poll.h>
#include <unistd.h>

#include <atomic>
#include <chrono>
#include <csignal>
#include <fstream>
#include <iostream>
#include <memory>
#include <sstream>
#include <thread>

#include "hw/emulator/bus_emulator.h"

using namespace bipedlab::hw;

namespace {
const char* kUsage = R"(usage: bipedlab-bus-emulator [options]

  --bus IDS            one bus with these servo IDs (comma list or ranges: 1,3,5 or 1-9);
                       repeat for more buses
  --bioloid            the thesis robot: bus 1 = odd IDs 1-17, bus 2 = even IDs 2-18
  --turnaround-us N    extra delay before every reply, µs (default 0)
  --no-wire-time       answer at once instead of holding replies for their 1 Mbps wire time
  --position P         initial present position of every servo (default 512)
  --link PREFIX        also create symlinks PREFIX1, PREFIX2, ... to the ptys
  --pty-file FILE      write "bus N PATH" lines to FILE once the ptys are open
  --duration S         exit after S seconds (default: run until SIGINT/SIGTERM or 'quit')
Commands on stdin (bus numbers from 1, IDs as given):
  silent ID 0|1   checksum ID N (-1: always)   error ID BITS   temp ID C   voltage ID RAW
  truncate ID N   close BUS   stats   quit
Exit status: 0 done, 2 bad arguments, 1 the pty could not be opened.
)";

std::atomic<bool> g_stop{false};
extern "C" void on_signal(int) { g_stop = true; }

bool parse_ids(const std::string& s, std::vector<int>& out) {
  std::stringstream ss(s);
  std::string item;
  while (std::getline(ss, item, ',')) {
    try {
      const auto dash = item.find('-');
      if (dash == std::string::npos) {
        out.push_back(std::stoi(item));
      } else {
        const int a = std::stoi(item.substr(0, dash)), b = std::stoi(item.substr(dash + 1));
        for (int i = a; i <= b; ++i) out.push_back(i);
      }
    } catch (const std::exception&) {
      return false;
    }
  }
  for (int id : out)
    if (id < 0 || id > 253) return false;
  return !out.empty();
}

// what the command line asks for
struct Options {
  std::vector<std::vector<int>> buses;  // servo IDs per bus
  EmulatorOptions base;                 // shared by every bus
  std::string pty_file, link;
  double duration = 0;  // s; 0: until stopped
};

// bad arguments: say why, exit status 2
int bad(const std::string& m) {
  std::cerr << "bipedlab-bus-emulator: " << m << std::endl;
  return 2;
}

// the options; -1 to go on, else the exit status (--help, bad arguments)
int parse_args(int argc, char** argv, Options& o) {
  for (int i = 1; i < argc; ++i) {
    const std::string a = argv[i];
    auto value = [&](std::string& v) {
      if (i + 1 >= argc) return false;
      v = argv[++i];
      return true;
    };
    std::string v;
    try {
      if (a == "--help") {
        std::cout << kUsage;
        return 0;
      } else if (a == "--bus") {
        std::vector<int> ids;
        if (!value(v) || !parse_ids(v, ids)) return bad("--bus: expected IDs like 1,3,5 or 1-9");
        o.buses.push_back(ids);
      } else if (a == "--bioloid") {
        o.buses.push_back({1, 3, 5, 7, 9, 11, 13, 15, 17});
        o.buses.push_back({2, 4, 6, 8, 10, 12, 14, 16, 18});
      } else if (a == "--turnaround-us") {
        if (!value(v)) return bad("--turnaround-us: expected a number");
        o.base.turnaround_us = std::stod(v);
        if (o.base.turnaround_us < 0 || o.base.turnaround_us > 1e6)
          return bad("--turnaround-us: expected 0..1000000");
      } else if (a == "--no-wire-time") {
        o.base.wire_time = false;
      } else if (a == "--position") {
        if (!value(v)) return bad("--position: expected 0..1023");
        o.base.initial_position = std::stoi(v);
        if (o.base.initial_position < 0 || o.base.initial_position > 1023)
          return bad("--position: expected 0..1023");
      } else if (a == "--link") {
        if (!value(o.link)) return bad("--link: expected a path prefix");
      } else if (a == "--pty-file") {
        if (!value(o.pty_file)) return bad("--pty-file: expected a file");
      } else if (a == "--duration") {
        if (!value(v)) return bad("--duration: expected seconds");
        o.duration = std::stod(v);
      } else {
        return bad("unknown option '" + a + "' (see --help)");
      }
    } catch (const std::exception&) {
      return bad(a + ": bad value '" + v + "'");
    }
  }
  if (o.buses.empty()) return bad("no bus: give --bus IDS or --bioloid");
  return -1;
}

using Emulators = std::vector<std::unique_ptr<BusEmulator>>;

// one emulator per bus on its pty; false when a pty cannot be opened (said). `lines`: the
// "bus N PATH" lines
bool start_buses(const Options& opt, Emulators& emus, std::string& lines) {
  std::ostringstream out;
  for (std::size_t b = 0; b < opt.buses.size(); ++b) {
    EmulatorOptions o = opt.base;
    o.ids = opt.buses[b];
    if (!opt.link.empty()) o.symlink = opt.link + std::to_string(b + 1);
    auto e = std::make_unique<BusEmulator>(o);
    std::string err;
    if (!e->start(&err)) {
      std::cerr << err << std::endl;
      return false;
    }
    out << "bus " << (b + 1) << " " << e->path() << "\n";
    emus.push_back(std::move(e));
  }
  lines = out.str();
  return true;
}

// the "bus N PATH" lines on stdout and, written atomically, to --pty-file
void publish(const std::string& lines, const std::string& pty_file) {
  std::cout << lines << std::flush;
  if (pty_file.empty()) return;
  std::ofstream tmp(pty_file + ".tmp");
  tmp << lines;
  tmp.close();
  std::rename((pty_file + ".tmp").c_str(), pty_file.c_str());
}

// the emulator of the bus that holds servo `id`, or null
BusEmulator* bus_of(const Emulators& emus, int id) {
  for (auto& e : emus)
    if (e->has(id)) return e.get();
  return nullptr;
}

// every bus's counters, one line each
void print_stats(const Emulators& emus) {
  for (std::size_t b = 0; b < emus.size(); ++b) {
    auto s = emus[b]->stats();
    std::cout << "bus " << b + 1 << " packets " << s.packets << " bad " << s.bad_packets
              << " replies " << s.replies << " sync_writes " << s.sync_writes << std::endl;
  }
}

// a fault command on servo `id` with value `val`; false if `cmd` is unknown
bool set_fault(BusEmulator& e, const std::string& cmd, int id, int val) {
  if (cmd == "silent")
    e.set_silent(id, val != 0);
  else if (cmd == "checksum")
    e.set_bad_checksum(id, val);
  else if (cmd == "error")
    e.set_error_bits(id, static_cast<std::uint8_t>(val));
  else if (cmd == "temp")
    e.set_temperature(id, val);
  else if (cmd == "voltage")
    e.set_voltage(id, val);
  else if (cmd == "truncate")
    e.set_truncate(id, val);
  else
    return false;
  return true;
}

// one command line from stdin; false on 'quit'
bool run_command(const std::string& line, const Emulators& emus) {
  std::istringstream in(line);
  std::string cmd;
  long x = 0, y = 0;
  in >> cmd;
  if (cmd.empty()) return true;
  if (cmd == "quit") return false;
  if (cmd == "stats") {
    print_stats(emus);
    return true;
  }
  if (!(in >> x)) {
    std::cerr << "bipedlab-bus-emulator: '" << cmd << "': expected a number" << std::endl;
    return true;
  }
  if (cmd == "close") {
    if (x >= 1 && static_cast<std::size_t>(x) <= emus.size())
      emus[static_cast<std::size_t>(x - 1)]->close_pty();
    std::cout << "closed bus " << x << std::endl;
    return true;
  }
  in >> y;
  BusEmulator* e = bus_of(emus, static_cast<int>(x));
  if (!e) {
    std::cerr << "bipedlab-bus-emulator: no servo ID " << x << std::endl;
    return true;
  }
  const int id = static_cast<int>(x), val = static_cast<int>(y);
  if (!set_fault(*e, cmd, id, val)) {
    std::cerr << "bipedlab-bus-emulator: unknown command '" << cmd << "'" << std::endl;
    return true;
  }
  std::cout << "ok " << cmd << " " << id << std::endl;
  return true;
}

// serve until a signal, 'quit' or the duration; commands from stdin while it is open
void serve(const Emulators& emus, double duration) {
  const auto t0 = std::chrono::steady_clock::now();
  bool stdin_open = true;
  std::string buf;
  while (!g_stop) {
    if (duration > 0 &&
        std::chrono::steady_clock::now() - t0 > std::chrono::duration<double>(duration))
      break;
    if (!stdin_open) {
      std::this_thread::sleep_for(std::chrono::milliseconds(50));
      continue;
    }
    pollfd p{0, POLLIN, 0};
    if (::poll(&p, 1, 50) <= 0) continue;
    char c[256];
    const ssize_t n = ::read(0, c, sizeof c);
    if (n <= 0) {
      stdin_open = false;  // keep serving without commands
      continue;
    }
    buf.append(c, static_cast<std::size_t>(n));
    std::size_t nl;
    while ((nl = buf.find('\n')) != std::string::npos) {
      const std::string line = buf.substr(0, nl);
      buf.erase(0, nl + 1);
      if (!run_command(line, emus)) {
        g_stop = true;
        break;
      }
    }
  }
}
}  // namespace

int main(int argc, char** argv) {
  Options opt;
  const int status = parse_args(argc, argv, opt);
  if (status >= 0) return status;
  // the buses on their ptys, announced; then serve until stopped
  Emulators emus;
  std::string lines;
  if (!start_buses(opt, emus, lines)) return 1;
  publish(lines, opt.pty_file);
  std::signal(SIGINT, on_signal);
  std::signal(SIGTERM, on_signal);
  serve(emus, opt.duration);
  for (auto& e : emus) e->stop();
  return 0;
}
