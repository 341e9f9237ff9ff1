// mac_plantgen: writes the C of Pinocchio's articulated-body algorithm (aba) for each free arm
// of a compiled-loop configuration (mac.harness.fastsim._plant_config), through CasADi's code
// generator: Pinocchio's own templates evaluated on casadi::SX, so the plant's forward dynamics
// stay Pinocchio's algorithm (not mac's model), unrolled for one arm's joint structure.
//
// The links' inertias are inputs (each link's ten dynamic parameters, Pinocchio's
// Inertia::toDynamicParameters order), so one generated function serves every sample of a
// campaign; the structure (joint types, placements, armature, gravity) is fixed in the code.
//
//   mac_plantgen CFG OUT.c PREFIX   (CFG: the configuration as raw float64)
//
// writes per arm a, in CasADi's calling convention (arg, res, iw, w, mem; PREFIX_..._work for
// the work sizes):
//   PREFIX_aba<a>(q[nv], v[nv], tau[nv], pi[10 nv]) -> ddq[nv]
//   PREFIX_tool<a>(q[nv], v[nv]) -> [p (3), R (9, row-major), v (3), w (3)]: the tool frame's
//     pose in the world and its velocity in world axes (forwardKinematics,
//     updateFramePlacements, getFrameVelocity LOCAL_WORLD_ALIGNED, then the arm's base
//     placement), the loop's Arm::measure.
//
// For a rigid or flexible closed chain (plants 3, 4: the arms and the object's free flyer as one
// model, mac.harness.plants.ClosedChainPlant) one function, the terms of the KKT system that
// pinocchio::constraintDynamics solves, with the same algorithms on the same model (the loop
// solves it, Chain::accel; the Baumgarte gains and the solve stay out of the generated code):
//   PREFIX_chain(q[nq], v[nv], pi[10 njoints]) -> M (nv x nv, crba, both triangles),
//     nle (nv, nonLinearEffects), J (m x nv, getConstraintsJacobian of the CONTACT_6D LOCAL
//     grasps), drift (m: constraintDynamics' -a1 + a2, the grasps' relative acceleration at
//     zero ddq, in frame c1), verr (m: the velocity error v1 - c1Mc2 v2), c1Mc2 (12 per grasp:
//     R row-major, p), m = 6 grasps; matrices column-major.
#include <pinocchio/autodiff/casadi.hpp>
#include <pinocchio/algorithm/aba.hpp>
#include <pinocchio/algorithm/constrained-dynamics.hpp>
#include <pinocchio/algorithm/crba.hpp>
#include <pinocchio/algorithm/frames.hpp>
#include <pinocchio/algorithm/jacobian.hpp>
#include <pinocchio/algorithm/kinematics.hpp>
#include <pinocchio/algorithm/rnea.hpp>
#include <pinocchio/multibody.hpp>

#include "plant_model.hpp"

#include <cstdio>
#include <cstring>
#include <fstream>
#include <iterator>
#include <vector>

