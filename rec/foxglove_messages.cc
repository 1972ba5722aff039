#include "rec/foxglove_messages.h"

namespace bipedlab::rec {

namespace {

void set_time(google::protobuf::Timestamp* ts, std::uint64_t t_ns) {
  ts->set_seconds(static_cast<std::int64_t>(t_ns / 1000000000u));
  ts->set_nanos(static_cast<std::int32_t>(t_ns % 1000000000u));
}

nlohmann::json time_json(std::uint64_t t_ns) {
  return {{"sec", t_ns / 1000000000u}, {"nsec", t_ns % 1000000000u}};
}

nlohmann::json xyz(const Eigen::Vector3d& v) { return {{"x", v.x()}, {"y", v.y()}, {"z", v.z()}}; }
nlohmann::json xyzw(const Eigen::Quaterniond& q) {
  return {{"x", q.x()}, {"y", q.y()}, {"z", q.z()}, {"w", q.w()}};
}

void set_pose(foxglove::Pose* p, const Eigen::Isometry3d& t) {
  const Eigen::Quaterniond q(t.linear());
  p->mutable_position()->set_x(t.translation().x());
  p->mutable_position()->set_y(t.translation().y());
  p->mutable_position()->set_z(t.translation().z());
  p->mutable_orientation()->set_x(q.x());
  p->mutable_orientation()->set_y(q.y());
  p->mutable_orientation()->set_z(q.z());
  p->mutable_orientation()->set_w(q.w());
}

void set_color(foxglove::Color* c, const Eigen::Vector4d& rgba) {
  c->set_r(rgba[0]);
  c->set_g(rgba[1]);
  c->set_b(rgba[2]);
  c->set_a(rgba[3]);
}

// a shape's primitive size: boxes their extents, cylinders and spheres their diameters
Eigen::Vector3d primitive_size(const LinkShape& s) {
  switch (s.kind) {
    case LinkShape::Kind::kBox:
      return s.size;
    case LinkShape::Kind::kCylinder:
      return Eigen::Vector3d(2 * s.size.x(), 2 * s.size.x(), s.size.y());
    case LinkShape::Kind::kSphere:
      return Eigen::Vector3d::Constant(2 * s.size.x());
  }
  return s.size;
}

void add_shape(foxglove::SceneEntity* e, const LinkShape& s) {
  const Eigen::Vector3d size = primitive_size(s);
  foxglove::Vector3 v;
  v.set_x(size.x());
  v.set_y(size.y());
  v.set_z(size.z());
  if (s.kind == LinkShape::Kind::kBox) {
    auto* c = e->add_cubes();
    set_pose(c->mutable_pose(), s.origin);
    *c->mutable_size() = v;
    set_color(c->mutable_color(), s.rgba);
  } else if (s.kind == LinkShape::Kind::kCylinder) {
    auto* c = e->add_cylinders();
    set_pose(c->mutable_pose(), s.origin);
    *c->mutable_size() = v;
    c->set_bottom_scale(1.0);
    c->set_top_scale(1.0);
    set_color(c->mutable_color(), s.rgba);
  } else {
    auto* c = e->add_spheres();
    set_pose(c->mutable_pose(), s.origin);
    *c->mutable_size() = v;
    set_color(c->mutable_color(), s.rgba);
  }
}

nlohmann::json shape_json(const LinkShape& s, bool cylinder) {
  const Eigen::Quaterniond q(s.origin.linear());
  const Eigen::Vector4d& c = s.rgba;
  nlohmann::json j = {
      {"pose", {{"position", xyz(s.origin.translation())}, {"orientation", xyzw(q)}}},
      {"size", xyz(primitive_size(s))},
      {"color", {{"r", c[0]}, {"g", c[1]}, {"b", c[2]}, {"a", c[3]}}}};
  if (cylinder) {
    j["bottom_scale"] = 1.0;
    j["top_scale"] = 1.0;
  }
  return j;
}

nlohmann::json obj(const nlohmann::json& props) {
  nlohmann::json req = nlohmann::json::array();
  for (auto it = props.begin(); it != props.end(); ++it) req.push_back(it.key());
  return {{"type", "object"}, {"properties", props}, {"required", req}};
}
nlohmann::json num() { return {{"type", "number"}}; }
nlohmann::json vec_schema() { return obj({{"x", num()}, {"y", num()}, {"z", num()}}); }
nlohmann::json time_schema() {
  return obj({{"sec", {{"type", "integer"}}}, {"nsec", {{"type", "integer"}}}});
}

}  // namespace

const std::string& FoxgloveEncoder::transforms_proto(const std::vector<FrameTf>& tfs,
                                                     std::uint64_t t_ns) {
  // the message is reused (protobuf keeps the repeated field's elements)
  while (msg_.transforms_size() > static_cast<int>(tfs.size()))
    msg_.mutable_transforms()->RemoveLast();
  while (msg_.transforms_size() < static_cast<int>(tfs.size())) msg_.add_transforms();
  for (std::size_t i = 0; i < tfs.size(); ++i) {
    foxglove::FrameTransform* t = msg_.mutable_transforms(static_cast<int>(i));
    const FrameTf& f = tfs[i];
    set_time(t->mutable_timestamp(), t_ns);
    t->set_parent_frame_id(*f.parent);
    t->set_child_frame_id(*f.child);
    const Eigen::Vector3d p = f.pose.translation();
    const Eigen::Quaterniond q(f.pose.linear());
    t->mutable_translation()->set_x(p.x());
    t->mutable_translation()->set_y(p.y());
    t->mutable_translation()->set_z(p.z());
    t->mutable_rotation()->set_x(q.x());
    t->mutable_rotation()->set_y(q.y());
    t->mutable_rotation()->set_z(q.z());
    t->mutable_rotation()->set_w(q.w());
  }
  bytes_.clear();
  msg_.SerializeToString(&bytes_);
  return bytes_;
}

nlohmann::json FoxgloveEncoder::transforms_json(const std::vector<FrameTf>& tfs,
                                                std::uint64_t t_ns) {
  nlohmann::json list = nlohmann::json::array();
  for (const FrameTf& f : tfs)
    list.push_back({{"timestamp", time_json(t_ns)},
                    {"parent_frame_id", *f.parent},
                    {"child_frame_id", *f.child},
                    {"translation", xyz(f.pose.translation())},
                    {"rotation", xyzw(Eigen::Quaterniond(f.pose.linear()))}});
  return {{"transforms", list}};
}

foxglove::SceneUpdate scene_update(const RobotTree& tree, std::uint64_t t_ns) {
  foxglove::SceneUpdate u;
  for (const TreeLink& l : tree.links) {
    if (l.shapes.empty()) continue;
    foxglove::SceneEntity* e = u.add_entities();
    set_time(e->mutable_timestamp(), t_ns);
    e->set_frame_id(l.name);
    e->set_id(l.name);
    e->set_frame_locked(true);
    for (const LinkShape& s : l.shapes) add_shape(e, s);
  }
  return u;
}

nlohmann::json scene_json(const RobotTree& tree, std::uint64_t t_ns) {
  nlohmann::json entities = nlohmann::json::array();
  for (const TreeLink& l : tree.links) {
    if (l.shapes.empty()) continue;
    nlohmann::json cubes = nlohmann::json::array(), cyl = nlohmann::json::array(),
                   spheres = nlohmann::json::array();
    for (const LinkShape& s : l.shapes) {
      if (s.kind == LinkShape::Kind::kBox) cubes.push_back(shape_json(s, false));
      if (s.kind == LinkShape::Kind::kCylinder) cyl.push_back(shape_json(s, true));
      if (s.kind == LinkShape::Kind::kSphere) spheres.push_back(shape_json(s, false));
    }
    entities.push_back({{"timestamp", time_json(t_ns)},
                        {"frame_id", l.name},
                        {"id", l.name},
                        {"lifetime", {{"sec", 0}, {"nsec", 0}}},
                        {"frame_locked", true},
                        {"cubes", cubes},
                        {"cylinders", cyl},
                        {"spheres", spheres}});
  }
  return {{"entities", entities}};
}

nlohmann::json transforms_json_schema() {
  nlohmann::json tf =
      obj({{"timestamp", time_schema()},
           {"parent_frame_id", {{"type", "string"}}},
           {"child_frame_id", {{"type", "string"}}},
           {"translation", vec_schema()},
           {"rotation", obj({{"x", num()}, {"y", num()}, {"z", num()}, {"w", num()}})}});
  nlohmann::json s = obj({{"transforms", {{"type", "array"}, {"items", tf}}}});
  s["$schema"] = "https://json-schema.org/draft/2020-12/schema";
  s["title"] = "foxglove.FrameTransforms";
  return s;
}

nlohmann::json scene_json_schema() {
  const nlohmann::json prim = {{"type", "array"}, {"items", {{"type", "object"}}}};
  nlohmann::json e = obj({{"timestamp", time_schema()},
                          {"frame_id", {{"type", "string"}}},
                          {"id", {{"type", "string"}}},
                          {"lifetime", time_schema()},
                          {"frame_locked", {{"type", "boolean"}}},
                          {"cubes", prim},
                          {"cylinders", prim},
                          {"spheres", prim}});
  nlohmann::json s = obj({{"entities", {{"type", "array"}, {"items", e}}}});
  s["$schema"] = "https://json-schema.org/draft/2020-12/schema";
  s["title"] = "foxglove.SceneUpdate";
  return s;
}

}  // namespace bipedlab::rec
