// Re-allocation around fixed UAVs (Allocator::allocate_around): a UAV whose agent is lost flies
// its held command, and the others are allocated around its known wrench.
#include "tandem/control/allocation.hpp"

#include <gtest/gtest.h>

#include <cmath>
#include <limits>
#include <stdexcept>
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

std::vector<tc::Vec3> beam_positions(int n, double half_length) {
  std::vector<tc::Vec3> rho;
  for (int i = 0; i < n; ++i) rho.emplace_back(0.0, half_length - 2.0 * half_length * i / (n - 1), 0.0);
  return rho;
}

double f_min(const tc::VehicleParams& v) { return v.rotor.thrust_coeff_n_per_radps2 * std::pow(v.rotor.speed_min_radps, 2); }
double f_max(const tc::VehicleParams& v) { return v.rotor.thrust_coeff_n_per_radps2 * std::pow(v.rotor.speed_max_radps, 2); }

/// Minimiser of ||W u||^2 subject to L u = w (independent of the allocator's normal equations).
VectorXd constrained_min_norm(const MatrixXd& L, const MatrixXd& W, const VectorXd& w) {
  const VectorXd u_p = L.completeOrthogonalDecomposition().solve(w);
  Eigen::JacobiSVD<MatrixXd> svd(L, Eigen::ComputeFullV);
  const MatrixXd Z = svd.matrixV().rightCols(L.cols() - svd.rank());
  const VectorXd y = (W * Z).colPivHouseholderQr().solve(-W * u_p);
  return u_p + Z * y;
}

/// The largest violation of a free UAV's rotor box by u_d: > 0 outside the box, 0 on a bound,
/// < 0 (minus the smallest margin) when every rotor is inside.
double rotor_violation(const tc::VehicleParams& v, const tc::PerUavVector& u_d, const tc::FixedUavs& fixed) {
  const tc::Mixer mixer(v.arm_length_m, v.rotor);
  double worst = -std::numeric_limits<double>::infinity();
  for (int i = 0; i < v.uav_count(); ++i) {
    if (fixed.fixed[static_cast<std::size_t>(i)]) continue;
    const tc::Vec4 f = mixer.rotor_thrusts(u_d(4 * i), u_d.segment<3>(4 * i + 1));
    for (int j = 0; j < 4; ++j) {
      // NaN gives NaN: std::max would drop it, so it is made infinite here.
      const double over = std::isnan(f(j)) ? std::numeric_limits<double>::infinity()
                                           : std::max(f_min(v) - f(j), f(j) - f_max(v));
      worst = std::max(worst, over);
    }
  }
  return worst;
}

tc::FixedUavs one_fixed(int index, const tc::Vec4& u_d) {
  tc::FixedUavs fixed;
  fixed.fixed[static_cast<std::size_t>(index)] = true;
  fixed.u_d[static_cast<std::size_t>(index)] = u_d;
  return fixed;
}

}  // namespace

TEST(AllocateAround, NothingFixedIsAllocate) {
  const tc::VehicleParams v{};
  const tc::Allocator alloc(v, tc::AllocationParams{});
  for (const tc::Vec4& w : {tc::Vec4(31.9, 0.3, -0.1, 0.01), tc::Vec4(90.0, 30.0, 2.0, 1.0), tc::Vec4(5.0, 0.0, 0.0, 0.0)}) {
    const tc::AllocationResult a = alloc.allocate(w);
    const tc::AllocationResult b = alloc.allocate_around(w, tc::FixedUavs{});
    EXPECT_TRUE((a.u_d.array() == b.u_d.array()).all());
    EXPECT_TRUE((a.allocated.array() == b.allocated.array()).all());
    EXPECT_EQ(a.rollpitch_scale, b.rollpitch_scale);
    EXPECT_EQ(a.yaw_scale, b.yaw_scale);
  }
}

