// Field maps (tandem/chain/field_map.hpp) that more than one source of the chain uses: a
// message one stage writes and another reads.
#pragma once

#include <type_traits>

#include "tandem/chain/field_map.hpp"
#include "tandem/control/force_sensing.hpp"
#include "tandem/msg/messages.hpp"

namespace tandem::chain::detail {

/// tandem/ft_raw: one sensor's reading (control::FtReading), written by the plant stage and
/// read by the force bridge (and the admittance's own estimate).
inline const auto& ft_reading_fields() {
  static const auto fields = fields::map<msg::FtRaw>(
      fields::bind(&msg::FtRaw::force_n, [](auto& r) -> auto& { return r.force_n; }),
      fields::bind(&msg::FtRaw::torque_nm, [](auto& r) -> auto& { return r.torque_nm; }));
  return fields;
}
static_assert(fields::covers_all<msg::FtRaw, std::remove_cvref_t<decltype(ft_reading_fields())>>(2),   // + sensor_id, header
              "a field of tandem::FtRaw is not mapped: add its line above");

}  // namespace tandem::chain::detail
