// bench_scale_pinocchio: ns per pinocchio::aba on the n-link chain of models/chain/chain.py
// (same joints, masses, mass centers and inertias), timed from C++ (bench_scale_peers.py); built
// with -DBENCH_URDF, on a model read by Pinocchio's URDF parser (bench_scale_tree.py).
//
//   ./bench_scale_pinocchio N CALLS QACC_STATE_OUT
//   ./bench_scale_pinocchio_urdf ROBOT.urdf CALLS QACC_STATE_OUT
//
// State and output as bench_scale_mujoco.c: q = 0.3 sin(i+1), v = 0.5 cos(i+1), tau = 0.
#include <chrono>
#include <cmath>
#include <cstdio>
#include <cstdlib>

#include <pinocchio/algorithm/aba.hpp>
#include <pinocchio/multibody.hpp>
#ifdef BENCH_URDF
#include <pinocchio/serialization.hpp>
#endif

#ifndef BENCH_URDF
static void chain(pinocchio::Model& model, int n) {
  // parameters of chain.py
  const double m = 0.5, L = 0.3, cx = 0.02, cy = -0.015;
  Eigen::Matrix3d I;
  I << 0.004, 0.0001, -0.0002, 0.0001, 0.0042, 0.00015, -0.0002, 0.00015, 0.0006;
  model.gravity.linear(Eigen::Vector3d(0, 0, -9.81));
  pinocchio::JointIndex parent = 0;
  for (int k = 1; k <= n; k++) {
    pinocchio::SE3 at(Eigen::Matrix3d::Identity(), Eigen::Vector3d(0, 0, k == 1 ? 0.0 : -L));
    pinocchio::JointIndex j =
        k % 2 ? model.addJoint(parent, pinocchio::JointModelRX(), at, "h" + std::to_string(k))
              : model.addJoint(parent, pinocchio::JointModelRY(), at, "h" + std::to_string(k));
    Eigen::Vector3d c(k % 2 ? cx : -cx, cy, -L / 2);
    model.appendBodyToJoint(j, pinocchio::Inertia(m, c, I), pinocchio::SE3::Identity());
    parent = j;
  }
}
#endif

int main(int argc, char** argv) {
  if (argc < 4) return 2;
  long calls = std::atol(argv[2]);
  pinocchio::Model model;
#ifdef BENCH_URDF
  model.loadFromBinary(argv[1]);  // written by pinocchio.buildModelFromUrdf(...).saveToBinary
#else
  chain(model, std::atoi(argv[1]));
#endif
  pinocchio::Data data(model);
  Eigen::VectorXd q(model.nq), v(model.nv), tau = Eigen::VectorXd::Zero(model.nv);
  for (int i = 0; i < model.nq; i++) q[i] = 0.3 * std::sin(i + 1.0);
  for (int i = 0; i < model.nv; i++) v[i] = 0.5 * std::cos(i + 1.0);
  pinocchio::aba(model, data, q, v, tau);
  FILE* f = std::fopen(argv[3], "w");
  if (!f) return 1;
  for (int i = 0; i < model.nv; i++) std::fprintf(f, "%.17g\n", data.ddq[i]);
  std::fclose(f);
  double best = 1e300, sink = 0.0;
  for (int r = 0; r < 7; r++) {
    auto a = std::chrono::steady_clock::now();
    for (long k = 0; k < calls; k++) {
      q[k % model.nq] += 1e-9;
      pinocchio::aba(model, data, q, v, tau);
      sink += data.ddq[model.nv - 1];
    }
    auto b = std::chrono::steady_clock::now();
    double ns = std::chrono::duration<double, std::nano>(b - a).count() / (double)calls;
    if (ns < best) best = ns;
  }
  std::printf("{\"ns_per_aba\": %.2f, \"sink\": %g}\n", best, sink);
  return 0;
}