// eq. contro_input minus the fixed contribution, then eq. optim_cont_final over the free
// columns: the free UAVs' u_d is the sigma-weighted minimum-norm solution of
// Lambda_free u_free = w - Lambda_fixed u_fixed, and the total wrench is delivered exactly.
TEST(AllocateAround, FeasibleRequestIsTheWeightedMinimumNormOverTheFreeColumns) {
  const tc::VehicleParams v = vehicle_with(beam_positions(4, 1.5));
  const tc::Allocator alloc(v, tc::AllocationParams{});
  const tc::Vec4 held(9.0, 0.12, -0.05, 0.004);
  for (int lost = 0; lost < 4; ++lost) {
    const tc::FixedUavs fixed = one_fixed(lost, held);
    const tc::Vec4 w(40.0, 0.8, -0.3, 0.02);
    const tc::AllocationResult r = alloc.allocate_around(w, fixed);
    EXPECT_EQ(r.rollpitch_scale, 1.0);
    EXPECT_EQ(r.yaw_scale, 1.0);
    EXPECT_FALSE(r.thrust_capped);
    EXPECT_LT((r.allocated - w).norm(), 1e-9) << "lost " << lost;
    EXPECT_LT((r.u_d.segment<4>(4 * lost) - held).norm(), 1e-15);
    // The independent solution over the 12 free columns.
    MatrixXd lf(4, 12), wf = MatrixXd::Zero(12, 12);
    int col = 0;
    for (int i = 0; i < 4; ++i) {
      if (i == lost) continue;
      lf.middleCols<4>(col) = alloc.lambda().middleCols<4>(4 * i);
      for (int k = 0; k < 4; ++k) wf(col + k, col + k) = std::sqrt(alloc.sigma()(4 * i + k));
      col += 4;
    }
    const VectorXd rest = w - alloc.lambda().middleCols<4>(4 * lost) * held;
    const VectorXd expected = constrained_min_norm(lf, wf, rest);
    col = 0;
    for (int i = 0; i < 4; ++i) {
      if (i == lost) continue;
      EXPECT_LT((r.u_d.segment<4>(4 * i) - expected.segment<4>(col)).norm(), 1e-9) << "uav " << i;
      col += 4;
    }
    EXPECT_LT(rotor_violation(v, r.u_d, fixed), 0.0);
  }
}

// N = 2, the paper's beam: UAV 1 at +1 m in y frozen at F1. The other UAV balances the roll of
// the offset thrust with its own roll moment: tau_2x = U_th - 2 F1 - tau_1x (for U_mx = 0).
TEST(AllocateAround, TwoUavsTheRemainingOneBalancesTheOffsetThrust) {
  const tc::VehicleParams v{};
  const tc::Allocator alloc(v, tc::AllocationParams{});
  const tc::FixedUavs fixed = one_fixed(0, tc::Vec4(15.5, 0.1, 0.02, 0.003));
  const tc::AllocationResult r = alloc.allocate_around(tc::Vec4(32.0, 0.0, 0.0, 0.0), fixed);
  EXPECT_LT((r.allocated - tc::Vec4(32.0, 0.0, 0.0, 0.0)).norm(), 1e-9);
  EXPECT_NEAR(r.u_d(4), 32.0 - 15.5, 1e-9);
  EXPECT_NEAR(r.u_d(5), 32.0 - 2.0 * 15.5 - 0.1, 1e-9);
  EXPECT_NEAR(r.u_d(6), -0.02, 1e-12);
  EXPECT_NEAR(r.u_d(7), -0.003, 1e-12);
  EXPECT_LT(rotor_violation(v, r.u_d, fixed), 0.0);
}

