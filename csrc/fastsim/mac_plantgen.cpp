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
#include <pinocchio/autodiff/casadi.hpp>
#include <pinocchio/algorithm/aba.hpp>
#include <pinocchio/algorithm/frames.hpp>
#include <pinocchio/algorithm/kinematics.hpp>
#include <pinocchio/multibody.hpp>

#include "plant_model.hpp"

#include <cstdio>
#include <cstring>
#include <fstream>
#include <iterator>
#include <vector>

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
    if (kind > 2) throw std::runtime_error("mac_plantgen: free arms only (plants 0-2)");
    using SX = casadi::SX;
    const std::string prefix = argv[3];
    casadi::CodeGenerator gen(argv[2], casadi::Dict{{"with_header", false}});
    for (int a = 0; a < narms; ++a) {
      pinocchio::Model model;
      mac_fastsim::read_links(r, model);
      const int fparent = r.integer();
      const pinocchio::SE3 F = r.se3(), world = r.se3();
      const pinocchio::FrameIndex frame =
          model.addFrame(pinocchio::Frame("mac_tool", (pinocchio::JointIndex)fparent, F, pinocchio::OP_FRAME));
      typedef pinocchio::ModelTpl<SX> ModelSX;
      ModelSX ms = model.cast<SX>();
      const int nv = model.nv, nj = model.njoints - 1;
      const SX q = SX::sym("q", nv), v = SX::sym("v", nv), tau = SX::sym("tau", nv), pi = SX::sym("pi", 10 * nj);
      for (int j = 1; j <= nj; ++j) {
        // a parameter that is zero in the configuration is a structural zero (a centre of mass
        // on an axis, a diagonal inertia): a constant, so CasADi drops the terms it multiplies
        const Eigen::Matrix<double, 10, 1> given = model.inertias[j].toDynamicParameters();
        Eigen::Matrix<SX, 10, 1> p;
        for (int k = 0; k < 10; ++k) p[k] = given[k] == 0.0 ? SX(0.0) : pi(10 * (j - 1) + k);
        ms.inertias[j] = pinocchio::InertiaTpl<SX>::FromDynamicParameters(p);
      }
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
