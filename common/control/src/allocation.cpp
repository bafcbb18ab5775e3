#include "tandem/control/allocation.hpp"

#include <algorithm>
#include <cmath>
#include <sstream>
#include <stdexcept>
#include <string>

namespace tandem::control {
namespace {

// Rotor thrusts that miss a bound by less than this fraction of the largest rotor thrust are
// feasible: they are rounding error of the linear algebra, not saturation.
constexpr double kFeasibilityTolerance = 1e-12;

[[noreturn]] void fail(const std::string& name, double value, const char* expected) {
  std::ostringstream msg;
  msg << "Allocator: " << name << " = " << value << ", expected " << expected;
  throw std::invalid_argument(msg.str());
}

int checked_uav_count(const VehicleParams& model) {
  const int n = model.uav_count();
  if (n < 2) fail("attachment_points_m.size()", n, ">= 2 quadrotors");
  if (n > kMaxUavs) fail("attachment_points_m.size()", n, "at most kMaxUavs (16) quadrotors");
  return n;
}

/// Largest s in [0, 1] with lower <= base + s * slope <= upper for every element, given that
/// s = 0 is feasible. Each rotor gives one interval of s; their intersection starts at 0.
double largest_feasible_scale(const PerUavVector& base, const PerUavVector& slope,
                              double lower, double upper) {
  double scale = 1.0;
  for (Eigen::Index k = 0; k < base.size(); ++k) {
    if (slope(k) > 0.0) {
      scale = std::min(scale, (upper - base(k)) / slope(k));
    } else if (slope(k) < 0.0) {
      scale = std::min(scale, (lower - base(k)) / slope(k));
    }
  }
  return std::clamp(scale, 0.0, 1.0);
}

}  // namespace

Allocator::Allocator(const VehicleParams& model, const AllocationParams& params)
    : uav_count_(checked_uav_count(model)), mixer_(model.arm_length_m, model.rotor) {
  const int n = uav_count_;
  const RotorParams& rotor = model.rotor;
  const double k_f = rotor.thrust_coeff_n_per_radps2;
  const double d = model.arm_length_m;
  const double c = rotor.moment_coeff_nm_per_radps2 / k_f;

  if (!(params.thrust_cap_fraction > 0.0 && params.thrust_cap_fraction <= 1.0)) {
    fail("allocation.thrust_cap_fraction", params.thrust_cap_fraction, "a value in (0, 1]");
  }
  const double max_total = n * 4.0 * k_f * rotor.speed_max_radps * rotor.speed_max_radps;
  const double min_total = n * 4.0 * k_f * rotor.speed_min_radps * rotor.speed_min_radps;
  thrust_cap_n_ = params.thrust_cap_fraction * max_total;
  min_thrust_n_ = min_total;
  if (thrust_cap_n_ < min_total) {
    fail("allocation.thrust_cap_fraction", params.thrust_cap_fraction,
         "a cap not below the minimum total rotor thrust N*4*k_f*w_min^2");
  }

  // eq. b_matrix generalised to N: column block i maps [F_qi, tau_qi] to
  // [U_th, U_m] = [F_qi, tau_qi + rho_i x (F_qi e_z)], and rho x e_z = (rho_y, -rho_x, 0).
  lambda_ = Eigen::MatrixXd::Zero(4, 4 * n);
  for (int i = 0; i < n; ++i) {
    const Vec3& rho = model.attachment_points_m[static_cast<std::size_t>(i)];
    lambda_(0, 4 * i) = 1.0;
    lambda_(1, 4 * i) = rho.y();
    lambda_(2, 4 * i) = -rho.x();
    lambda_.block<3, 3>(1, 4 * i + 1).setIdentity();
  }

  sigma_ = Eigen::VectorXd(4 * n);
  if (params.sigma) {
    const std::vector<double>& sigma = *params.sigma;
    if (static_cast<int>(sigma.size()) != 4 * n) {
      fail("allocation.sigma.size()", static_cast<double>(sigma.size()), "4 * N entries");
    }
    for (std::size_t k = 0; k < sigma.size(); ++k) {
      if (!(sigma[k] > 0.0) || !std::isfinite(sigma[k])) {
        fail("allocation.sigma[" + std::to_string(k) + "]", sigma[k], "a finite value > 0");
      }
      sigma_(static_cast<Eigen::Index>(k)) = sigma[k];
    }
  } else {
    // ERRATA E8: with f = M^-1 [F, tau], sum f^2 = F^2/4 + (tau_x^2 + tau_y^2)/(2 d^2)
    // + tau_z^2/(4 c^2), so these weights minimise the sum of squared rotor thrusts.
    for (int i = 0; i < n; ++i) {
      sigma_.segment<4>(4 * i) << 0.25, 1.0 / (2.0 * d * d), 1.0 / (2.0 * d * d),
          1.0 / (4.0 * c * c);
    }
  }

  // eq. optim_cont_final: u* = G^-2 L^T (L G^-2 L^T)^-1 w with G^2 = diag(sigma).
  // L G^-2 L^T is 4x4 symmetric positive definite (the tau_qi columns alone have rank 4).
  const Eigen::VectorXd inv_sigma = sigma_.cwiseInverse();
  const Eigen::MatrixXd weighted_lt = inv_sigma.asDiagonal() * lambda_.transpose();
  const Eigen::Matrix4d gram = lambda_ * weighted_lt;
  pinv_ = weighted_lt * gram.llt().solve(Eigen::Matrix4d::Identity());

  // Rotor thrusts are linear in the wrench: each UAV's mixer inverse applied to its slice of
  // u*. Precomputed once, so that desaturation costs a few small products per step.
  wrench_to_rotor_thrusts_ = PerUavMatrix(4 * n, 4);
  for (int i = 0; i < n; ++i) {
    for (int c = 0; c < 4; ++c) {
      wrench_to_rotor_thrusts_.block<4, 1>(4 * i, c) =
          mixer_.rotor_thrusts(pinv_(4 * i, c), pinv_.block<3, 1>(4 * i + 1, c));
    }
  }
}

Vec3 Allocator::moment_authority(double thrust_n) const {
  const RotorParams& rotor = mixer_.rotor();
  const double k_f = rotor.thrust_coeff_n_per_radps2;
  const double f_min = k_f * rotor.speed_min_radps * rotor.speed_min_radps;
  const double f_max = k_f * rotor.speed_max_radps * rotor.speed_max_radps;
  const double thrust = std::clamp(thrust_n, min_thrust_n_, thrust_cap_n_);
  const PerUavMatrix& t = wrench_to_rotor_thrusts_;
  const PerUavVector f_thrust = t.col(0) * thrust;
  Vec3 authority = Vec3::Zero();
  if ((f_thrust.array() < f_min).any() || (f_thrust.array() > f_max).any()) return authority;
  // A unit moment along one axis moves the rotor thrusts along t.col(1 + axis); the rotor box
  // bounds how far, in each direction.
  constexpr double kLarge = 1e9;
  for (int axis = 0; axis < 3; ++axis) {
    const PerUavVector slope = t.col(1 + axis);
    double up = kLarge, down = kLarge;
    for (Eigen::Index k = 0; k < slope.size(); ++k) {
      if (slope(k) > 0.0) {
        up = std::min(up, (f_max - f_thrust(k)) / slope(k));
        down = std::min(down, (f_thrust(k) - f_min) / slope(k));
      } else if (slope(k) < 0.0) {
        up = std::min(up, (f_min - f_thrust(k)) / slope(k));
        down = std::min(down, (f_thrust(k) - f_max) / slope(k));
      }
    }
    authority[axis] = std::max(0.0, std::min(up, down));
  }
  return authority;
}

PerUavVector Allocator::pseudo_inverse(const Vec4& wrench) const { return pinv_ * wrench; }

AllocationResult Allocator::allocate(const Vec4& wrench) const {
  const int n = uav_count_;
  const RotorParams& rotor = mixer_.rotor();
  const double k_f = rotor.thrust_coeff_n_per_radps2;
  const double f_min = k_f * rotor.speed_min_radps * rotor.speed_min_radps;
  const double f_max = k_f * rotor.speed_max_radps * rotor.speed_max_radps;
  const double tol = kFeasibilityTolerance * f_max;

  AllocationResult result;
  result.requested = wrench;
  result.u_d_unsaturated = pseudo_inverse(wrench);
  const PerUavMatrix& t = wrench_to_rotor_thrusts_;
  const PerUavVector f_unsat = t * wrench;
  result.rotor_saturated = {};
  for (int i = 0; i < n; ++i) {
    for (int j = 0; j < 4; ++j) {
      const double f = f_unsat(4 * i + j);
      result.rotor_saturated[static_cast<std::size_t>(i)][static_cast<std::size_t>(j)] =
          f < f_min - tol || f > f_max + tol;
    }
  }

  // Thrust priority: U_th is kept whenever it lies within [minimum total, cap].
  const double min_total = n * 4.0 * f_min;
  double thrust = wrench(0);
  if (thrust > thrust_cap_n_) {
    thrust = thrust_cap_n_;
    result.thrust_capped = true;
  } else if (thrust < min_total) {
    thrust = min_total;
    result.thrust_capped = true;
  }

  const PerUavVector f_thrust = t.col(0) * thrust;
  const PerUavVector f_rollpitch = t.col(1) * wrench(1) + t.col(2) * wrench(2);
  const PerUavVector f_yaw = t.col(3) * wrench(3);

  // If the thrust alone needs an infeasible rotor (only with strongly asymmetric geometry),
  // no moment can be added without making it worse, so both scales are zero.
  const bool thrust_feasible =
      (f_thrust.array() >= f_min - tol).all() && (f_thrust.array() <= f_max + tol).all();
  double a = 0.0;
  double b = 0.0;
  if (thrust_feasible) {
    // Widen the box by the tolerance so that rounding at a bound cannot zero a scale.
    a = largest_feasible_scale(f_thrust, f_rollpitch, f_min - tol, f_max + tol);
    const PerUavVector f_base = f_thrust + a * f_rollpitch;
    b = largest_feasible_scale(f_base, f_yaw, f_min - tol, f_max + tol);
  }
  result.rollpitch_scale = a;
  result.yaw_scale = b;

  const Vec4 feasible(thrust, a * wrench(1), a * wrench(2), b * wrench(3));
  result.u_d = pinv_ * feasible;
  result.allocated.noalias() = lambda_ * result.u_d;   // into the Vec4: no dynamic temporary
  result.unallocated = result.requested - result.allocated;
  return result;
}

int FixedUavs::count(int uav_count) const {
  int c = 0;
  for (int i = 0; i < uav_count && i < kMaxUavs; ++i) c += fixed[static_cast<std::size_t>(i)] ? 1 : 0;
  return c;
}

Allocator::Around Allocator::around(const FixedUavs& fixed) const {
  const int n = uav_count_;
  Around a;
  a.u_fixed = PerUavVector::Zero(4 * n);
  for (int i = 0; i < n; ++i) {
    const auto u = static_cast<std::size_t>(i);
    if (fixed.fixed[u]) {
      if (!fixed.u_d[u].allFinite()) {
        throw std::invalid_argument("Allocator::allocate_around: u_d of fixed UAV " + std::to_string(i + 1) +
                                    " is not finite");
      }
      a.u_fixed.segment<4>(4 * i) = fixed.u_d[u];
    } else {
      a.free_uav[static_cast<std::size_t>(a.free_count++)] = i;
    }
  }
  // eq. contro_input: what the fixed UAVs contribute to [U_th, U_m].
  a.w_fixed.noalias() = lambda_ * a.u_fixed;
  const int m = a.free_count;
  if (m == 0) return a;
  // eq. optim_cont_final over the free columns: u_free = G^-2 L^T (L G^-2 L^T)^-1 (w - w_fixed).
  // Every UAV's own 4x4 block of Lambda is invertible, so the Gram matrix is positive definite
  // for any m >= 1.
  using FreeMatrix = Eigen::Matrix<double, Eigen::Dynamic, 4, 0, 4 * kMaxUavs, 4>;
  FreeMatrix weighted_lt(4 * m, 4);
  Eigen::Matrix4d gram = Eigen::Matrix4d::Zero();
  for (int j = 0; j < m; ++j) {
    const int i = a.free_uav[static_cast<std::size_t>(j)];
    for (int r = 0; r < 4; ++r) weighted_lt.row(4 * j + r) = lambda_.col(4 * i + r).transpose() / sigma_(4 * i + r);
    gram += lambda_.middleCols<4>(4 * i) * weighted_lt.middleRows<4>(4 * j);
  }
  a.pinv = weighted_lt * gram.llt().solve(Eigen::Matrix4d::Identity());
  // The free rotor thrusts, linear in the residual request.
  a.rotor_thrusts = FreeMatrix(4 * m, 4);
  for (int j = 0; j < m; ++j) {
    for (int c = 0; c < 4; ++c) {
      a.rotor_thrusts.block<4, 1>(4 * j, c) = mixer_.rotor_thrusts(a.pinv(4 * j, c), a.pinv.block<3, 1>(4 * j + 1, c));
    }
  }
  a.f_base = -(a.rotor_thrusts * a.w_fixed);
  return a;
}

std::pair<double, double> Allocator::thrust_range_around(const Around& a, const PerUavVector& f_moment) const {
  const RotorParams& rotor = mixer_.rotor();
  const double k_f = rotor.thrust_coeff_n_per_radps2;
  const double f_max = k_f * rotor.speed_max_radps * rotor.speed_max_radps;
  const double tol = kFeasibilityTolerance * f_max;
  const double lower = k_f * rotor.speed_min_radps * rotor.speed_min_radps - tol, upper = f_max + tol;
  double lo = min_thrust_n_, hi = thrust_cap_n_;
  for (Eigen::Index k = 0; k < a.f_base.size(); ++k) {
    const double base = a.f_base(k) + f_moment(k);
    const double slope = a.rotor_thrusts(k, 0);
    if (std::abs(slope) < 1e-12) {
      if (base < lower || base > upper) return {1.0, 0.0};
      continue;
    }
    double from = (lower - base) / slope, to = (upper - base) / slope;
    if (slope < 0.0) std::swap(from, to);
    lo = std::max(lo, from);
    hi = std::min(hi, to);
  }
  return {lo, hi};
}

namespace {
/// The largest s in [0, 1] with feasible(s), given feasible(0) and a convex feasible set.
template <class Feasible>
double largest_feasible(Feasible&& feasible) {
  if (feasible(1.0)) return 1.0;
  double ok = 0.0, bad = 1.0;
  for (int it = 0; it < 60; ++it) {
    const double mid = 0.5 * (ok + bad);
    (feasible(mid) ? ok : bad) = mid;
  }
  return ok;
}
}  // namespace

AllocationResult Allocator::allocate_around(const Vec4& wrench, const FixedUavs& fixed) const {
  const int n = uav_count_;
  if (fixed.count(n) == 0) return allocate(wrench);
  const RotorParams& rotor = mixer_.rotor();
  const double k_f = rotor.thrust_coeff_n_per_radps2;
  const double f_min = k_f * rotor.speed_min_radps * rotor.speed_min_radps;
  const double f_max = k_f * rotor.speed_max_radps * rotor.speed_max_radps;
  const double tol = kFeasibilityTolerance * f_max;

  const Around s = around(fixed);
  const int m = s.free_count;
  AllocationResult result;
  result.requested = wrench;
  result.rotor_saturated = {};
  if (m == 0) {
    result.u_d = result.u_d_unsaturated = s.u_fixed;
    result.allocated = s.w_fixed;
    result.unallocated = wrench - s.w_fixed;
    result.rollpitch_scale = result.yaw_scale = 0.0;
    result.thrust_capped = true;
    return result;
  }
  const auto& t = s.rotor_thrusts;
  const PerUavVector f_unsat = s.f_base + t * wrench;
  for (int j = 0; j < m; ++j) {
    for (int r = 0; r < 4; ++r) {
      const double f = f_unsat(4 * j + r);
      result.rotor_saturated[static_cast<std::size_t>(s.free_uav[static_cast<std::size_t>(j)])][static_cast<std::size_t>(r)] =
          f < f_min - tol || f > f_max + tol;
    }
  }

  // Desaturation, moments first. Free rotor k's thrust: f_base + t_k0 U_th + a f_rp,k + b f_yaw,k.
  const PerUavVector f_rollpitch = t.col(1) * wrench(1) + t.col(2) * wrench(2);
  const PerUavVector f_yaw = t.col(3) * wrench(3);
  const auto feasible_at = [&](double a) {
    const auto [lo, hi] = thrust_range_around(s, a * f_rollpitch);
    return lo <= hi;
  };
  const bool balanced = feasible_at(0.0);
  // The feasible (U_th, a) set is convex, so its a-range is an interval that contains 0.
  const double a = balanced ? largest_feasible(feasible_at) : 0.0;
  const auto [lo, hi] = thrust_range_around(s, a * f_rollpitch);
  const double thrust = balanced ? std::clamp(wrench(0), lo, hi) : 0.5 * (lo + hi);
  result.thrust_capped = thrust != wrench(0);
  const double b =
      balanced ? largest_feasible_scale(s.f_base + t.col(0) * thrust + a * f_rollpitch, f_yaw, f_min - tol, f_max + tol) : 0.0;
  result.rollpitch_scale = a;
  result.yaw_scale = b;

  const Vec4 feasible(thrust, a * wrench(1), a * wrench(2), b * wrench(3));
  const PerUavVector u_free = s.pinv * (feasible - s.w_fixed);
  const PerUavVector u_free_unsat = s.pinv * (wrench - s.w_fixed);
  result.u_d = s.u_fixed;
  result.u_d_unsaturated = s.u_fixed;
  for (int j = 0; j < m; ++j) {
    const int i = s.free_uav[static_cast<std::size_t>(j)];
    result.u_d.segment<4>(4 * i) = u_free.segment<4>(4 * j);
    result.u_d_unsaturated.segment<4>(4 * i) = u_free_unsat.segment<4>(4 * j);
  }
  result.allocated.noalias() = lambda_ * result.u_d;   // into the Vec4: no dynamic temporary
  result.unallocated = result.requested - result.allocated;
  return result;
}

Vec3 Allocator::moment_authority_around(double thrust_n, const FixedUavs& fixed) const {
  if (fixed.count(uav_count_) == 0) return moment_authority(thrust_n);
  const Around s = around(fixed);
  Vec3 authority = Vec3::Zero();
  if (s.free_count == 0) return authority;
  const auto [lo, hi] = thrust_range_around(s, PerUavVector::Zero(s.f_base.size()));
  if (lo > hi) return authority;
  // In the middle of the thrust range left: at its ends one direction of the moment that
  // balances the fixed UAVs is gone (for the beam's roll the two directions are equal there).
  const RotorParams& rotor = mixer_.rotor();
  const double k_f = rotor.thrust_coeff_n_per_radps2;
  const double f_min = k_f * rotor.speed_min_radps * rotor.speed_min_radps;
  const double f_max = k_f * rotor.speed_max_radps * rotor.speed_max_radps;
  const PerUavVector f0 = s.f_base + s.rotor_thrusts.col(0) * (0.5 * (lo + hi));
  constexpr double kLarge = 1e9;
  for (int axis = 0; axis < 3; ++axis) {
    const PerUavVector slope = s.rotor_thrusts.col(1 + axis);
    double up = kLarge, down = kLarge;
    for (Eigen::Index k = 0; k < slope.size(); ++k) {
      if (slope(k) > 0.0) {
        up = std::min(up, (f_max - f0(k)) / slope(k));
        down = std::min(down, (f0(k) - f_min) / slope(k));
      } else if (slope(k) < 0.0) {
        up = std::min(up, (f_min - f0(k)) / slope(k));
        down = std::min(down, (f0(k) - f_max) / slope(k));
      }
    }
    authority[axis] = std::max(0.0, std::min(up, down));
  }
  return authority;
}

}  // namespace tandem::control
