#include "tandem/control/profiles.hpp"

#include <sstream>
#include <stdexcept>

namespace tandem::control {

ProfilePoint quintic(double t_s, double duration_s, double from, double to) {
  if (!(duration_s >= 0.0)) {
    std::ostringstream msg;
    msg.precision(17);
    msg << "quintic: duration_s = " << duration_s << " (expected >= 0)";
    throw std::invalid_argument(msg.str());
  }
  // A zero-length transition is a jump to the target.
  if (duration_s == 0.0 || t_s >= duration_s) return {to, 0.0, 0.0};
  if (t_s <= 0.0) return {from, 0.0, 0.0};
  // s(tau) = 10 tau^3 - 15 tau^4 + 6 tau^5: zero rate and acceleration at both ends (E18).
  const double tau = t_s / duration_s;
  const double delta = to - from;
  const double tau2 = tau * tau;
  const double tau3 = tau2 * tau;
  const double s = tau3 * (10.0 - 15.0 * tau + 6.0 * tau2);
  const double ds = 30.0 * tau2 * (1.0 - 2.0 * tau + tau2);
  const double dds = 60.0 * tau * (1.0 - 3.0 * tau + 2.0 * tau2);
  return {from + delta * s, delta * ds / duration_s, delta * dds / (duration_s * duration_s)};
}

}  // namespace tandem::control
