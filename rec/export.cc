#include "rec/export.h"

#include <google/protobuf/util/json_util.h>

#include <cmath>
#include <cstdio>
#include <fstream>
#include <functional>
#include <stdexcept>

#include "core/ax12.h"
#include "core/robot.h"
#include "rec/session_recorder.h"

namespace bipedlab::rec {

namespace {

constexpr double kDeg = 180.0 / M_PI;

nlohmann::json vec(const wire::Vec3& v) { return {{"x", v.x()}, {"y", v.y()}, {"z", v.z()}}; }

// JSON Schema pieces
nlohmann::json s_type(const char* t) { return {{"type", t}}; }
nlohmann::json s_object(const nlohmann::json& props, const std::string& description = "") {
  nlohmann::json req = nlohmann::json::array();
  for (auto it = props.begin(); it != props.end(); ++it) req.push_back(it.key());
  nlohmann::json o = {{"type", "object"}, {"properties", props}, {"required", req}};
  if (!description.empty()) o["description"] = description;
  return o;
}
nlohmann::json s_vec3(const std::string& description) {
  return s_object({{"x", s_type("number")}, {"y", s_type("number")}, {"z", s_type("number")}},
                  description);
}
nlohmann::json s_nav(const std::string& what) {
  return s_object({{"gravity", s_vec3(what + " gravity, m/s², head frame, pointing down")},
                   {"velocity", s_vec3(what + " linear velocity, m/s, head frame")},
                   {"angular_velocity", s_vec3(what + " angular velocity, rad/s, head frame")}});
}
nlohmann::json with_schema_id(nlohmann::json s, const std::string& topic) {
  s["$schema"] = "https://json-schema.org/draft/2020-12/schema";
  s["title"] = "bipedlab " + topic;
  return s;
}

nlohmann::json servo_json(const wire::ServoFrame& s, double target_rad) {
  return {{"position_deg", s.angle_rad() * kDeg},
          {"velocity_deg_s", s.velocity_rad_s() * kDeg},
          {"target_deg", target_rad * kDeg},
          {"load_pct", 100.0 * ax12::load_fraction_from_raw(
                                   static_cast<std::uint16_t>(s.present_load() & 0xffff))},
          {"temperature_c", s.temperature_c()},
          {"voltage_v", s.voltage_dv() / 10.0},
          {"error", s.error()},
          {"torque_enabled", s.torque_enabled()},
          {"responding", s.responding()},
          {"goal_position", s.goal_position()},
          {"present_position", s.present_position()}};
}

std::string fmt(double v) {
  if (!std::isfinite(v)) return "";
  if (v == 0.0) return "0";  // never "-0"
  char b[32];
  std::snprintf(b, sizeof b, "%.10g", v);
  return b;
}

using Cell = std::function<std::string(const wire::StateFrame&)>;
struct Column {
  std::string name;
  Cell cell;
};

void add_vec(std::vector<Column>& c, const std::string& prefix,
             std::function<const wire::Vec3&(const wire::StateFrame&)> get) {
  c.push_back({prefix + "/x", [get](const wire::StateFrame& f) { return fmt(get(f).x()); }});
  c.push_back({prefix + "/y", [get](const wire::StateFrame& f) { return fmt(get(f).y()); }});
  c.push_back({prefix + "/z", [get](const wire::StateFrame& f) { return fmt(get(f).z()); }});
}

std::vector<Column> columns(const std::vector<std::string>& joints, bool truth) {
  std::vector<Column> c;
  c.push_back({"time", [](const wire::StateFrame& f) { return fmt(f.time()); }});
  c.push_back({"/cycle", [](const wire::StateFrame& f) { return std::to_string(f.cycle()); }});
  c.push_back({"/mode", [](const wire::StateFrame& f) { return std::to_string(int(f.mode())); }});
  for (std::size_t i = 0; i < joints.size(); ++i) {
    const int k = static_cast<int>(i);
    const std::string p = "/servo/" + joints[i] + "/";
    auto servo = [k](const wire::StateFrame& f) -> const wire::ServoFrame& {
      return k < f.servos_size() ? f.servos(k) : wire::ServoFrame::default_instance();
    };
    auto has = [k](const wire::StateFrame& f) { return k < f.servos_size(); };
    c.push_back({p + "position_deg", [=](const wire::StateFrame& f) {
                   return has(f) ? fmt(servo(f).angle_rad() * kDeg) : std::string();
                 }});
    c.push_back({p + "velocity_deg_s", [=](const wire::StateFrame& f) {
                   return has(f) ? fmt(servo(f).velocity_rad_s() * kDeg) : std::string();
                 }});
    c.push_back({p + "target_deg", [=](const wire::StateFrame& f) {
                   return k < f.targets_rad_size() ? fmt(f.targets_rad(k) * kDeg) : std::string();
                 }});
    c.push_back({p + "load_pct", [=](const wire::StateFrame& f) {
                   return has(f)
                              ? fmt(100.0 * ax12::load_fraction_from_raw(static_cast<std::uint16_t>(
                                                servo(f).present_load() & 0xffff)))
                              : std::string();
                 }});
    c.push_back({p + "temperature_c", [=](const wire::StateFrame& f) {
                   return has(f) ? std::to_string(servo(f).temperature_c()) : std::string();
                 }});
    c.push_back({p + "voltage_v", [=](const wire::StateFrame& f) {
                   return has(f) ? fmt(servo(f).voltage_dv() / 10.0) : std::string();
                 }});
    c.push_back({p + "error", [=](const wire::StateFrame& f) {
                   return has(f) ? std::to_string(servo(f).error()) : std::string();
                 }});
    c.push_back({p + "torque_enabled", [=](const wire::StateFrame& f) {
                   return has(f) ? std::string(servo(f).torque_enabled() ? "1" : "0")
                                 : std::string();
                 }});
    c.push_back({p + "responding", [=](const wire::StateFrame& f) {
                   return has(f) ? std::string(servo(f).responding() ? "1" : "0") : std::string();
                 }});
  }
  add_vec(c, "/imu/gyro", [](const wire::StateFrame& f) -> const wire::Vec3& { return f.gyro(); });
  add_vec(c, "/imu/accel",
          [](const wire::StateFrame& f) -> const wire::Vec3& { return f.accel(); });
  c.push_back({"/touch/left",
               [](const wire::StateFrame& f) { return std::string(f.touch_left() ? "1" : "0"); }});
  c.push_back({"/touch/right",
               [](const wire::StateFrame& f) { return std::string(f.touch_right() ? "1" : "0"); }});
  c.push_back({"/estimate/valid", [](const wire::StateFrame& f) {
                 return std::string(f.estimate().valid() ? "1" : "0");
               }});
  using E = wire::Estimate;
  using Get = const wire::Vec3& (E::*)() const;
  const std::vector<std::pair<std::string, Get>> nav = {
      {"/estimate/imu/gravity", &E::gravity_imu},
      {"/estimate/imu/velocity", &E::velocity_imu},
      {"/estimate/imu/angular_velocity", &E::angular_velocity_imu},
      {"/estimate/model/gravity", &E::gravity_km},
      {"/estimate/model/velocity", &E::velocity_km},
      {"/estimate/model/angular_velocity", &E::angular_velocity_km},
      {"/estimate/fused/gravity", &E::gravity},
      {"/estimate/fused/velocity", &E::velocity},
      {"/estimate/fused/angular_velocity", &E::angular_velocity}};
  for (const auto& [name, get] : nav) {
    const Get g = get;
    add_vec(c, name,
            [g](const wire::StateFrame& f) -> const wire::Vec3& { return (f.estimate().*g)(); });
  }
  c.push_back({"/estimate/force/left",
               [](const wire::StateFrame& f) { return fmt(f.estimate().force_left()); }});
  c.push_back({"/estimate/force/right",
               [](const wire::StateFrame& f) { return fmt(f.estimate().force_right()); }});
  c.push_back(
      {"/estimate/phase", [](const wire::StateFrame& f) { return fmt(f.estimate().phase()); }});
  c.push_back({"/estimate/falling", [](const wire::StateFrame& f) {
                 return std::string(f.estimate().falling() ? "1" : "0");
               }});
  c.push_back({"/counters/loop_overruns", [](const wire::StateFrame& f) {
                 return std::to_string(f.counters().loop_overruns());
               }});
  c.push_back({"/counters/frames_dropped", [](const wire::StateFrame& f) {
                 return std::to_string(f.counters().frames_dropped());
               }});
  if (truth) {
    using G = wire::GroundTruth;
    auto t = [](std::function<std::string(const G&)> get) {
      return [get](const wire::StateFrame& f) {
        return f.has_truth() ? get(f.truth()) : std::string();
      };
    };
    const std::vector<std::pair<std::string, const wire::Vec3& (G::*)() const>> tv = {
        {"/truth/base_pos", &G::base_pos},
        {"/truth/imu_lin_vel", &G::imu_lin_vel},
        {"/truth/imu_ang_vel", &G::imu_ang_vel},
        {"/truth/gravity_imu", &G::gravity_imu}};
    for (const auto& [name, get] : tv) {
      auto g = get;
      for (int axis = 0; axis < 3; ++axis) {
        const char* an[3] = {"/x", "/y", "/z"};
        c.push_back({name + an[axis], t([g, axis](const G& x) {
                       const wire::Vec3& v = (x.*g)();
                       return fmt(axis == 0 ? v.x() : axis == 1 ? v.y() : v.z());
                     })});
      }
    }
    const char* qn[4] = {"w", "x", "y", "z"};
    for (int k = 0; k < 4; ++k)
      c.push_back({std::string("/truth/base_quat/") + qn[k], t([k](const G& x) {
                     return k < x.base_quat_size() ? fmt(x.base_quat(k)) : std::string();
                   })});
    c.push_back({"/truth/force/left", t([](const G& x) { return fmt(x.force_left()); })});
    c.push_back({"/truth/force/right", t([](const G& x) { return fmt(x.force_right()); })});
    c.push_back({"/truth/support", t([](const G& x) { return std::to_string(x.support()); })});
    c.push_back(
        {"/truth/fallen", t([](const G& x) { return std::string(x.fallen() ? "1" : "0"); })});
    c.push_back({"/truth/tilt_deg", t([](const G& x) { return fmt(x.tilt_deg()); })});
  }
  return c;
}

}  // namespace

std::string command_name(std::uint8_t type) {
  switch (static_cast<RecordType>(type)) {
    case RecordType::kModeCommand:
      return "mode";
    case RecordType::kJointTargets:
      return "joint_targets";
    case RecordType::kPostureUpload:
      return "posture";
    case RecordType::kGaitUpload:
      return "gait";
    case RecordType::kServoWrite:
      return "servo_write";
    case RecordType::kSimControl:
      return "sim_control";
    default:
      return "";
  }
}

// a command record's protobuf as JSON (protobuf's JSON mapping); null when it does not parse
nlohmann::json command_json(const LogRecord& r) {
  std::unique_ptr<google::protobuf::Message> m;
  switch (r.kind()) {
    case RecordType::kModeCommand:
      m = std::make_unique<wire::ModeCommand>();
      break;
    case RecordType::kJointTargets:
      m = std::make_unique<wire::JointTargets>();
      break;
    case RecordType::kPostureUpload:
      m = std::make_unique<wire::PostureUpload>();
      break;
    case RecordType::kGaitUpload:
      m = std::make_unique<wire::GaitUpload>();
      break;
    case RecordType::kServoWrite:
      m = std::make_unique<wire::ServoWrite>();
      break;
    case RecordType::kSimControl:
      m = std::make_unique<wire::SimControl>();
      break;
    default:
      return nullptr;
  }
  if (!m->ParseFromString(r.payload)) return nullptr;
  std::string text;
  google::protobuf::util::JsonPrintOptions o;
  o.always_print_primitive_fields = true;
  if (!google::protobuf::util::MessageToJsonString(*m, &text, o).ok()) return nullptr;
  nlohmann::json j = nlohmann::json::parse(text, nullptr, false);
  if (j.is_discarded()) return nullptr;
  if (r.kind() == RecordType::kModeCommand) {
    wire::ModeCommand mc;
    mc.ParseFromString(r.payload);
    j["mode"] = mode_text(mc.mode());
  }
  return j;
}

nlohmann::json ExportResult::to_json() const {
  nlohmann::json j = {{"records", records},
                      {"frames", frames},
                      {"bad_frames", bad_frames},
                      {"log_complete", stop.clean},
                      {"log_bytes", log_size}};
  if (!stop.clean)
    j["log_stop"] = {{"offset", stop.offset}, {"record", stop.index}, {"why", stop.why}};
  if (messages > 0) {
    j["messages"] = messages;
    j["channels"] = per_channel;
  }
  return j;
}

std::vector<std::string> log_joint_names(const LogHeader& header) {
  std::vector<std::string> names;
  const auto it = header.info.find("joints");
  if (it != header.info.end() && it->is_array() && it->size() == std::size_t(kNumJoints)) {
    for (const auto& n : *it)
      if (n.is_string() && !n.get<std::string>().empty() &&
          n.get<std::string>().find_first_of(",\"\n\r/") == std::string::npos)
        names.push_back(n.get<std::string>());
  }
  if (names.size() != std::size_t(kNumJoints)) names.assign(kJointNames.begin(), kJointNames.end());
  return names;
}

std::vector<std::string> csv_columns(const std::vector<std::string>& joints, bool truth) {
  std::vector<std::string> names;
  for (const auto& c : columns(joints, truth)) names.push_back(c.name);
  names.push_back("/episode/index");
  return names;
}

ExportResult export_csv(LogReader& log, const std::string& out_path) {
  ExportResult res;
  res.log_size = log.file_size();
  std::ofstream out(out_path, std::ios::binary | std::ios::trunc);
  if (!out) throw std::runtime_error("cannot create " + out_path);
  const std::vector<std::string> joints = log_joint_names(log.header());
  std::vector<Column> cols;
  bool header_written = false;
  std::string episode;  // the current episode (the last start marker)
  LogRecord r;
  wire::StateFrame f;
  std::string line;
  while (log.next(r)) {
    ++res.records;
    if (r.kind() == RecordType::kEpisode) {
      EpisodeMarker m;
      if (EpisodeMarker::from_json(nlohmann::json::parse(r.payload, nullptr, false), m, nullptr))
        episode = m.event == EpisodeMarker::Event::kStart ? std::to_string(m.episode) : "";
      continue;
    }
    if (r.kind() != RecordType::kState) continue;
    if (!f.ParseFromString(r.payload)) {
      ++res.bad_frames;
      continue;
    }
    if (!header_written) {
      // the columns follow the first frame: the ground truth's columns if it carries it
      cols = columns(joints, f.has_truth());
      line.clear();
      for (const auto& c : cols) line += c.name + ",";
      line += "/episode/index\n";
      out << line;
      header_written = true;
    }
    line.clear();
    for (const auto& c : cols) {
      line += c.cell(f);
      line += ',';
    }
    line += episode;
    line += '\n';
    out << line;
    ++res.frames;
  }
  if (!header_written) {
    line.clear();
    for (const auto& n : csv_columns(joints, false)) line += n + ",";
    line.back() = '\n';
    out << line;
  }
  res.stop = log.stop();
  out.flush();
  if (!out) throw std::runtime_error("cannot write " + out_path);
  return res;
}

std::map<std::string, nlohmann::json> mcap_schemas(const std::vector<std::string>& joints) {
  std::map<std::string, nlohmann::json> s;
  const nlohmann::json time = {{"type", "number"}, {"description", "robot time, s"}};
  nlohmann::json servo = s_object({{"position_deg", s_type("number")},
                                   {"velocity_deg_s", s_type("number")},
                                   {"target_deg", s_type("number")},
                                   {"load_pct", s_type("number")},
                                   {"temperature_c", s_type("integer")},
                                   {"voltage_v", s_type("number")},
                                   {"error", s_type("integer")},
                                   {"torque_enabled", s_type("boolean")},
                                   {"responding", s_type("boolean")},
                                   {"goal_position", s_type("integer")},
                                   {"present_position", s_type("integer")}});
  nlohmann::json sp = {{"time", time}};
  for (const auto& j : joints) sp[j] = servo;
  s["/servos"] = s_object(sp, "the 18 servos, by joint name (thesis order)");
  s["/imu"] = s_object({{"time", time},
                        {"gyro", s_vec3("gyro, rad/s, IMU frame")},
                        {"accel", s_vec3("accelerometer, m/s² (specific force), IMU frame")}});
  s["/touch"] =
      s_object({{"time", time}, {"left", s_type("boolean")}, {"right", s_type("boolean")}});
  s["/estimate"] =
      s_object({{"time", time},
                {"valid", s_type("boolean")},
                {"imu", s_nav("IMU-only")},
                {"model", s_nav("kinematic model")},
                {"fused", s_nav("fused")},
                {"force", s_object({{"left", s_type("number")}, {"right", s_type("number")}}, "N")},
                {"phase", s_type("number")},
                {"falling", s_type("boolean")}},
               "the estimator's output (thesis §4.4)");
  s["/truth"] =
      s_object({{"time", time},
                {"base_pos", s_vec3("base position, m, world")},
                {"base_quat", s_object({{"w", s_type("number")},
                                        {"x", s_type("number")},
                                        {"y", s_type("number")},
                                        {"z", s_type("number")}})},
                {"imu_lin_vel", s_vec3("m/s, head frame")},
                {"imu_ang_vel", s_vec3("rad/s, head frame")},
                {"gravity_imu", s_vec3("m/s², head frame")},
                {"force", s_object({{"left", s_type("number")}, {"right", s_type("number")}}, "N")},
                {"support", s_type("integer")},
                {"fallen", s_type("boolean")},
                {"tilt_deg", s_type("number")}},
               "the simulator's ground truth");
  s["/status"] = s_object({{"time", time},
                           {"cycle", s_type("integer")},
                           {"mode", s_type("string")},
                           {"status", s_type("string")},
                           {"loop_overruns", s_type("integer")},
                           {"frames_dropped", s_type("integer")},
                           {"bus_timeouts", s_type("integer")},
                           {"backend_fault", s_type("string")}});
  s["/mode"] = s_object({{"time", time},
                         {"from", {{"type", {"string", "null"}}}},
                         {"to", s_type("string")},
                         {"status", s_type("string")}},
                        "the robot's mode changed");
  nlohmann::json cmd =
      s_object({{"time", time}, {"command", s_type("string")}, {"message", s_type("object")}},
               "a command sent to the robot (its protobuf message as JSON)");
  s["/commands"] = cmd;
  nlohmann::json ep = s_object({{"time", time},
                                {"event", {{"type", "string"}, {"enum", {"start", "end"}}}},
                                {"episode", s_type("integer")}},
                               "an episode marker of a learning run");
  ep["properties"]["reward"] = s_type("number");
  ep["properties"]["steps"] = s_type("integer");
  ep["properties"]["fall"] = s_type("boolean");
  ep["properties"]["speed_cm_s"] = s_type("number");
  s["/episode"] = ep;
  s["/notes"] = s_object({{"time", time}, {"text", s_type("string")}});
  for (auto& [topic, schema] : s) schema = with_schema_id(schema, topic);
  return s;
}

std::map<std::string, nlohmann::json> frame_messages(const wire::StateFrame& f,
                                                     const std::vector<std::string>& joints) {
  std::map<std::string, nlohmann::json> m;
  const double t = f.time();
  nlohmann::json servos = {{"time", t}};
  for (std::size_t i = 0; i < joints.size() && int(i) < f.servos_size(); ++i)
    servos[joints[i]] =
        servo_json(f.servos(int(i)), int(i) < f.targets_rad_size() ? f.targets_rad(int(i)) : 0.0);
  if (f.servos_size() >= int(joints.size())) m["/servos"] = servos;
  m["/imu"] = {{"time", t}, {"gyro", vec(f.gyro())}, {"accel", vec(f.accel())}};
  m["/touch"] = {{"time", t}, {"left", f.touch_left()}, {"right", f.touch_right()}};
  const wire::Estimate& e = f.estimate();
  m["/estimate"] = {{"time", t},
                    {"valid", e.valid()},
                    {"imu",
                     {{"gravity", vec(e.gravity_imu())},
                      {"velocity", vec(e.velocity_imu())},
                      {"angular_velocity", vec(e.angular_velocity_imu())}}},
                    {"model",
                     {{"gravity", vec(e.gravity_km())},
                      {"velocity", vec(e.velocity_km())},
                      {"angular_velocity", vec(e.angular_velocity_km())}}},
                    {"fused",
                     {{"gravity", vec(e.gravity())},
                      {"velocity", vec(e.velocity())},
                      {"angular_velocity", vec(e.angular_velocity())}}},
                    {"force", {{"left", e.force_left()}, {"right", e.force_right()}}},
                    {"phase", e.phase()},
                    {"falling", e.falling()}};
  if (f.has_truth()) {
    const wire::GroundTruth& g = f.truth();
    nlohmann::json q = {{"w", 1.0}, {"x", 0.0}, {"y", 0.0}, {"z", 0.0}};
    if (g.base_quat_size() == 4)
      q = {{"w", g.base_quat(0)},
           {"x", g.base_quat(1)},
           {"y", g.base_quat(2)},
           {"z", g.base_quat(3)}};
    m["/truth"] = {{"time", t},
                   {"base_pos", vec(g.base_pos())},
                   {"base_quat", q},
                   {"imu_lin_vel", vec(g.imu_lin_vel())},
                   {"imu_ang_vel", vec(g.imu_ang_vel())},
                   {"gravity_imu", vec(g.gravity_imu())},
                   {"force", {{"left", g.force_left()}, {"right", g.force_right()}}},
                   {"support", g.support()},
                   {"fallen", g.fallen()},
                   {"tilt_deg", g.tilt_deg()}};
  }
  m["/status"] = {{"time", t},
                  {"cycle", f.cycle()},
                  {"mode", mode_text(f.mode())},
                  {"status", f.status()},
                  {"loop_overruns", f.counters().loop_overruns()},
                  {"frames_dropped", f.counters().frames_dropped()},
                  {"bus_timeouts", f.counters().bus_timeouts()},
                  {"backend_fault", f.counters().backend_fault()}};
  return m;
}

}  // namespace bipedlab::rec
