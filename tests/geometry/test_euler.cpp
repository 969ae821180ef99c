// Euler Z-Y-X (eq. 2.1) and the perturbation transform T(Delta) (eqs. 2.25, 2.28).
#include <gtest/gtest.h>

#include <numbers>
#include <random>

#include "core/geometry/euler.h"

namespace dub4 {
namespace {

constexpr double kPi = std::numbers::pi;

Eigen::Matrix3d axis_rotation(double angle, const Eigen::Vector3d& axis) {
  return Eigen::AngleAxisd(angle, axis).toRotationMatrix();
}

TEST(Euler, MatchesElementalRotationsZYX) {
  std::mt19937 rng(1);
  std::uniform_real_distribution<double> angle(-kPi, kPi), half(-kPi / 2, kPi / 2);
  for (int trial = 0; trial < 200; ++trial) {
    const EulerZYX e{angle(rng), half(rng), angle(rng)};
    const Eigen::Matrix3d expected = axis_rotation(e.yaw, Eigen::Vector3d::UnitZ()) *
                                     axis_rotation(e.pitch, Eigen::Vector3d::UnitY()) *
                                     axis_rotation(e.roll, Eigen::Vector3d::UnitX());
    EXPECT_LT((rotation_from_euler(e) - expected).norm(), 1e-14);
  }
}

TEST(Euler, RoundTripsAwayFromGimbalLock) {
  std::mt19937 rng(2);
  std::uniform_real_distribution<double> angle(-kPi + 1e-6, kPi - 1e-6), half(-kPi / 2 + 1e-3, kPi / 2 - 1e-3);
  for (int trial = 0; trial < 500; ++trial) {
    const EulerZYX e{angle(rng), half(rng), angle(rng)};
    const EulerZYX back = euler_from_rotation(rotation_from_euler(e));
    EXPECT_NEAR(back.yaw, e.yaw, 1e-11);
    EXPECT_NEAR(back.pitch, e.pitch, 1e-11);
    EXPECT_NEAR(back.roll, e.roll, 1e-11);
  }
}

TEST(Euler, GimbalLockStillReproducesTheRotation) {
  for (double pitch : {kPi / 2, -kPi / 2}) {
    const Eigen::Matrix3d R = rotation_from_euler(EulerZYX{0.7, pitch, -0.4});
    const EulerZYX back = euler_from_rotation(R);
    EXPECT_EQ(back.roll, 0);
    EXPECT_LT((rotation_from_euler(back) - R).norm(), 1e-12);
  }
}

TEST(PoseDelta, RoundTripsThroughTransform) {
  PoseDelta d;
  d << 0.3, -1.2, 2.5, 0.1, -0.2, 0.3;
  const Eigen::Isometry3d T = transform_from_delta(d);
  EXPECT_LT((T.translation() - d.head<3>()).norm(), 1e-15);
  EXPECT_LT((delta_from_transform(T) - d).norm(), 1e-14);
}

// dT/dDelta at 0 must be the generator matrices of eq. 2.28: translations along X, Y, Z, then
// rotations about X (roll), Y (pitch), Z (yaw).
TEST(PoseDelta, DerivativeAtZeroIsTheThesisGenerators) {
  Eigen::Matrix4d G[6];
  for (auto& g : G) g.setZero();
  G[0](0, 3) = G[1](1, 3) = G[2](2, 3) = 1;
  G[3](1, 2) = -1, G[3](2, 1) = 1;
  G[4](0, 2) = 1, G[4](2, 0) = -1;
  G[5](0, 1) = -1, G[5](1, 0) = 1;
  const double h = 1e-6;
  for (int k = 0; k < 6; ++k) {
    const PoseDelta step = PoseDelta::Unit(k) * h;
    const Eigen::Matrix4d derivative =
        (transform_from_delta(step).matrix() - transform_from_delta(-step).matrix()) / (2 * h);
    EXPECT_LT((derivative - G[k]).norm(), 1e-9) << "component " << k;
  }
}

}  // namespace
}  // namespace dub4
