#include "hw/scan.h"

#include <algorithm>
#include <chrono>
#include <map>
#include <thread>

#include "core/ax12.h"

namespace bipedlab::hw {

namespace {
constexpr int kInfoTries = 3;               // READs of a servo that answered
constexpr double kRetryTimeoutScale = 2.0;  // the second PING of a silent ID waits this × longer
constexpr std::chrono::milliseconds kLateGrace{250};  // after the sweep: late replies
}  // namespace

ScanResult scan(const HardwareConfig& cfg, const RobotDescription& robot,
                const std::string& only_device, int max_id) {
  const auto t0 = std::chrono::steady_clock::now();
  std::vector<BusConfig> buses;
  for (const auto& b : cfg.buses)
    if (only_device.empty() || b.port.device == only_device) buses.push_back(b);
  if (buses.empty()) {
    BusConfig b;
    b.bus = 0;  // not a bus of the config: no wrong-bus check possible
    b.port.device = only_device;
    buses.push_back(b);
  }
  std::vector<std::vector<ScanEntry>> found(buses.size());
  std::vector<std::string> errors(buses.size());
  std::vector<std::thread> threads;
  for (std::size_t i = 0; i < buses.size(); ++i)
    threads.emplace_back([&, i] {
      Bus bus(buses[i].port);
      if (!bus.open(&errors[i])) return;
      bus.set_return_delay(254);  // unknown: the longest the register allows
      std::vector<bool> seen(static_cast<std::size_t>(max_id) + 1, false);
      // a servo that answered: its model, firmware, voltage and temperature
      auto add = [&](int id, std::uint8_t err, bool late) {
        seen[static_cast<std::size_t>(id)] = true;
        ScanEntry e;
        e.bus = buses[i].bus;
        e.device = buses[i].port.device;
        e.id = id;
        e.error = err;
        e.late = late;
        Bytes d;
        std::uint8_t e2 = 0;
        // the servo is there: a lost reply is retried (a busy host, not an absent servo)
        auto read = [&](std::uint8_t address, std::uint8_t length) {
          for (int k = 0; k < kInfoTries; ++k)
            if (bus.read(static_cast<std::uint8_t>(id), address, length, d, &e2) ==
                    Comm::kSuccess &&
                d.size() == length)
              return true;
          return false;
        };
        if (read(ax12::kModelNumber, 3)) {
          e.model = word(d[0], d[1]);
          e.firmware = d[2];
        }
        if (read(ax12::kPresentVoltage, 2)) {
          e.voltage = ax12::volts_from_raw(d[0]);
          e.temperature = d[1];
        }
        found[i].push_back(e);
      };
      // a reply that came after both deadlines (a stalled transport) still proves its ID is on
      // the bus: the late statuses of IDs not found, by ID (their error byte)
      std::map<int, std::uint8_t> late;
      auto take_late = [&] {
        for (const Packet& p : bus.take_late())
          if (p.id <= max_id && !seen[p.id]) late.emplace(p.id, p.code);
      };
      // PING each ID; one that does not answer is asked once more with a longer deadline
      for (int id = 0; id <= max_id; ++id) {
        std::uint8_t err = 0;
        Comm c = bus.ping(static_cast<std::uint8_t>(id), &err);
        if (c != Comm::kSuccess && !bus.dead())
          c = bus.ping(static_cast<std::uint8_t>(id), &err, kRetryTimeoutScale);
        if (c == Comm::kSuccess) add(id, err, false);
        take_late();
      }
      // wait a little for the last late ones, then read those servos too (which can bring more)
      bus.collect_late(kLateGrace);
      take_late();
      while (!late.empty()) {
        const auto [id, err] = *late.begin();
        late.erase(late.begin());
        if (!seen[static_cast<std::size_t>(id)]) add(id, err, true);
        take_late();
      }
      std::sort(found[i].begin(), found[i].end(),
                [](const ScanEntry& a, const ScanEntry& b) { return a.id < b.id; });
    });
  for (auto& t : threads) t.join();
  ScanResult r;
  for (std::size_t i = 0; i < buses.size(); ++i) {
    if (!errors[i].empty()) r.bus_errors.push_back(errors[i]);
    for (auto& e : found[i]) {
      for (const Joint& j : robot.joints())
        if (j.id == e.id) {
          e.joint = j.name;
          e.expected_bus = j.bus;
          e.wrong_bus = e.bus != 0 && j.bus != e.bus;
        }
      r.found.push_back(e);
    }
  }
  // an ID of the description missing from every scanned bus that should carry it
  for (const Joint& j : robot.joints()) {
    bool scanned = false, seen = false;
    for (const auto& b : buses) scanned = scanned || b.bus == j.bus;
    for (const auto& e : r.found) seen = seen || e.id == j.id;
    if (scanned && !seen) r.missing_ids.push_back(j.id);
  }
  r.seconds = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
  return r;
}

nlohmann::json to_json(const ScanResult& r) {
  nlohmann::json servos = nlohmann::json::array();
  int wrong = 0;
  for (const auto& e : r.found) {
    servos.push_back({{"bus", e.bus},
                      {"device", e.device},
                      {"id", e.id},
                      {"model", e.model},
                      {"firmware", e.firmware},
                      {"voltage_v", e.voltage},
                      {"temperature_c", e.temperature},
                      {"error", e.error},
                      {"joint", e.joint},
                      {"expected_bus", e.expected_bus},
                      {"wrong_bus", e.wrong_bus},
                      {"late_reply", e.late}});
    wrong += e.wrong_bus ? 1 : 0;
  }
  return {{"command", "scan"},
          {"servos", servos},
          {"count", r.found.size()},
          {"wrong_bus", wrong},
          {"missing_ids", r.missing_ids},
          {"bus_errors", r.bus_errors},
          {"seconds", r.seconds},
          {"ok", r.bus_errors.empty() && wrong == 0}};
}

}  // namespace bipedlab::hw
