#include "tandem/control/allocation.hpp"

#include <gtest/gtest.h>

#include <cmath>
#include <span>
#include <stdexcept>
#include <string>
#include <vector>

namespace tc = tandem::control;
using Eigen::MatrixXd;
using Eigen::VectorXd;

namespace {

tc::VehicleParams vehicle_with(const std::vector<tc::Vec3>& rho) {
  tc::VehicleParams v{};
  v.attachment_points_m = rho;
  return v;
}

/// Minimiser of ||W u||^2 subject to L u = w, computed without the normal equations: a
/// particular solution from the complete orthogonal decomposition of L, a null-space basis from
/// a full SVD of L, then a least-squares problem over the null-space coordinates.
VectorXd constrained_min_norm(const MatrixXd& L, const MatrixXd& W, const VectorXd& w) {
  const VectorXd u_p = L.completeOrthogonalDecomposition().solve(w);
  Eigen::JacobiSVD<MatrixXd> svd(L, Eigen::ComputeFullV);
  const Eigen::Index rank = svd.rank();
  const MatrixXd Z = svd.matrixV().rightCols(L.cols() - rank);
  const VectorXd y = (W * Z).colPivHouseholderQr().solve(-W * u_p);
  return u_p + Z * y;
}

/// Lambda by hand from its definition: U_th = sum F_i, U_m = sum(tau_i + rho_i x F_i e_z).
MatrixXd lambda_by_hand(const std::vector<tc::Vec3>& rho) {
  const int n = static_cast<int>(rho.size());
  MatrixXd L = MatrixXd::Zero(4, 4 * n);
  for (int i = 0; i < n; ++i) {
    for (int k = 0; k < 4; ++k) {
      VectorXd e = VectorXd::Zero(4);
      e(k) = 1.0;  // unit F (k = 0) or unit tau component
      const double F = e(0);
      const tc::Vec3 tau = e.tail<3>();
      const tc::Vec3 m = tau + rho[static_cast<std::size_t>(i)].cross(tc::Vec3(0.0, 0.0, F));
      L(0, 4 * i + k) = F;
      L.block<3, 1>(1, 4 * i + k) = m;
    }
  }
  return L;
}

/// Rotor thrusts of one UAV from (F, tau), the inverse of eq. total_i_thrust_moments solved
/// numerically from the forward matrix written out by hand.
Eigen::Vector4d rotor_thrusts_by_hand(const Eigen::Vector4d& wrench, double d, double c) {
  Eigen::Matrix4d A;
  A << 1, 1, 1, 1, 0, d, 0, -d, -d, 0, d, 0, c, -c, c, -c;
  return A.fullPivLu().solve(wrench);
}

VectorXd all_rotor_thrusts(const VectorXd& u_d, const tc::VehicleParams& v) {
  const double c = v.rotor.moment_coeff_nm_per_radps2 / v.rotor.thrust_coeff_n_per_radps2;
  VectorXd f(u_d.size());
  for (Eigen::Index i = 0; i < u_d.size() / 4; ++i) {
    f.segment<4>(4 * i) = rotor_thrusts_by_hand(u_d.segment<4>(4 * i), v.arm_length_m, c);
  }
  return f;
}

double f_min(const tc::VehicleParams& v) {
  return v.rotor.thrust_coeff_n_per_radps2 * v.rotor.speed_min_radps * v.rotor.speed_min_radps;
}
double f_max(const tc::VehicleParams& v) {
  return v.rotor.thrust_coeff_n_per_radps2 * v.rotor.speed_max_radps * v.rotor.speed_max_radps;
}

std::vector<tc::Vec3> beam_positions(int n, double half_length) {
  std::vector<tc::Vec3> rho;
  for (int i = 0; i < n; ++i) {
    rho.emplace_back(0.0, half_length - 2.0 * half_length * i / (n - 1), 0.0);
  }
  return rho;
}

}  // namespace

TEST(Allocator, LambdaForTwoUavsIsEquationBMatrix) {
  const tc::Vec3 rho1(0.1, 1.0, 0.05);
  const tc::Vec3 rho2(-0.2, -0.9, 0.0);
  const tc::Allocator alloc(vehicle_with({rho1, rho2}), tc::AllocationParams{});
  MatrixXd expected(4, 8);
  // eq. b_matrix, with rho(1), rho(2) the paper's 1-based x and y components.
  expected << 1, 0, 0, 0, 1, 0, 0, 0,              //
      rho1.y(), 1, 0, 0, rho2.y(), 1, 0, 0,        //
      -rho1.x(), 0, 1, 0, -rho2.x(), 0, 1, 0,      //
      0, 0, 0, 1, 0, 0, 0, 1;
  EXPECT_EQ(alloc.lambda().rows(), 4);
  EXPECT_EQ(alloc.lambda().cols(), 8);
  EXPECT_LT((alloc.lambda() - expected).norm(), 1e-15);
}

