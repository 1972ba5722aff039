#include "sim/robot_tree_mjcf.h"

#include <map>

#include "core/ax12.h"
#include "core/config.h"

namespace bipedlab::sim {

namespace {

Eigen::Isometry3d pose(const mjtNum* pos, const mjtNum* quat) {
  Eigen::Isometry3d t = Eigen::Isometry3d::Identity();
  t.translation() = Eigen::Vector3d(pos[0], pos[1], pos[2]);
  t.linear() =
      Eigen::Quaterniond(quat[0], quat[1], quat[2], quat[3]).normalized().toRotationMatrix();
  return t;
}

std::string name_of(const mjModel* m, mjtObj type, int id) {
  const char* n = mj_id2name(m, type, id);
  return n ? n : "";
}

// the body's mass and inertia about its centre of mass, in the body's axes
void inertial(const mjModel* m, int b, TreeLink& l) {
  l.mass = m->body_mass[b];
  l.com = Eigen::Vector3d(m->body_ipos[3 * b], m->body_ipos[3 * b + 1], m->body_ipos[3 * b + 2]);
  const mjtNum* iq = m->body_iquat + 4 * b;
  const Eigen::Matrix3d r =
      Eigen::Quaterniond(iq[0], iq[1], iq[2], iq[3]).normalized().toRotationMatrix();
  const Eigen::Vector3d d(m->body_inertia[3 * b], m->body_inertia[3 * b + 1],
                          m->body_inertia[3 * b + 2]);
  l.inertia = r * d.asDiagonal() * r.transpose();
}

// the body's geoms that URDF can say: boxes, capsules and cylinders (as cylinders), spheres
void shapes(const mjModel* m, int b, TreeLink& l) {
  for (int g = 0; g < m->ngeom; ++g) {
    if (m->geom_bodyid[g] != b) continue;
    LinkShape s;
    const mjtNum* sz = m->geom_size + 3 * g;
    switch (m->geom_type[g]) {
      case mjGEOM_BOX:
        s.kind = LinkShape::Kind::kBox;
        s.size = 2.0 * Eigen::Vector3d(sz[0], sz[1], sz[2]);
        break;
      case mjGEOM_CAPSULE:  // the whole capsule's length
        s.kind = LinkShape::Kind::kCylinder;
        s.size = Eigen::Vector3d(sz[0], 2.0 * (sz[1] + sz[0]), 0.0);
        break;
      case mjGEOM_CYLINDER:
        s.kind = LinkShape::Kind::kCylinder;
        s.size = Eigen::Vector3d(sz[0], 2.0 * sz[1], 0.0);
        break;
      case mjGEOM_SPHERE:
        s.kind = LinkShape::Kind::kSphere;
        s.size = Eigen::Vector3d(sz[0], 0.0, 0.0);
        break;
      default:
        continue;
    }
    s.origin = pose(m->geom_pos + 3 * g, m->geom_quat + 4 * g);
    const float* c =
        m->geom_matid[g] >= 0 ? m->mat_rgba + 4 * m->geom_matid[g] : m->geom_rgba + 4 * g;
    s.rgba = Eigen::Vector4d(c[0], c[1], c[2], c[3]);
    s.collides = m->geom_contype[g] != 0 || m->geom_conaffinity[g] != 0;
    l.shapes.push_back(s);
  }
}

// the hinge of body b: its thesis index, axis, range and the actuator's torque limit
void hinge(const RobotModel& model, const std::map<int, int>& joint_of, int b, TreeLink& l) {
  const mjModel* m = model.model();
  const int j = m->body_jntadr[b];
  const auto it = joint_of.find(j);
  if (m->jnt_type[j] != mjJNT_HINGE || it == joint_of.end())
    throw ConfigError(model.path() + ": body " + l.name +
                      " moves by a joint the robot description does not have");
  const mjtNum* p = m->jnt_pos + 3 * j;
  if (std::abs(p[0]) + std::abs(p[1]) + std::abs(p[2]) > 1e-12)
    throw ConfigError(model.path() + ": joint " + name_of(m, mjOBJ_JOINT, j) +
                      " is not at its body's origin");
  l.joint = it->second;
  l.joint_name = name_of(m, mjOBJ_JOINT, j);
  l.axis = Eigen::Vector3d(m->jnt_axis[3 * j], m->jnt_axis[3 * j + 1], m->jnt_axis[3 * j + 2]);
  l.lower = m->jnt_range[2 * j];
  l.upper = m->jnt_range[2 * j + 1];
  l.effort = m->actuator_ctrlrange[2 * model.actuator(l.joint) + 1];
  l.velocity = ax12::speed_rad_s_from_raw(1023);  // the AX-12+'s fastest
}

TreeLink site_link(const mjModel* m, int site, const std::map<int, int>& link_of) {
  TreeLink l;
  l.name = name_of(m, mjOBJ_SITE, site);
  l.joint_name = l.name + "_frame";
  l.parent = link_of.at(m->site_bodyid[site]);
  l.origin = pose(m->site_pos + 3 * site, m->site_quat + 4 * site);
  return l;
}

}  // namespace

RobotTree robot_tree(const RobotModel& model) {
  const mjModel* m = model.model();
  RobotTree tree;
  tree.name = m->names[0] ? std::string(m->names) : "robot";  // the MJCF model's name
  std::map<int, int> joint_of, link_of;  // mj joint → thesis index, mj body → link index
  for (int j = 0; j < kNumJoints; ++j) joint_of[model.jnt_id(j)] = j;
  const int root = model.torso_body();
  for (int b = root; b < m->nbody; ++b) {
    if (b != root && !link_of.count(m->body_parentid[b])) continue;  // not under the torso
    TreeLink l;
    l.name = name_of(m, mjOBJ_BODY, b);
    if (b != root) {
      l.parent = link_of.at(m->body_parentid[b]);
      l.origin = pose(m->body_pos + 3 * b, m->body_quat + 4 * b);
      if (m->body_jntnum[b] > 1)
        throw ConfigError(model.path() + ": body " + l.name + " has more than one joint");
      if (m->body_jntnum[b] == 1)
        hinge(model, joint_of, b, l);
      else
        l.joint_name = l.name + "_fixed";
    }
    inertial(m, b, l);
    shapes(m, b, l);
    link_of[b] = static_cast<int>(tree.links.size());
    tree.links.push_back(l);
  }
  for (int site : {model.imu_site(), model.sole_site(Side::kLeft), model.sole_site(Side::kRight)})
    tree.links.push_back(site_link(m, site, link_of));
  return tree;
}

}  // namespace bipedlab::sim
