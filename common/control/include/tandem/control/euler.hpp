// Z-Y-X Euler kinematics, R = Rz(psi) Ry(theta) Rx(phi): the Euler rates of body rates. Shared
// by the built-in rigid-body model (control::PlantDynamics) and the DART world.
#pragma once

#include <cmath>

#include "tandem/control/params.hpp"

namespace tandem::control {

/// (phi', theta', psi') = W(phi, theta) (p, q, r).
inline Vec3 euler_rates_zyx(const Vec3& attitude_rad, const Vec3& body_rates_radps) {
  const double phi = attitude_rad.x();
  const double theta = attitude_rad.y();
  const Vec3& w = body_rates_radps;
  const double sphi = std::sin(phi), cphi = std::cos(phi);
  const double tth = std::tan(theta), cth = std::cos(theta);
  return {w.x() + sphi * tth * w.y() + cphi * tth * w.z(), cphi * w.y() - sphi * w.z(),
          (sphi * w.y() + cphi * w.z()) / cth};
}

}  // namespace tandem::control