TEST(Allocator, DefaultSigmaIsErrataE8) {
  const tc::VehicleParams v{};
  const tc::Allocator alloc(v, tc::AllocationParams{});
  const double d = 0.225;
  const double c = 1.6e-7 / 1.0e-5;
  ASSERT_EQ(alloc.sigma().size(), 8);
  for (int i = 0; i < 2; ++i) {
    EXPECT_DOUBLE_EQ(alloc.sigma()(4 * i + 0), 0.25);
    EXPECT_DOUBLE_EQ(alloc.sigma()(4 * i + 1), 1.0 / (2.0 * d * d));
    EXPECT_DOUBLE_EQ(alloc.sigma()(4 * i + 2), 1.0 / (2.0 * d * d));
    EXPECT_NEAR(alloc.sigma()(4 * i + 3), 1.0 / (4.0 * c * c), 1e-9);
  }
}

TEST(Allocator, DefaultSigmaMinimisesSumOfSquaredRotorThrusts) {
  const tc::VehicleParams v = vehicle_with(beam_positions(3, 1.0));
  const tc::Allocator alloc(v, tc::AllocationParams{});
  const double d = v.arm_length_m;
  const double c = v.rotor.moment_coeff_nm_per_radps2 / v.rotor.thrust_coeff_n_per_radps2;
  Eigen::Matrix4d A;
  A << 1, 1, 1, 1, 0, d, 0, -d, -d, 0, d, 0, c, -c, c, -c;
  const Eigen::Matrix4d A_inv = A.inverse();
  MatrixXd W = MatrixXd::Zero(12, 12);
  for (int i = 0; i < 3; ++i) W.block<4, 4>(4 * i, 4 * i) = A_inv;  // u -> rotor thrusts
  const tc::Vec4 w(40.0, 2.0, -0.7, 0.2);
  const VectorXd expected = constrained_min_norm(lambda_by_hand(v.attachment_points_m), W, w);
  EXPECT_LT((alloc.pseudo_inverse(w) - expected).norm(), 1e-10);
}

class AllocatorGeometry : public ::testing::TestWithParam<std::vector<tc::Vec3>> {};

TEST_P(AllocatorGeometry, PseudoInverseIsTheWeightedMinimumNormSolution) {
  const std::vector<tc::Vec3>& rho = GetParam();
  const int n = static_cast<int>(rho.size());
  // A non-uniform sigma makes the weighting visible.
  std::vector<double> sigma;
  for (int i = 0; i < n; ++i) {
    sigma.insert(sigma.end(), {0.25 + 0.1 * i, 9.0 + i, 11.0 - 0.5 * i, 900.0 + 30.0 * i});
  }
  tc::AllocationParams params{};
  params.sigma = sigma;
  const tc::Allocator alloc(vehicle_with(rho), params);
  ASSERT_EQ(alloc.uav_count(), n);

  const MatrixXd L = lambda_by_hand(rho);
  EXPECT_LT((alloc.lambda() - L).norm(), 1e-15);

  VectorXd gamma(4 * n);
  for (int k = 0; k < 4 * n; ++k) gamma(k) = std::sqrt(sigma[static_cast<std::size_t>(k)]);
  const MatrixXd G = gamma.asDiagonal();

  const tc::Vec4 wrenches[] = {{31.9, 0.0, 0.0, 0.0}, {40.0, 3.0, -0.8, 0.3}, {-5.0, -2.0, 1.5, -0.4}};
  for (const tc::Vec4& w : wrenches) {
    const VectorXd u = alloc.pseudo_inverse(w);
    ASSERT_EQ(u.size(), 4 * n);
    EXPECT_LT((L * u - w).norm(), 1e-12) << "N=" << n;
    const VectorXd expected = constrained_min_norm(L, G, w);
    EXPECT_LT((u - expected).norm(), 1e-10) << "N=" << n << " w=" << w.transpose();
  }
}

INSTANTIATE_TEST_SUITE_P(
    Geometries, AllocatorGeometry,
    ::testing::Values(
        std::vector<tc::Vec3>{tc::Vec3(0, 1, 0), tc::Vec3(0, -1, 0)},
        std::vector<tc::Vec3>{tc::Vec3(0, 0.7, 0), tc::Vec3(0, -1.1, 0)},
        beam_positions(3, 1.0),
        std::vector<tc::Vec3>{tc::Vec3(0, 1.0, 0), tc::Vec3(0, 0.2, 0), tc::Vec3(0, -0.9, 0)},
        beam_positions(4, 1.2),
        std::vector<tc::Vec3>{tc::Vec3(0.3, 1.0, 0.0), tc::Vec3(-0.25, 0.1, 0.05),
                              tc::Vec3(0.1, -0.6, -0.02), tc::Vec3(0.0, -1.0, 0.0)},
        beam_positions(8, 1.5)));

