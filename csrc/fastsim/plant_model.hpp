// The plant's Pinocchio model as mac.harness.fastsim._plant_config hands it over, joint by
// joint (shared by the compiled loop, mac_fastsim.cpp, and the generator of its compiled
// dynamics, mac_plantgen.cpp, so that both build the same model from the same numbers).
#pragma once

#include <pinocchio/multibody.hpp>

#include <stdexcept>
#include <string>
#include <vector>

namespace mac_fastsim {

struct Reader {
  const double* p;
  const double* end;
  double next() {
    if (p >= end) throw std::runtime_error("fastsim: configuration too short");
    return *p++;
  }
  int integer() { return (int)next(); }
  Eigen::Vector3d v3() { double a = next(), b = next(), c = next(); return Eigen::Vector3d(a, b, c); }
  Eigen::Matrix3d m3() {
    Eigen::Matrix3d R;
    for (int i = 0; i < 3; ++i)
      for (int j = 0; j < 3; ++j) R(i, j) = next();
    return R;
  }
  pinocchio::SE3 se3() { Eigen::Matrix3d R = m3(); Eigen::Vector3d t = v3(); return pinocchio::SE3(R, t); }
};

// The joint count, then per joint: code (_JOINT_CODES), parent, axis, placement, mass, lever,
// rotational inertia; then the armature (nv) and gravity (3).
inline void read_links(Reader& r, pinocchio::Model& model) {
  using namespace pinocchio;
  const int nj = r.integer();
  for (int k = 0; k < nj; ++k) {
    const int code = r.integer(), parent = r.integer();
    const Eigen::Vector3d axis = r.v3();
    const SE3 M = r.se3();
    const double mass = r.next();
    const Eigen::Vector3d lever = r.v3();
    const Eigen::Matrix3d I = r.m3();
    const std::string name = "j" + std::to_string(k + 1);
    const JointIndex p = (JointIndex)parent;
    JointIndex id;
    switch (code) {
      case 0: id = model.addJoint(p, JointModelRX(), M, name); break;
      case 1: id = model.addJoint(p, JointModelRY(), M, name); break;
      case 2: id = model.addJoint(p, JointModelRZ(), M, name); break;
      case 3: id = model.addJoint(p, JointModelRevoluteUnaligned(axis), M, name); break;
      case 4: id = model.addJoint(p, JointModelRUBX(), M, name); break;
      case 5: id = model.addJoint(p, JointModelRUBY(), M, name); break;
      case 6: id = model.addJoint(p, JointModelRUBZ(), M, name); break;
      case 7: id = model.addJoint(p, JointModelRevoluteUnboundedUnaligned(axis), M, name); break;
      case 8: id = model.addJoint(p, JointModelPX(), M, name); break;
      case 9: id = model.addJoint(p, JointModelPY(), M, name); break;
      case 10: id = model.addJoint(p, JointModelPZ(), M, name); break;
      case 11: id = model.addJoint(p, JointModelPrismaticUnaligned(axis), M, name); break;
      case 12: id = model.addJoint(p, JointModelFreeFlyer(), M, name); break;
      default: throw std::runtime_error("fastsim: joint code " + std::to_string(code));
    }
    model.appendBodyToJoint(id, Inertia(mass, lever, I), SE3::Identity());
    model.inertias[id] = Inertia(mass, lever, I);  // exactly the plant's values (no m c / m round-off)
  }
  Eigen::VectorXd arm(model.nv);
  for (int i = 0; i < model.nv; ++i) arm[i] = r.next();
  model.armature = arm;
  model.gravity = Motion(r.v3(), Eigen::Vector3d::Zero());
}

// A closed chain's grasp (mac.harness.fastsim._chain_config): a CONTACT_6D constraint in LOCAL
// between joint j1 at placement P1 (the arm's tip) and joint j2 at P2 (the object's grasp),
// with its Baumgarte gains.
struct Grasp {
  int j1 = 0, j2 = 0;
  pinocchio::SE3 P1, P2;
  double kp = 0.0, kd = 0.0;
};

// After read_links: the arms' joint count, planar (0/1), the grasps' count, per grasp j1, P1,
// j2, P2, kp, kd.
inline std::vector<Grasp> read_grasps(Reader& r, int& nth, int& planar) {
  nth = r.integer();
  planar = r.integer();
  std::vector<Grasp> out((size_t)r.integer());
  for (Grasp& g : out) {
    g.j1 = r.integer();
    g.P1 = r.se3();
    g.j2 = r.integer();
    g.P2 = r.se3();
    g.kp = r.next();
    g.kd = r.next();
  }
  return out;
}

}  // namespace mac_fastsim
