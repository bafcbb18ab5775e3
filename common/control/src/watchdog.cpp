#include "tandem/control/watchdog.hpp"

#include <algorithm>
#include <cmath>
#include <numbers>
#include <sstream>

#include "parameter_error.hpp"

namespace tandem::control {

LossOfControlWatchdog::LossOfControlWatchdog(const FailsafeParams& params)
    : max_tilt_rad_(params.watchdog_max_tilt_deg * std::numbers::pi / 180.0),
      max_rate_radps_(params.watchdog_max_body_rate_radps) {
  if (!(params.watchdog_max_tilt_deg > 0.0 && params.watchdog_max_tilt_deg <= 90.0))
    detail::reject_parameter("LossOfControlWatchdog", "watchdog_max_tilt_deg", params.watchdog_max_tilt_deg, "in (0, 90]");
  if (!(params.watchdog_max_body_rate_radps > 0.0) || !std::isfinite(params.watchdog_max_body_rate_radps))
    detail::reject_parameter("LossOfControlWatchdog", "watchdog_max_body_rate_radps", params.watchdog_max_body_rate_radps,
                             "> 0 and finite");
}

std::optional<std::string> LossOfControlWatchdog::check(const Vec3& attitude_rad, const Vec3& body_rate_radps) const {
  if (!attitude_rad.allFinite() || !body_rate_radps.allFinite()) return std::string("non-finite attitude or body rate");
  // Tilt of the body z axis from the vertical: cos(tilt) = cos(roll) cos(pitch).
  const double tilt = std::acos(std::clamp(std::cos(attitude_rad.x()) * std::cos(attitude_rad.y()), -1.0, 1.0));
  // The text is built only when the watchdog trips: check() runs every period on every agent,
  // and a stream costs an allocation and a locale each time.
  if (tilt > max_tilt_rad_) {
    std::ostringstream why;
    why << "loss of control: tilt " << tilt * 180.0 / std::numbers::pi << " deg > " << max_tilt_rad_ * 180.0 / std::numbers::pi
        << " deg";
    return why.str();
  }
  const double rate = std::hypot(body_rate_radps.x(), body_rate_radps.y());
  if (rate > max_rate_radps_) {
    std::ostringstream why;
    why << "loss of control: roll/pitch rate " << rate << " rad/s > " << max_rate_radps_ << " rad/s";
    return why.str();
  }
  return std::nullopt;
}

double state_loss_speed_scale(const FailsafeParams& params, double since_loss_s) {
  if (!(since_loss_s > params.state_loss_hold_s)) return 1.0;   // also for NaN: hold
  const double thrust_fraction = 1.0 - (since_loss_s - params.state_loss_hold_s) / params.state_loss_ramp_s;
  return thrust_fraction > 0.0 ? std::sqrt(thrust_fraction) : 0.0;
}

}  // namespace tandem::control
