#include "tandem/control/plant_dynamics.hpp"

#include "tandem/control/euler.hpp"

#include <algorithm>
#include <cmath>
#include <sstream>
#include <stdexcept>
#include <string>

namespace tandem::control {
namespace {

[[noreturn]] void fail(const std::string& name, double value, const char* expected) {
  std::ostringstream msg;
  msg << "PlantDynamics: " << name << " = " << value << ", expected " << expected;
  throw std::invalid_argument(msg.str());
}

const VehicleParams& validated(const VehicleParams& v) {
  if (v.uav_count() < 2) fail("attachment_points_m.size()", v.uav_count(), ">= 2 quadrotors");
  if (!(v.total_mass_kg() > 0.0)) fail("total mass", v.total_mass_kg(), "a value > 0");
  if (!(v.gravity_mps2 >= 0.0)) fail("gravity_mps2", v.gravity_mps2, "a value >= 0");
  if (!(v.linear_drag_nspm >= 0.0)) fail("linear_drag_nspm", v.linear_drag_nspm, "a value >= 0");
  if (!(v.angular_drag_nmsprad >= 0.0)) {
    fail("angular_drag_nmsprad", v.angular_drag_nmsprad, "a value >= 0");
  }
  const Vec3 inertia = v.total_inertia_kgm2();
  for (int k = 0; k < 3; ++k) {
    if (!(inertia(k) > 0.0)) {
      fail("total inertia[" + std::to_string(k) + "]", inertia(k), "a value > 0");
    }
  }
  return v;
}

/// The state as the 12 numbers RK4 adds: x <- x + h * dx.
RigidBodyState advanced(const RigidBodyState& s, const StateDerivative& d, double h) {
  RigidBodyState out = s;
  out.position_m += h * d.velocity_mps;
  out.velocity_mps += h * d.accel_mps2;
  out.attitude_rad += h * d.attitude_rate_radps;
  out.angular_rate_radps += h * d.angular_accel_radps2;
  return out;
}

Eigen::Matrix3d rotation_zyx(const Vec3& att) {
  return (Eigen::AngleAxisd(att.z(), Vec3::UnitZ()) * Eigen::AngleAxisd(att.y(), Vec3::UnitY()) *
          Eigen::AngleAxisd(att.x(), Vec3::UnitX()))
      .toRotationMatrix();
}

}  // namespace

PlantDynamics::PlantDynamics(const VehicleParams& vehicle, PlantModel model)
    : vehicle_(validated(vehicle)),
      model_(model),
      mixer_(vehicle.arm_length_m, vehicle.rotor),
      mass_(vehicle.total_mass_kg()),
      inertia_(vehicle.total_inertia_kgm2()) {}

Vec4 PlantDynamics::wrench_from_rotor_speeds(std::span<const Vec4> speeds) const {
  if (static_cast<int>(speeds.size()) != vehicle_.uav_count()) {
    fail("speeds.size()", static_cast<double>(speeds.size()),
         "one entry per quadrotor (attachment_points_m.size())");
  }
  // eq. total_i_thrust_moments per UAV, then eq. contro_input with the allocator's Lambda:
  // U_th = sum F_i, U_m = sum(tau_i + rho_i x F_i e_z).
  Vec4 total = Vec4::Zero();
  for (std::size_t i = 0; i < speeds.size(); ++i) {
    const Vec4 w = mixer_.wrench_from_speeds(speeds[i]);
    const Vec3& rho = vehicle_.attachment_points_m[i];
    total(0) += w(0);
    total.tail<3>() += w.tail<3>() + rho.cross(Vec3(0.0, 0.0, w(0)));
  }
  return total;
}

StateDerivative PlantDynamics::derivative(const RigidBodyState& state,
                                          const PlantInput& input) const {
  const double g = vehicle_.gravity_mps2;
  const double k_dl = vehicle_.linear_drag_nspm;
  const double k_dr = vehicle_.angular_drag_nmsprad;
  const double U = input.thrust_n;
  const Vec3& Um = input.moment_nm;
  const Vec3& v = state.velocity_mps;
  const double phi = state.attitude_rad.x();
  const double theta = state.attitude_rad.y();
  const double psi = state.attitude_rad.z();
  const double sphi = std::sin(phi), cphi = std::cos(phi);
  const double sth = std::sin(theta), cth = std::cos(theta);
  const double spsi = std::sin(psi), cpsi = std::cos(psi);
  const double Ix = inertia_.x(), Iy = inertia_.y(), Iz = inertia_.z();

  StateDerivative d;
  d.velocity_mps = v;
  if (model_ == PlantModel::paper) {
    // eq. state_space_equ as printed (Z-X-Y thrust direction), plus F_h / m_s (ERRATA
    // conventions: the human force acts on the plant).
    const Vec3 thrust_dir(sth * cpsi + sphi * cth * spsi, sth * spsi - sphi * cth * cpsi,
                          cphi * cth);
    d.accel_mps2 = (-k_dl * v + thrust_dir * U + input.human_force_n) / mass_;
    d.accel_mps2.z() -= g;
    // Small-angle assumption of eq. state_space_equ: (p, q, r) = Euler rates.
    const Vec3& rate = state.angular_rate_radps;
    d.attitude_rate_radps = rate;
    d.angular_accel_radps2 << (-k_dr * rate.x() + (Iy - Iz) * rate.y() * rate.z() + Um.x()) / Ix,
        (-k_dr * rate.y() + (Iz - Ix) * rate.x() * rate.z() + Um.y()) / Iy,
        (-k_dr * rate.z() + (Ix - Iy) * rate.x() * rate.y() + Um.z()) / Iz;
  } else {
    // eq. trans_rot_sys with R = Rz Ry Rx and the human force: m a = R e_z U - k_dl v
    // - m g e_z + F_h; I w' = U_m - w x I w - k_dr w with body rates w.
    const Eigen::Matrix3d R = rotation_zyx(state.attitude_rad);
    d.accel_mps2 = (R.col(2) * U - k_dl * v + input.human_force_n) / mass_;
    d.accel_mps2.z() -= g;
    const Vec3& w = state.angular_rate_radps;
    const Vec3 Iw = inertia_.cwiseProduct(w);
    d.angular_accel_radps2 = (Um - w.cross(Iw) - k_dr * w).cwiseQuotient(inertia_);
    d.attitude_rate_radps = euler_rates(state);
  }
  return d;
}

void PlantDynamics::step(RigidBodyState& state, const PlantInput& input, double dt_s,
                         int substeps) const {
  if (!(dt_s > 0.0) || !std::isfinite(dt_s)) fail("dt_s", dt_s, "a finite value > 0");
  if (substeps < 1) fail("substeps", substeps, "an integer >= 1");

  const double weight = mass_ * vehicle_.gravity_mps2;
  const auto lifts = [&](const RigidBodyState& s) {
    const double tilt = std::cos(s.attitude_rad.x()) * std::cos(s.attitude_rad.y());
    return input.thrust_n * tilt + input.human_force_n.z() - weight > 0.0;
  };
  const auto rest = [](RigidBodyState& s) {
    s.position_m.z() = 0.0;
    s.velocity_mps.setZero();
    s.attitude_rad.setZero();
    s.angular_rate_radps.setZero();
    s.on_ground = true;
  };

  // Resting on the ground without enough net lift: the ground carries the system, nothing moves.
  if (state.on_ground && state.position_m.z() <= 0.0 && !lifts(state)) {
    rest(state);
    return;
  }

  // Classic RK4 with the input held over the whole step.
  const double h = dt_s / substeps;
  for (int k = 0; k < substeps; ++k) {
    const StateDerivative k1 = derivative(state, input);
    const StateDerivative k2 = derivative(advanced(state, k1, h / 2.0), input);
    const StateDerivative k3 = derivative(advanced(state, k2, h / 2.0), input);
    const StateDerivative k4 = derivative(advanced(state, k3, h), input);
    StateDerivative sum;
    sum.velocity_mps = k1.velocity_mps + 2.0 * k2.velocity_mps + 2.0 * k3.velocity_mps +
                       k4.velocity_mps;
    sum.accel_mps2 = k1.accel_mps2 + 2.0 * k2.accel_mps2 + 2.0 * k3.accel_mps2 + k4.accel_mps2;
    sum.attitude_rate_radps = k1.attitude_rate_radps + 2.0 * k2.attitude_rate_radps +
                              2.0 * k3.attitude_rate_radps + k4.attitude_rate_radps;
    sum.angular_accel_radps2 = k1.angular_accel_radps2 + 2.0 * k2.angular_accel_radps2 +
                               2.0 * k3.angular_accel_radps2 + k4.angular_accel_radps2;
    state = advanced(state, sum, h / 6.0);
  }

  // Ground contact: the system cannot sink below z = 0.
  if (state.position_m.z() <= 0.0) {
    state.position_m.z() = 0.0;
    if (!lifts(state)) {
      rest(state);
    } else {
      // Lifting but touching: the ground only stops downward motion.
      state.velocity_mps.z() = std::max(state.velocity_mps.z(), 0.0);
      state.on_ground = true;
    }
  } else {
    state.on_ground = false;
  }
}

Vec3 PlantDynamics::euler_rates(const RigidBodyState& state) const {
  if (model_ == PlantModel::paper) return state.angular_rate_radps;
  return euler_rates_zyx(state.attitude_rad, state.angular_rate_radps);
}

Vec3 PlantDynamics::body_rates(const RigidBodyState& state) const {
  // Rigid-body model: the state holds body rates. Paper model: it identifies body rates with
  // Euler rates (its small-angle assumption), so the stored rates serve as both.
  return state.angular_rate_radps;
}

}  // namespace tandem::control
