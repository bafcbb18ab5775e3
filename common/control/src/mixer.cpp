#include "tandem/control/mixer.hpp"

#include <cmath>
#include <sstream>
#include <stdexcept>
#include <string>

namespace tandem::control {
namespace {

void require_positive(const char* name, double value) {
  if (!(value > 0.0) || !std::isfinite(value)) {
    std::ostringstream msg;
    msg << "Mixer: " << name << " = " << value << ", expected a finite value > 0";
    throw std::invalid_argument(msg.str());
  }
}

}  // namespace

Mixer::Mixer(double arm_length_m, const RotorParams& rotor) : rotor_(rotor) {
  require_positive("arm_length_m", arm_length_m);
  require_positive("rotor.thrust_coeff_n_per_radps2", rotor.thrust_coeff_n_per_radps2);
  require_positive("rotor.moment_coeff_nm_per_radps2", rotor.moment_coeff_nm_per_radps2);
  if (!(rotor.speed_min_radps >= 0.0) || !std::isfinite(rotor.speed_min_radps)) {
    std::ostringstream msg;
    msg << "Mixer: rotor.speed_min_radps = " << rotor.speed_min_radps
        << ", expected a finite value >= 0";
    throw std::invalid_argument(msg.str());
  }
  if (!(rotor.speed_max_radps > rotor.speed_min_radps) || !std::isfinite(rotor.speed_max_radps)) {
    std::ostringstream msg;
    msg << "Mixer: rotor.speed_max_radps = " << rotor.speed_max_radps
        << ", expected a finite value > rotor.speed_min_radps = " << rotor.speed_min_radps;
    throw std::invalid_argument(msg.str());
  }

  const double d = arm_length_m;
  // Drag moment per unit thrust: M_ij = k_m w^2 = c F_ij.
  const double c = rotor.moment_coeff_nm_per_radps2 / rotor.thrust_coeff_n_per_radps2;
  // eq. total_i_thrust_moments, plus configuration: rotor 1 +x, 2 +y, 3 -x, 4 -y.
  thrust_to_wrench_ << 1.0, 1.0, 1.0, 1.0,  //
      0.0, d, 0.0, -d,                       //
      -d, 0.0, d, 0.0,                       //
      c, -c, c, -c;
  // Closed-form inverse: each rotor carries a quarter of the thrust, the arm pair of an axis
  // splits that axis' moment, and the yaw moment is spread over all four drag torques.
  const double q = 0.25;
  const double h = 0.5 / d;
  const double y = 0.25 / c;
  wrench_to_thrust_ << q, 0.0, -h, y,  //
      q, h, 0.0, -y,                    //
      q, 0.0, h, y,                     //
      q, -h, 0.0, -y;
}

Vec4 Mixer::rotor_thrusts(double thrust_n, const Vec3& moment_nm) const {
  const Vec4 wrench(thrust_n, moment_nm.x(), moment_nm.y(), moment_nm.z());
  return wrench_to_thrust_ * wrench;
}

RotorSpeeds Mixer::rotor_speeds(double thrust_n, const Vec3& moment_nm) const {
  const Vec4 thrusts = rotor_thrusts(thrust_n, moment_nm);
  RotorSpeeds out;
  for (int j = 0; j < 4; ++j) {
    // A rotor cannot push downwards: negative thrust maps to the slowest allowed speed.
    const double unclamped =
        thrusts(j) > 0.0 ? std::sqrt(thrusts(j) / rotor_.thrust_coeff_n_per_radps2) : 0.0;
    const bool below = unclamped < rotor_.speed_min_radps || thrusts(j) < 0.0;
    const bool above = unclamped > rotor_.speed_max_radps;
    out.saturated[static_cast<std::size_t>(j)] = below || above;
    out.speed_radps(j) = below   ? rotor_.speed_min_radps
                         : above ? rotor_.speed_max_radps
                                 : unclamped;
  }
  return out;
}

Vec4 Mixer::wrench_from_speeds(const Vec4& speed_radps) const {
  // F_ij = k_f w_ij^2 (eq. total_i_thrust_moments); the sign of w does not matter.
  const Vec4 thrusts = rotor_.thrust_coeff_n_per_radps2 * speed_radps.array().square().matrix();
  return thrust_to_wrench_ * thrusts;
}

}  // namespace tandem::control