namespace {

using SX = casadi::SX;
typedef pinocchio::ModelTpl<SX> ModelSX;

// `model` on casadi::SX with its links' inertias the symbols pi (10 per joint, Pinocchio's
// toDynamicParameters order); a parameter that is zero in the configuration is a structural
// zero (a centre of mass on an axis, a diagonal inertia): a constant, so CasADi drops the terms
// it multiplies
ModelSX symbolic(const pinocchio::Model& model, const SX& pi) {
  ModelSX ms = model.cast<SX>();
  for (int j = 1; j < model.njoints; ++j) {
    const Eigen::Matrix<double, 10, 1> given = model.inertias[j].toDynamicParameters();
    Eigen::Matrix<SX, 10, 1> p;
    for (int k = 0; k < 10; ++k) p[k] = given[k] == 0.0 ? SX(0.0) : pi(10 * (j - 1) + k);
    ms.inertias[j] = pinocchio::InertiaTpl<SX>::FromDynamicParameters(p);
  }
  return ms;
}

// Plants 3, 4: the chain's KKT terms (the header's PREFIX_chain)
::casadi::Function chain_function(mac_fastsim::Reader& r, const std::string& name) {
  using namespace pinocchio;
  Model model;
  mac_fastsim::read_links(r, model);
  int nth = 0, planar = 0;
  const std::vector<mac_fastsim::Grasp> grasps = mac_fastsim::read_grasps(r, nth, planar);
  const int nq = model.nq, nv = model.nv, nj = model.njoints - 1, m = 6 * (int)grasps.size();
  const SX q = SX::sym("q", nq), v = SX::sym("v", nv), pi = SX::sym("pi", 10 * nj);
  ModelSX ms = symbolic(model, pi);
  Eigen::Matrix<SX, Eigen::Dynamic, 1> qe(nq), ve(nv), ze(nv);
  for (int i = 0; i < nq; ++i) qe[i] = q(i);
  for (int i = 0; i < nv; ++i) { ve[i] = v(i); ze[i] = SX(0.0); }
  DataTpl<SX> ds(ms);
  crba(ms, ds, qe, Convention::WORLD);  // the upper triangle (armature included)
  SX M = SX::zeros(nv, nv), nle = SX::zeros(nv, 1);
  for (int i = 0; i < nv; ++i)
    for (int j = i; j < nv; ++j) M(i, j) = M(j, i) = ds.M(i, j);
  nonLinearEffects(ms, ds, qe, ve);
  for (int i = 0; i < nv; ++i) nle(i) = ds.nle[i];
  // the grasps as constraintDynamics sees them: calc (oMc1, oMc2, c1Mc2), then the Jacobian on
  // computeJointJacobians' data.J
  std::vector<RigidConstraintModelTpl<SX>> cms;
  std::vector<RigidConstraintDataTpl<SX>> cds;
  for (const auto& g : grasps) {
    cms.push_back(RigidConstraintModel(CONTACT_6D, model, (JointIndex)g.j1, g.P1, (JointIndex)g.j2, g.P2, LOCAL)
                      .cast<SX>());
    cds.push_back(cms.back().createData());
  }
  computeJointJacobians(ms, ds, qe);
  Eigen::Matrix<SX, Eigen::Dynamic, Eigen::Dynamic> Je = Eigen::Matrix<SX, Eigen::Dynamic, Eigen::Dynamic>::Zero(m, nv);
  for (size_t k = 0; k < cms.size(); ++k) cms[k].calc(ms, ds, cds[k]);
  getConstraintsJacobian(ms, ds, cms, cds, Je);
  SX J = SX::zeros(m, nv), drift = SX::zeros(m, 1), verr = SX::zeros(m, 1), rel = SX::zeros(12 * (int)cms.size(), 1);
  for (int i = 0; i < m; ++i)
    for (int j = 0; j < nv; ++j) J(i, j) = Je(i, j);
  // the velocities and the accelerations at zero ddq in the world (constraintDynamics' ov, oa:
  // the same spatial quantities as forwardKinematics' local ones moved by oMi)
  forwardKinematics(ms, ds, qe, ve, ze);
  for (size_t k = 0; k < cms.size(); ++k) {
    const auto& cm = cms[k];
    const auto& cd = cds[k];
    const MotionTpl<SX> ov1 = ds.oMi[cm.joint1_id].act(ds.v[cm.joint1_id]);
    const MotionTpl<SX> oa1 = ds.oMi[cm.joint1_id].act(ds.a[cm.joint1_id]);
    const MotionTpl<SX> ov2 = ds.oMi[cm.joint2_id].act(ds.v[cm.joint2_id]);
    const MotionTpl<SX> oa2 = ds.oMi[cm.joint2_id].act(ds.a[cm.joint2_id]);
    // constraintDynamics, CONTACT_6D in LOCAL: the velocity error and the drift -a1 + a2
    const MotionTpl<SX> vc1 = cd.oMc1.actInv(ov1), vc2 = cd.oMc2.actInv(ov2);
    const MotionTpl<SX> vc2_in_1 = cd.c1Mc2.act(vc2);
    const MotionTpl<SX> ve_ = vc1 - vc2_in_1;
    const MotionTpl<SX> a1 = cd.oMc1.actInv(oa1) + ve_.cross(vc2_in_1);
    const MotionTpl<SX> a2 = cd.oMc1.actInv(oa2);
    const Eigen::Matrix<SX, 6, 1> d = (a2 - a1).toVector(), e = ve_.toVector();
    for (int i = 0; i < 6; ++i) { drift(6 * (int)k + i) = d[i]; verr(6 * (int)k + i) = e[i]; }
    for (int i = 0; i < 3; ++i) {
      for (int j = 0; j < 3; ++j) rel(12 * (int)k + 3 * i + j) = cd.c1Mc2.rotation()(i, j);
      rel(12 * (int)k + 9 + i) = cd.c1Mc2.translation()[i];
    }
  }
  (void)planar;
  (void)nth;
  return ::casadi::Function(name, {q, v, pi}, {M, nle, J, drift, verr, rel}, ::casadi::Dict{{"cse", true}});
}

}  // namespace