TEST(Allocator, FeasibleRequestIsUntouched) {
  const tc::VehicleParams v{};
  const tc::Allocator alloc(v, tc::AllocationParams{});
  const tc::Vec4 w(v.total_mass_kg() * v.gravity_mps2, 0.5, -0.3, 0.05);
  const tc::AllocationResult r = alloc.allocate(w);
  EXPECT_DOUBLE_EQ(r.rollpitch_scale, 1.0);
  EXPECT_DOUBLE_EQ(r.yaw_scale, 1.0);
  EXPECT_FALSE(r.thrust_capped);
  EXPECT_LT(r.unallocated.norm(), 1e-12);
  EXPECT_LT((r.allocated - w).norm(), 1e-12);
  EXPECT_LT((r.u_d - r.u_d_unsaturated).norm(), 1e-12);
  for (const auto& uav : std::span(r.rotor_saturated.data(), 2))
    for (bool s : uav) EXPECT_FALSE(s);
}

TEST(Allocator, LargeRollKeepsThrustAndScalesRollPitch) {
  const tc::VehicleParams v{};
  const tc::Allocator alloc(v, tc::AllocationParams{});
  const double hover = v.total_mass_kg() * v.gravity_mps2;
  const tc::Vec4 w(hover, 40.0, 2.0, 0.0);
  const tc::AllocationResult r = alloc.allocate(w);

  EXPECT_FALSE(r.thrust_capped);
  EXPECT_NEAR(r.allocated(0), hover, 1e-12);
  EXPECT_GT(r.rollpitch_scale, 0.0);
  EXPECT_LT(r.rollpitch_scale, 1.0);
  EXPECT_NEAR(r.allocated(1), r.rollpitch_scale * 40.0, 1e-12);
  EXPECT_NEAR(r.allocated(2), r.rollpitch_scale * 2.0, 1e-12);
  EXPECT_NEAR(r.unallocated(1), (1.0 - r.rollpitch_scale) * 40.0, 1e-12);
  EXPECT_NEAR(r.unallocated(0), 0.0, 1e-12);
  EXPECT_LT((r.requested - r.allocated - r.unallocated).norm(), 1e-12);
  EXPECT_LT((alloc.lambda() * r.u_d - r.allocated).norm(), 1e-12);

  // Every rotor feasible, and at least one on a bound (the scale is the largest feasible one).
  const VectorXd f = all_rotor_thrusts(r.u_d, v);
  const double tol = 1e-9;
  EXPECT_GE(f.minCoeff(), f_min(v) - tol);
  EXPECT_LE(f.maxCoeff(), f_max(v) + tol);
  const bool on_bound = std::abs(f.minCoeff() - f_min(v)) < 1e-9 ||
                        std::abs(f.maxCoeff() - f_max(v)) < 1e-9;
  EXPECT_TRUE(on_bound);
  const VectorXd f_more = all_rotor_thrusts(
      alloc.pseudo_inverse(tc::Vec4(hover, (r.rollpitch_scale + 1e-6) * 40.0,
                                    (r.rollpitch_scale + 1e-6) * 2.0, 0.0)),
      v);
  EXPECT_TRUE(f_more.minCoeff() < f_min(v) || f_more.maxCoeff() > f_max(v));

  // Saturation flags describe the unsaturated solution.
  const VectorXd f_unsat = all_rotor_thrusts(r.u_d_unsaturated, v);
  bool any = false;
  for (int i = 0; i < 2; ++i) {
    for (int j = 0; j < 4; ++j) {
      const double fu = f_unsat(4 * i + j);
      const bool expected = fu < f_min(v) || fu > f_max(v);
      EXPECT_EQ(r.rotor_saturated[static_cast<std::size_t>(i)][static_cast<std::size_t>(j)],
                expected);
      any = any || expected;
    }
  }
  EXPECT_TRUE(any);
}

TEST(Allocator, LargeYawIsScaledBeforeRollPitch) {
  const tc::VehicleParams v{};
  const tc::Allocator alloc(v, tc::AllocationParams{});
  const double hover = v.total_mass_kg() * v.gravity_mps2;
  const tc::Vec4 w(hover, 5.0, -1.0, 3.0);
  const tc::AllocationResult r = alloc.allocate(w);

  EXPECT_DOUBLE_EQ(r.rollpitch_scale, 1.0);
  EXPECT_GT(r.yaw_scale, 0.0);
  EXPECT_LT(r.yaw_scale, 1.0);
  EXPECT_NEAR(r.allocated(0), hover, 1e-12);
  EXPECT_NEAR(r.allocated(1), 5.0, 1e-12);
  EXPECT_NEAR(r.allocated(2), -1.0, 1e-12);
  EXPECT_NEAR(r.allocated(3), r.yaw_scale * 3.0, 1e-12);
  EXPECT_NEAR(r.unallocated(3), (1.0 - r.yaw_scale) * 3.0, 1e-12);

  const VectorXd f = all_rotor_thrusts(r.u_d, v);
  EXPECT_GE(f.minCoeff(), f_min(v) - 1e-9);
  EXPECT_LE(f.maxCoeff(), f_max(v) + 1e-9);
  const VectorXd f_more = all_rotor_thrusts(
      alloc.pseudo_inverse(tc::Vec4(hover, 5.0, -1.0, (r.yaw_scale + 1e-6) * 3.0)), v);
  EXPECT_TRUE(f_more.minCoeff() < f_min(v) || f_more.maxCoeff() > f_max(v));
}

