// Allocation of the total wrench [U_th, U_m] to the N quadrotors (eq. contro_input, b_matrix,
// h_matrix, optim_cont_final) with thrust-priority desaturation (ERRATA "Other defaults").
#pragma once

#include <array>
#include <utility>
#include <vector>

#include "tandem/control/mixer.hpp"
#include "tandem/control/params.hpp"

namespace tandem::control {

/// Up to this many quadrotors; per-UAV vectors then live on the stack (no allocation per step).
inline constexpr int kMaxUavs = 16;
/// A vector with 4 entries per UAV (u_d, rotor thrusts), at most 4 * kMaxUavs long.
using PerUavVector = Eigen::Matrix<double, Eigen::Dynamic, 1, 0, 4 * kMaxUavs, 1>;

struct AllocationResult {
  PerUavVector u_d;                 // allocated u_d (4N): [F_q1, tau_q1(3), F_q2, ...]
  PerUavVector u_d_unsaturated;     // the plain weighted pseudo-inverse of the request
  Vec4 requested = Vec4::Zero();    // [U_th, U_m]
  Vec4 allocated = Vec4::Zero();    // Lambda * u_d
  Vec4 unallocated = Vec4::Zero();  // requested - allocated
  double rollpitch_scale = 1.0;     // factor applied to U_m1, U_m2
  double yaw_scale = 1.0;           // factor applied to U_m3
  bool thrust_capped = false;
  /// Per UAV and rotor: true where the pseudo-inverse solution needed a rotor thrust outside
  /// [k_f w_min^2, k_f w_max^2].
  /// The first uav_count() entries are meaningful (a fixed array: no allocation per step).
  std::array<std::array<bool, 4>, kMaxUavs> rotor_saturated{};
};

/// UAVs whose u_d is fixed, not allocated: a UAV whose agent is lost flies its held rotor
/// command, and the plant reports the wrench [F_qi, tau_qi] it produces (PlantState.held_*).
struct FixedUavs {
  std::array<bool, kMaxUavs> fixed{};
  std::array<Vec4, kMaxUavs> u_d{};   // [F_qi, tau_qi(3)] of each fixed UAV
  int count(int uav_count) const;
};

class Allocator {
 public:
  Allocator(const VehicleParams& model, const AllocationParams& params);

  int uav_count() const { return uav_count_; }
  /// Lambda (4 x 4N) built from the attachment points (eq. b_matrix generalised to N):
  /// U_th = sum F_qi, U_m = sum (tau_qi + rho_i x F_qi e_z).
  const Eigen::MatrixXd& lambda() const { return lambda_; }
  /// sigma (4N); Gamma = sqrt(diag(sigma)) (eq. h_matrix).
  const Eigen::VectorXd& sigma() const { return sigma_; }
  /// eq. optim_cont_final: u_d* = G^-2 L^T (L G^-2 L^T)^-1 w, G = Gamma.
  PerUavVector pseudo_inverse(const Vec4& wrench) const;
  /// Pseudo-inverse plus thrust-priority desaturation: cap U_th, then scale the yaw moment,
  /// then roll and pitch, by the largest factors that keep every rotor feasible.
  AllocationResult allocate(const Vec4& wrench) const;
  /// Re-allocation around fixed UAVs (allocate() when none is fixed): their contribution
  /// Lambda_fixed u_fixed (eq. contro_input) is subtracted from the request, and eq.
  /// optim_cont_final is solved over the remaining UAVs' columns of Lambda with their sigma
  /// (eq. h_matrix, cost_fun). Desaturation within every remaining rotor's range, as
  /// allocate(), but **moments first**: the remaining UAVs must also balance the fixed ones'
  /// offset thrust and moments, which leaves a narrow thrust range (N = 2 at hover: about
  /// 2 F_fixed +- 2 N) at whose ends one direction of roll is gone. The thrust is therefore the
  /// request's clamped to the range in which the requested roll and pitch moments are feasible;
  /// if they are feasible at no thrust, they are scaled by the largest a in [0, 1] for which
  /// one is, and the thrust is the request's clamped to that range; then the yaw moment is
  /// scaled by the largest feasible b at that thrust. If even zero moment is infeasible (the
  /// fixed wrench cannot be balanced), a = b = 0 and the thrust is the middle of the crossed
  /// range. The total thrust also stays within [min_thrust_n(), max_thrust_n()]. A fixed UAV's
  /// slice of u_d is its fixed u_d; every fixed rotor counts as not saturated.
  AllocationResult allocate_around(const Vec4& wrench, const FixedUavs& fixed) const;
  /// The achievable set of allocate_around() per axis: the largest |U_m,i| (the smaller of the
  /// two directions) that it delivers unscaled with the other two moments zero, at the middle
  /// of the thrust range left with zero moment (at its ends one direction is gone; moments first,
  /// allocate_around() moves the thrust there for it). moment_authority(thrust_n) when nothing
  /// is fixed.
  Vec3 moment_authority_around(double thrust_n, const FixedUavs& fixed) const;
  /// The achievable set of allocate(), per axis: the largest |U_m,i| (in either direction, the
  /// smaller of the two) that allocate() delivers unscaled at total thrust `thrust_n` with the
  /// other two moments zero. What a saturation-aware attitude controller may ask for.
  Vec3 moment_authority(double thrust_n) const;
  /// The total thrust allocate() delivers: [N 4 k_f w_min^2, thrust cap].
  double min_thrust_n() const { return min_thrust_n_; }
  double max_thrust_n() const { return thrust_cap_n_; }

 private:
  int uav_count_;
  Mixer mixer_;
  double thrust_cap_n_;
  double min_thrust_n_;
  Eigen::MatrixXd lambda_;
  Eigen::VectorXd sigma_;
  using PerUavMatrix = Eigen::Matrix<double, Eigen::Dynamic, 4, 0, 4 * kMaxUavs, 4>;
  /// eq. optim_cont_final over the free UAVs' columns (allocate_around).
  struct Around {
    int free_count = 0;
    std::array<int, kMaxUavs> free_uav{};   // free column block j -> UAV index
    PerUavVector u_fixed;
    Vec4 w_fixed = Vec4::Zero();            // Lambda_fixed u_fixed
    Eigen::Matrix<double, Eigen::Dynamic, 4, 0, 4 * kMaxUavs, 4> pinv, rotor_thrusts;
    PerUavVector f_base;                    // free rotor thrusts for a zero total wrench
  };
  Around around(const FixedUavs& fixed) const;
  /// The range of U_th in which every free rotor is feasible with moment rotor thrusts `f_moment`
  /// added (lo > hi: none).
  std::pair<double, double> thrust_range_around(const Around& a, const PerUavVector& f_moment) const;
  PerUavMatrix pinv_;               // 4N x 4, precomputed
  PerUavMatrix wrench_to_rotor_thrusts_;   // 4N x 4: each UAV's mixer inverse after pinv_
};

}  // namespace tandem::control
