// Pinocchio's timings of the algorithms `heavylift bench` times, on the URDF heavylift exports
// (`heavylift model ROBOT --urdf`, loaded by Pinocchio's Python parser and saved with
// written out joint by joint: the pip wheel ships no urdfdom headers for the C++ parser). Built and run by tools/pinocchio_bench.py; prints one JSON
// object {"NAME": median_ns, ...}. Same method as `heavylift bench`: batches of calls, median of
// the per-call means. Each entry computes what heavylift's function of the same name computes:
//   forward_kinematics  forwardKinematics + updateFramePlacements (heavylift also places the
//                       endpoint, handle and payload frames)
//   jacobians           forwardKinematics + computeJointJacobians + updateFramePlacements +
//                       the endpoint frame Jacobian in the world-aligned and the local frame
//   rnea, gravity_torques (computeGeneralizedGravity), crba (upper triangle, as Pinocchio
//   leaves it; heavylift fills both), forward_dynamics (aba)
#include <chrono>
#include <cstdio>
#include <fstream>
#include <sstream>
#include <vector>
#include <algorithm>
#include <string>

#include <pinocchio/multibody.hpp>
#include <pinocchio/algorithm/kinematics.hpp>
#include <pinocchio/algorithm/frames.hpp>
#include <pinocchio/algorithm/jacobian.hpp>
#include <pinocchio/algorithm/rnea.hpp>
#include <pinocchio/algorithm/crba.hpp>
#include <pinocchio/algorithm/aba.hpp>

namespace pin = pinocchio;

template <class F>
double median_ns(F f, int samples, int batch) {
  for (int i = 0; i < batch; ++i) f();
  std::vector<double> v;
  for (int s = 0; s < samples; ++s) {
    auto t0 = std::chrono::steady_clock::now();
    for (int i = 0; i < batch; ++i) f();
    auto t1 = std::chrono::steady_clock::now();
    v.push_back(std::chrono::duration<double, std::nano>(t1 - t0).count() / batch);
  }
  std::nth_element(v.begin(), v.begin() + v.size() / 2, v.end());
  return v[v.size() / 2];
}

int main(int argc, char** argv) {
  if (argc < 2) {
    std::fprintf(stderr, "usage: pinocchio_bench CHAIN.txt [samples batch]\n");
    return 2;
  }
  int samples = argc > 2 ? std::atoi(argv[2]) : 201;
  int batch = argc > 3 ? std::atoi(argv[3]) : 500;
  // The chain as Pinocchio's URDF parser built it (written by pinocchio_bench.py): per joint
  // "kind parent R(9, row-major) t(3) mass com(3) I(6: xx xy yy xz yz zz) lower upper", then
  // the endpoint frame "parent R(9) t(3)".
  std::ifstream in(argv[1]);
  pin::Model model;
  int njoints;
  in >> njoints;
  std::vector<double> lower(njoints), upper(njoints);
  auto read_se3 = [&] {
    Eigen::Matrix3d R;
    Eigen::Vector3d t;
    for (int r = 0; r < 3; ++r)
      for (int c = 0; c < 3; ++c) in >> R(r, c);
    in >> t[0] >> t[1] >> t[2];
    return pin::SE3(R, t);
  };
  for (int j = 0; j < njoints; ++j) {
    std::string kind;
    int parent;
    in >> kind >> parent;
    pin::SE3 placement = read_se3();
    double mass;
    Eigen::Vector3d com;
    double I[6];
    in >> mass >> com[0] >> com[1] >> com[2];
    for (double& x : I) in >> x;
    in >> lower[j] >> upper[j];
    pin::JointIndex id;
    std::string name = "j" + std::to_string(j + 1);
    if (kind == "RZ") id = model.addJoint(parent, pin::JointModelRZ(), placement, name);
    else id = model.addJoint(parent, pin::JointModelPZ(), placement, name);
    model.appendBodyToJoint(id, pin::Inertia(mass, com, pin::Symmetric3(I[0], I[1], I[2], I[3], I[4], I[5])));
  }
  int fparent;
  in >> fparent;
  pin::SE3 fplacement = read_se3();
  model.addFrame(pin::Frame("endpoint", fparent, 0, fplacement, pin::OP_FRAME));
  pin::Data data(model);
  const auto fid = model.getFrameId("endpoint");
  // The configuration heavylift bench uses: lower + (upper - lower)(0.35 + 0.05 i).
  Eigen::VectorXd q(model.nq), v(model.nv), a(model.nv), tau(model.nv);
  for (int i = 0; i < model.nq; ++i) {
    double lo = lower[i], hi = upper[i];
    q[i] = lo + (hi - lo) * (0.35 + 0.05 * i);
    v[i] = 0.1 - 0.05 * i;
    a[i] = 0.3 * (i - 1.5);
    tau[i] = 10.0 * (i - 2.0);
  }
  pin::Data::Matrix6x J1(6, model.nv), J2(6, model.nv);
  J1.setZero();
  J2.setZero();
  std::printf("{\"forward_kinematics\": %.2f", median_ns([&] {
    pin::forwardKinematics(model, data, q);
    pin::updateFramePlacements(model, data);
  }, samples, batch));
  std::printf(", \"jacobians\": %.2f", median_ns([&] {
    pin::computeJointJacobians(model, data, q);
    pin::updateFramePlacements(model, data);
    pin::getFrameJacobian(model, data, fid, pin::LOCAL_WORLD_ALIGNED, J1);
    pin::getFrameJacobian(model, data, fid, pin::LOCAL, J2);
  }, samples, batch));
  std::printf(", \"rnea\": %.2f", median_ns([&] { pin::rnea(model, data, q, v, a); }, samples, batch));
  std::printf(", \"gravity_torques\": %.2f",
              median_ns([&] { pin::computeGeneralizedGravity(model, data, q); }, samples, batch));
  std::printf(", \"crba\": %.2f", median_ns([&] { pin::crba(model, data, q); }, samples, batch));
  std::printf(", \"forward_dynamics\": %.2f",
              median_ns([&] { pin::aba(model, data, q, v, tau); }, samples, batch));
  // The chain's check: its gravity torques and mass matrix diagonal at the bench configuration.
  pin::computeGeneralizedGravity(model, data, q);
  std::printf(", \"check_q\": [");
  for (int i = 0; i < model.nq; ++i) std::printf("%s%.17g", i ? ", " : "", q[i]);
  std::printf("], \"check_gravity\": [");
  for (int i = 0; i < model.nv; ++i) std::printf("%s%.17g", i ? ", " : "", data.g[i]);
  pin::crba(model, data, q);
  std::printf("], \"check_mass_diagonal\": [");
  for (int i = 0; i < model.nv; ++i) std::printf("%s%.17g", i ? ", " : "", data.M(i, i));
  std::printf("]}\n");
  return 0;
}
