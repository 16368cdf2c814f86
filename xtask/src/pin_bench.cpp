// Built by `cargo xtask crosscheck --bench`. The model comes on stdin as Pinocchio's own URDF parser built it (dumped by its Python
// bindings): per joint "J <kind> ax ay az  px py pz  r00 r01 ... r22" (kind RZ, RX, RY or
// U for an unaligned revolute axis), then "F px py pz r00 ... r22" for the tip frame's
// placement in the last joint.
// Times Pinocchio's C++ kinematics on that arm: forwardKinematics, and
// computeJointJacobians + getFrameJacobian (tool frame, LOCAL_WORLD_ALIGNED), over 64
// pseudo-random configurations cycled; prints the median ns per call of 25 batches.
#include <pinocchio/multibody.hpp>

#include <iostream>
#include <string>
#include <pinocchio/algorithm/kinematics.hpp>
#include <pinocchio/algorithm/jacobian.hpp>
#include <pinocchio/algorithm/frames.hpp>
#include <algorithm>
#include <chrono>
#include <cstdio>
#include <cstdint>
#include <vector>

int main(int argc, char** argv) {
  (void)argc; (void)argv;
  pinocchio::Model model;
  pinocchio::JointIndex parent = 0;
  pinocchio::SE3 tip = pinocchio::SE3::Identity();
  std::string tag;
  auto read_se3 = [](pinocchio::SE3& m) {
    Eigen::Vector3d p; Eigen::Matrix3d r;
    std::cin >> p[0] >> p[1] >> p[2];
    for (int i = 0; i < 3; ++i) for (int j = 0; j < 3; ++j) std::cin >> r(i, j);
    m = pinocchio::SE3(r, p);
  };
  while (std::cin >> tag) {
    if (tag == "J") {
      std::string kind; Eigen::Vector3d ax; pinocchio::SE3 m;
      std::cin >> kind >> ax[0] >> ax[1] >> ax[2];
      read_se3(m);
      const std::string name = "j" + std::to_string(parent + 1);
      if (kind == "RZ") parent = model.addJoint(parent, pinocchio::JointModelRZ(), m, name);
      else if (kind == "RX") parent = model.addJoint(parent, pinocchio::JointModelRX(), m, name);
      else if (kind == "RY") parent = model.addJoint(parent, pinocchio::JointModelRY(), m, name);
      else parent = model.addJoint(parent, pinocchio::JointModelRevoluteUnaligned(ax), m, name);
    } else if (tag == "F") {
      read_se3(tip);
    }
  }
  const auto fid = model.addFrame(pinocchio::Frame("tip", parent, tip, pinocchio::OP_FRAME));
  pinocchio::Data data(model);
  std::printf("pinocchio model: %d joints (nq %d)\n", int(model.njoints - 1), int(model.nq));
  std::uint64_t s = 0x2545F4914F6CDD1DULL;
  std::vector<Eigen::VectorXd> qs;
  for (int i = 0; i < 64; ++i) {
    Eigen::VectorXd q(model.nq);
    for (int j = 0; j < model.nq; ++j) {
      s ^= s << 13; s ^= s >> 7; s ^= s << 17;
      q[j] = double(s >> 11) / double(1ULL << 53) * 2.0 * M_PI - M_PI;
    }
    qs.push_back(q);
  }
  Eigen::Matrix<double, 6, Eigen::Dynamic> J(6, model.nv);
  volatile double sink = 0;
  auto time = [&](auto&& f) {
    const int n = 20000;
    std::vector<double> med;
    for (int b = 0; b < 25; ++b) {
      auto t0 = std::chrono::steady_clock::now();
      for (int i = 0; i < n; ++i) f(qs[i & 63]);
      auto t1 = std::chrono::steady_clock::now();
      med.push_back(std::chrono::duration<double, std::nano>(t1 - t0).count() / n);
    }
    std::sort(med.begin(), med.end());
    return med[med.size() / 2];
  };
  double fk = time([&](const Eigen::VectorXd& q) {
    pinocchio::forwardKinematics(model, data, q);
    sink = sink + data.oMi[model.njoints - 1].translation()[0];
  });
  double fkj = time([&](const Eigen::VectorXd& q) {
    pinocchio::computeJointJacobians(model, data, q);
    pinocchio::updateFramePlacements(model, data);
    J.setZero();
    pinocchio::getFrameJacobian(model, data, fid, pinocchio::LOCAL_WORLD_ALIGNED, J);
    sink = sink + J(0, 0);
  });
  std::printf("pinocchio forwardKinematics %.1f ns\n", fk);
  std::printf("pinocchio computeJointJacobians+getFrameJacobian %.1f ns\n", fkj);
  return 0;
}
