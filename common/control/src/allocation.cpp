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
  result.rotor_saturated.assign(static_cast<std::size_t>(n), {});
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
  result.allocated = lambda_ * result.u_d;
  result.unallocated = result.requested - result.allocated;
  return result;
}

}  // namespace tandem::control