// A thrust beyond what the remaining UAV can balance: the moments are kept (moments first) and
// the thrust is the nearest one at which they are feasible, with a rotor on its bound.
TEST(AllocateAround, ThrustOutsideTheRangeLeftIsClampedAndTheMomentsKept) {
  const tc::VehicleParams v{};
  const tc::Allocator alloc(v, tc::AllocationParams{});
  const tc::FixedUavs fixed = one_fixed(1, tc::Vec4(16.0, 0.0, 0.0, 0.0));
  for (const double thrust : {45.0, 20.0}) {
    const tc::Vec4 w(thrust, 0.3, -0.05, 0.0);
    const tc::AllocationResult r = alloc.allocate_around(w, fixed);
    EXPECT_TRUE(r.thrust_capped);
    EXPECT_EQ(r.rollpitch_scale, 1.0);
    EXPECT_LT((r.allocated.tail<3>() - w.tail<3>()).norm(), 1e-9);
    EXPECT_GT(std::abs(r.allocated(0) - 32.0), 0.5);   // it did move away from 2 F1 ...
    EXPECT_LT(std::abs(r.allocated(0) - 32.0), 3.0);   // ... within the roll balance's range
    EXPECT_LE(rotor_violation(v, r.u_d, fixed), 1e-9);
    EXPECT_GE(rotor_violation(v, r.u_d, fixed), -1e-9);   // a rotor on its bound
  }
}

// Moments feasible at no thrust: scaled by the largest a, and no larger one has a feasible
// thrust (a rotor bound is active).
TEST(AllocateAround, InfeasibleMomentsAreScaledByTheLargestFeasibleFactor) {
  const tc::VehicleParams v{};
  const tc::Allocator alloc(v, tc::AllocationParams{});
  const tc::FixedUavs fixed = one_fixed(0, tc::Vec4(16.0, 0.0, 0.0, 0.0));
  const tc::Vec4 w(32.0, 20.0, 0.5, 0.0);
  const tc::AllocationResult r = alloc.allocate_around(w, fixed);
  EXPECT_GT(r.rollpitch_scale, 0.0);
  EXPECT_LT(r.rollpitch_scale, 1.0);
  EXPECT_LE(rotor_violation(v, r.u_d, fixed), 1e-9);
  EXPECT_GE(rotor_violation(v, r.u_d, fixed), -1e-6);
  // The delivered moments are the request's, scaled.
  EXPECT_NEAR(r.allocated(1), r.rollpitch_scale * 20.0, 1e-9);
  EXPECT_NEAR(r.allocated(2), r.rollpitch_scale * 0.5, 1e-9);
  // 1 % more is infeasible at every thrust in the allocator's range.
  const double a = 1.01 * r.rollpitch_scale;
  bool any_feasible = false;
  for (double t = alloc.min_thrust_n(); t <= alloc.max_thrust_n(); t += 0.01) {
    const tc::AllocationResult probe = alloc.allocate_around(tc::Vec4(t, a * 20.0, a * 0.5, 0.0), fixed);
    if (probe.rollpitch_scale == 1.0 && !probe.thrust_capped) any_feasible = true;
  }
  EXPECT_FALSE(any_feasible);
}

TEST(AllocateAround, AnUnbalanceableHeldWrenchGivesZeroMomentScalesAndFiniteOutput) {
  const tc::VehicleParams v{};
  const tc::Allocator alloc(v, tc::AllocationParams{});
  const tc::FixedUavs fixed = one_fixed(0, tc::Vec4(38.0, 0.0, 0.0, 0.0));   // near its maximum
  const tc::AllocationResult r = alloc.allocate_around(tc::Vec4(32.0, 0.0, 0.0, 0.0), fixed);
  EXPECT_EQ(r.rollpitch_scale, 0.0);
  EXPECT_EQ(r.yaw_scale, 0.0);
  EXPECT_TRUE(r.thrust_capped);
  EXPECT_TRUE(r.u_d.allFinite());
  EXPECT_TRUE(r.allocated.allFinite());
}