int main(int argc, char** argv) {
  if (argc != 4) {
    std::fprintf(stderr, "usage: mac_plantgen CFG OUT.c PREFIX\n");
    return 2;
  }
  try {
    std::ifstream f(argv[1], std::ios::binary);
    const std::vector<char> bytes((std::istreambuf_iterator<char>(f)), std::istreambuf_iterator<char>());
    std::vector<double> cfg(bytes.size() / sizeof(double));
    std::memcpy(cfg.data(), bytes.data(), cfg.size() * sizeof(double));
    mac_fastsim::Reader r{cfg.data(), cfg.data() + cfg.size()};
    const int narms = r.integer(), kind = r.integer();
    r.integer();  // electrical
    r.integer();  // orientation
    if (kind > 4) throw std::runtime_error("mac_plantgen: free arms and closed chains only (plants 0-4)");
    const std::string prefix = argv[3];
    casadi::CodeGenerator gen(argv[2], casadi::Dict{{"with_header", false}});
    if (kind >= 3) {
      gen.add(chain_function(r, prefix + "_chain"));
      gen.generate();
      return 0;
    }
    for (int a = 0; a < narms; ++a) {
      pinocchio::Model model;
      mac_fastsim::read_links(r, model);
      const int fparent = r.integer();
      const pinocchio::SE3 F = r.se3(), world = r.se3();
      const pinocchio::FrameIndex frame =
          model.addFrame(pinocchio::Frame("mac_tool", (pinocchio::JointIndex)fparent, F, pinocchio::OP_FRAME));
      const int nv = model.nv, nj = model.njoints - 1;
      const SX q = SX::sym("q", nv), v = SX::sym("v", nv), tau = SX::sym("tau", nv), pi = SX::sym("pi", 10 * nj);
      ModelSX ms = symbolic(model, pi);
      // the configuration as the loop's Arm::set builds it: cos, sin of an unbounded angle
      Eigen::Matrix<SX, Eigen::Dynamic, 1> pq(model.nq), ve(nv), te(nv);
      for (int j = 1; j <= nj; ++j) {
        const int iq = model.idx_qs[j], iv = model.idx_vs[j];
        if (model.nqs[j] == 2) { pq[iq] = cos(q(iv)); pq[iq + 1] = sin(q(iv)); }
        else pq[iq] = q(iv);
      }
      for (int i = 0; i < nv; ++i) { ve[i] = v(i); te[i] = tau(i); }
      pinocchio::DataTpl<SX> ds(ms);
      pinocchio::aba(ms, ds, pq, ve, te);
      SX ddq = SX::zeros(nv, 1);
      for (int i = 0; i < nv; ++i) ddq(i) = ds.ddq[i];
      casadi::Function fn(prefix + "_aba" + std::to_string(a), {q, v, tau, pi}, {ddq},
                          casadi::Dict{{"cse", true}});
      gen.add(fn);

      pinocchio::DataTpl<SX> dk(ms);
      pinocchio::forwardKinematics(ms, dk, pq, ve);
      pinocchio::updateFramePlacements(ms, dk);
      const pinocchio::SE3Tpl<SX> T = world.cast<SX>() * dk.oMf[frame];
      const pinocchio::MotionTpl<SX> m = pinocchio::getFrameVelocity(ms, dk, frame, pinocchio::LOCAL_WORLD_ALIGNED);
      const Eigen::Matrix<SX, 3, 3> Rw = world.rotation().cast<SX>();
      const Eigen::Matrix<SX, 3, 1> vl = Rw * m.linear(), w = Rw * m.angular();
      SX tool = SX::zeros(18, 1);
      for (int i = 0; i < 3; ++i) {
        tool(i) = T.translation()[i];
        for (int j = 0; j < 3; ++j) tool(3 + 3 * i + j) = T.rotation()(i, j);
        tool(12 + i) = vl[i];
        tool(15 + i) = w[i];
      }
      gen.add(casadi::Function(prefix + "_tool" + std::to_string(a), {q, v}, {tool}, casadi::Dict{{"cse", true}}));
    }
    gen.generate();
    return 0;
  } catch (const std::exception& e) {
    std::fprintf(stderr, "mac_plantgen: %s\n", e.what());
    return 1;
  }
}
