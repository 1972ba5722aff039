#include "core/urdf.h"

#include <cmath>
#include <cstdio>
#include <sstream>

namespace bipedlab {

namespace {

std::string num(double v) {
  if (std::abs(v) < 1e-15) return "0";
  char b[32];
  std::snprintf(b, sizeof b, "%.9g", v);
  return b;
}

std::string xml_escape(const std::string& s) {
  std::string o;
  for (char c : s) {
    switch (c) {
      case '&':
        o += "&amp;";
        break;
      case '<':
        o += "&lt;";
        break;
      case '>':
        o += "&gt;";
        break;
      case '"':
        o += "&quot;";
        break;
      default:
        o += c;
    }
  }
  return o;
}

std::string vec(const Eigen::Vector3d& v) {
  return num(v.x()) + " " + num(v.y()) + " " + num(v.z());
}

std::string origin(const Eigen::Isometry3d& t) {
  return "<origin xyz=\"" + vec(t.translation()) + "\" rpy=\"" + vec(urdf_rpy(t.linear())) + "\"/>";
}

std::string geometry(const LinkShape& s) {
  switch (s.kind) {
    case LinkShape::Kind::kBox:
      return "<box size=\"" + vec(s.size) + "\"/>";
    case LinkShape::Kind::kCylinder:
      return "<cylinder radius=\"" + num(s.size.x()) + "\" length=\"" + num(s.size.y()) + "\"/>";
    case LinkShape::Kind::kSphere:
      return "<sphere radius=\"" + num(s.size.x()) + "\"/>";
  }
  return "";
}

void inertial(std::ostringstream& o, const TreeLink& l) {
  if (l.mass <= 0.0) return;
  const Eigen::Matrix3d& i = l.inertia;
  o << "    <inertial>\n      <origin xyz=\"" << vec(l.com) << "\" rpy=\"0 0 0\"/>\n"
    << "      <mass value=\"" << num(l.mass) << "\"/>\n"
    << "      <inertia ixx=\"" << num(i(0, 0)) << "\" ixy=\"" << num(i(0, 1)) << "\" ixz=\""
    << num(i(0, 2)) << "\" iyy=\"" << num(i(1, 1)) << "\" iyz=\"" << num(i(1, 2)) << "\" izz=\""
    << num(i(2, 2)) << "\"/>\n    </inertial>\n";
}

void shapes(std::ostringstream& o, const TreeLink& l) {
  for (std::size_t k = 0; k < l.shapes.size(); ++k) {
    const LinkShape& s = l.shapes[k];
    const std::string g =
        "      " + origin(s.origin) + "\n      <geometry>" + geometry(s) + "</geometry>\n";
    const Eigen::Vector4d& c = s.rgba;
    o << "    <visual>\n"
      << g << "      <material name=\"" << xml_escape(l.name) << "_" << k << "\"><color rgba=\""
      << num(c[0]) << " " << num(c[1]) << " " << num(c[2]) << " " << num(c[3])
      << "\"/></material>\n    </visual>\n";
    if (s.collides) o << "    <collision>\n" << g << "    </collision>\n";
  }
}

void joint(std::ostringstream& o, const RobotTree& tree, const TreeLink& l) {
  const bool hinge = l.joint >= 0;
  o << "  <joint name=\"" << xml_escape(l.joint_name) << "\" type=\""
    << (hinge ? "revolute" : "fixed") << "\">\n"
    << "    <parent link=\"" << xml_escape(tree.links[static_cast<std::size_t>(l.parent)].name)
    << "\"/>\n    <child link=\"" << xml_escape(l.name) << "\"/>\n    " << origin(l.origin) << "\n";
  if (hinge)
    o << "    <axis xyz=\"" << vec(l.axis.normalized()) << "\"/>\n    <limit lower=\""
      << num(l.lower) << "\" upper=\"" << num(l.upper) << "\" effort=\"" << num(l.effort)
      << "\" velocity=\"" << num(l.velocity) << "\"/>\n";
  o << "  </joint>\n";
}

}  // namespace

Eigen::Vector3d urdf_rpy(const Eigen::Matrix3d& r) {
  const Eigen::Vector3d ypr = r.eulerAngles(2, 1, 0);  // R = Rz(ypr0) Ry(ypr1) Rx(ypr2)
  return Eigen::Vector3d(ypr[2], ypr[1], ypr[0]);
}

std::string write_urdf(const RobotTree& tree, const std::string& source) {
  std::ostringstream o;
  o << "<?xml version=\"1.0\"?>\n<!-- " << xml_escape(tree.name) << ", written by bipedlab from "
    << xml_escape(source) << "; link frames are the MJCF's bodies (and sites), x forward, y "
    << "left, z up, every joint angle 0 standing straight -->\n"
    << "<robot name=\"" << xml_escape(tree.name) << "\">\n";
  for (const TreeLink& l : tree.links) {
    o << "  <link name=\"" << xml_escape(l.name) << "\">\n";
    inertial(o, l);
    shapes(o, l);
    o << "  </link>\n";
  }
  for (const TreeLink& l : tree.links)
    if (l.parent >= 0) joint(o, tree, l);
  o << "</robot>\n";
  return o.str();
}

}  // namespace bipedlab