TEST(AllocateAround, EveryUavFixedDeliversTheFixedWrench) {
  const tc::VehicleParams v{};
  const tc::Allocator alloc(v, tc::AllocationParams{});
  tc::FixedUavs fixed = one_fixed(0, tc::Vec4(15.0, 0.1, 0.0, 0.0));
  fixed.fixed[1] = true;
  fixed.u_d[1] = tc::Vec4(17.0, 0.0, 0.2, 0.0);
  const tc::AllocationResult r = alloc.allocate_around(tc::Vec4(32.0, 0.0, 0.0, 0.0), fixed);
  // eq. contro_input: U_th = 32, U_mx = 15 * 1 + 0.1 + 17 * (-1) = -1.9, U_my = 0.2.
  EXPECT_LT((r.allocated - tc::Vec4(32.0, -1.9, 0.2, 0.0)).norm(), 1e-12);
  EXPECT_LT((r.u_d.segment<4>(0) - tc::Vec4(15.0, 0.1, 0.0, 0.0)).norm(), 1e-15);
}

TEST(AllocateAround, ANonFiniteHeldWrenchIsRejected) {
  const tc::VehicleParams v{};
  const tc::Allocator alloc(v, tc::AllocationParams{});
  const tc::FixedUavs fixed = one_fixed(1, tc::Vec4(std::nan(""), 0.0, 0.0, 0.0));
  EXPECT_THROW(alloc.allocate_around(tc::Vec4(32.0, 0.0, 0.0, 0.0), fixed), std::invalid_argument);
}

// The achievable set around a held UAV: what allocate_around() delivers unscaled per axis. For
// the paper's beam with UAV 1 frozen at hover (16 N), the roll authority left is the other
// UAV's own roll moment from its rotors at +-d, a few N m (against about 26 at hover with both).
TEST(AllocateAround, MomentAuthorityAroundIsWhatAllocateAroundDelivers) {
  const tc::VehicleParams v{};
  const tc::Allocator alloc(v, tc::AllocationParams{});
  const tc::FixedUavs fixed = one_fixed(0, tc::Vec4(16.0, 0.0, 0.0, 0.0));
  const tc::Vec3 authority = alloc.moment_authority_around(32.0, fixed);
  EXPECT_GT(authority.x(), 1.0);
  EXPECT_LT(authority.x(), 3.0);
  EXPECT_LT(authority.x(), alloc.moment_authority(32.0).x() / 5.0);
  for (int axis = 0; axis < 3; ++axis) {
    EXPECT_GT(authority[axis], 0.0) << axis;
    for (const double sign : {1.0, -1.0}) {
      tc::Vec4 w(32.0, 0.0, 0.0, 0.0);
      w(1 + axis) = sign * 0.99 * authority[axis];
      EXPECT_EQ(alloc.allocate_around(w, fixed).rollpitch_scale * (axis < 2 ? 1.0 : 0.0) +
                    alloc.allocate_around(w, fixed).yaw_scale * (axis == 2 ? 1.0 : 0.0),
                1.0)
          << axis << " " << sign;
    }
    // Roll, the axis that balances the frozen UAV: 2 % more is not delivered as asked at the
    // middle of the thrust range left in at least one direction: the moment is scaled or
    // the thrust moved. (Pitch and yaw have more at other thrusts than in the middle.)
    if (axis != 0) continue;
    const double lowest = alloc.allocate_around(tc::Vec4(0.0, 0.0, 0.0, 0.0), fixed).allocated(0);
    const double highest = alloc.allocate_around(tc::Vec4(1000.0, 0.0, 0.0, 0.0), fixed).allocated(0);
    EXPECT_GT(lowest, 28.0);    // 2 F1 - about 2 N ...
    EXPECT_LT(highest, 36.0);   // ... to 2 F1 + about 2 N
    bool short_of_it = false;
    for (const double sign : {1.0, -1.0}) {
      tc::Vec4 w(0.5 * (lowest + highest), 0.0, 0.0, 0.0);
      w(1 + axis) = sign * 1.02 * authority[axis];
      const tc::AllocationResult r = alloc.allocate_around(w, fixed);
      short_of_it = short_of_it || r.rollpitch_scale < 1.0 || r.yaw_scale < 1.0 || r.thrust_capped;
    }
    EXPECT_TRUE(short_of_it) << axis;
  }
}