TEST(Allocator, ThrustIsCappedAndRaisedToFeasibleTotal) {
  const tc::VehicleParams v{};
  tc::AllocationParams params{};
  const tc::Allocator alloc(v, params);
  const double cap = params.thrust_cap_fraction * 2 * 4 * f_max(v);  // 0.8 x 80 N
  const tc::AllocationResult high = alloc.allocate(tc::Vec4(200.0, 0.0, 0.0, 0.0));
  EXPECT_TRUE(high.thrust_capped);
  EXPECT_NEAR(high.allocated(0), cap, 1e-12);
  EXPECT_NEAR(high.unallocated(0), 200.0 - cap, 1e-12);

  const tc::AllocationResult low = alloc.allocate(tc::Vec4(0.0, 0.0, 0.0, 0.0));
  EXPECT_TRUE(low.thrust_capped);
  EXPECT_NEAR(low.allocated(0), 2 * 4 * f_min(v), 1e-12);
  const VectorXd f = all_rotor_thrusts(low.u_d, v);
  EXPECT_GE(f.minCoeff(), f_min(v) - 1e-12);
}

TEST(Allocator, RejectsInvalidParameters) {
  const auto message_of = [](const tc::VehicleParams& v, const tc::AllocationParams& p) {
    try {
      tc::Allocator a(v, p);
    } catch (const std::invalid_argument& e) {
      return std::string(e.what());
    }
    return std::string("no exception");
  };
  tc::VehicleParams one = vehicle_with({tc::Vec3(0, 0, 0)});
  EXPECT_NE(message_of(one, {}).find("attachment_points_m"), std::string::npos);

  tc::AllocationParams wrong_size{};
  wrong_size.sigma = std::vector<double>(7, 1.0);
  EXPECT_NE(message_of(tc::VehicleParams{}, wrong_size).find("sigma"), std::string::npos);

  tc::AllocationParams non_positive{};
  non_positive.sigma = std::vector<double>{1, 1, 1, 1, 1, 0.0, 1, 1};
  EXPECT_NE(message_of(tc::VehicleParams{}, non_positive).find("sigma[5]"), std::string::npos);

  tc::AllocationParams cap{};
  cap.thrust_cap_fraction = 0.0;
  EXPECT_NE(message_of(tc::VehicleParams{}, cap).find("thrust_cap_fraction"), std::string::npos);

  tc::VehicleParams bad_arm{};
  bad_arm.arm_length_m = -0.1;
  EXPECT_NE(message_of(bad_arm, {}).find("arm_length_m"), std::string::npos);
}

// The achievable set per axis (docs/control.md, "Saturation"): a moment at the authority is
// allocated unscaled, 1 % more is scaled; roll (the beam's axis) has far more than yaw.
TEST(Allocator, MomentAuthorityIsTheEdgeOfTheUnscaledAllocation) {
  const tc::VehicleParams v{};
  const tc::Allocator a(v, tc::AllocationParams{});
  const double hover = v.total_mass_kg() * v.gravity_mps2;
  const tc::Vec3 authority = a.moment_authority(hover);
  for (int axis = 0; axis < 3; ++axis) {
    ASSERT_GT(authority[axis], 0.0) << axis;
    for (const double sign : {1.0, -1.0}) {
      tc::Vec4 w(hover, 0.0, 0.0, 0.0);
      w(1 + axis) = sign * authority[axis];
      const tc::AllocationResult at = a.allocate(w);
      EXPECT_NEAR(at.allocated(1 + axis), w(1 + axis), 1e-9 * authority[axis]) << axis;
      w(1 + axis) *= 1.01;
      const tc::AllocationResult beyond = a.allocate(w);
      EXPECT_LT(std::abs(beyond.allocated(1 + axis)), std::abs(w(1 + axis)) * 0.999) << axis;
    }
  }
  EXPECT_GT(authority.x(), 10.0 * authority.z());
  // More thrust leaves less room for differential thrust at the top of the rotor range.
  EXPECT_LT(a.moment_authority(a.max_thrust_n()).x(), authority.x());
}
