// Topic names and QoS of the Tandem system (docs/topics.md is the table for users).
#pragma once

#include <string>

#include "tandem/bus/backend.hpp"

namespace tandem::runtime {

enum class Mode { lockstep, realtime };
Mode parse_mode(const std::string& text);   // throws std::invalid_argument naming the value
const char* to_string(Mode mode);

namespace topics {
inline const std::string ft_raw = "tandem/ft_raw";
inline const std::string human_wrench = "tandem/human_wrench";
inline const std::string reference = "tandem/reference";
inline const std::string setpoint = "tandem/setpoint";
inline const std::string wrench_cmd = "tandem/wrench_cmd";
/// The allocation is not one topic but N: each UAV's slice of u_d* on its own topic under
/// this name, allocation_slice(i), so that agent i receives and is granted only its own. The
/// name itself is the stream's: faults on it apply to every slice (bus/faults.hpp), the
/// monitor and the recordings gather the slices under it, failsafe transitions name it.
inline const std::string allocation = "tandem/allocation";
inline const std::string rotor_cmd = "tandem/rotor_cmd";
inline const std::string state = "tandem/state";
inline const std::string heartbeat = "tandem/heartbeat";
inline const std::string status = "tandem/status";
inline const std::string position_ctrl_state = "tandem/position_ctrl_state";
inline const std::string admittance_state = "tandem/admittance_state";
inline const std::string bridge_state = "tandem/bridge_state";
/// A person's live push (HumanForceCmd), applied by the plant in realtime.
inline const std::string human_force_cmd = "tandem/human_force_cmd";

/// UAV `uav_id`'s slice of the allocation: "tandem/allocation/uav<uav_id>" (uav_id 1..N).
std::string allocation_slice(int uav_id);
/// True for every slice topic of the allocation.
bool is_allocation_slice(const std::string& topic);
}  // namespace topics

/// The topics a hot-standby pair publishes (setpoint, wrench_cmd, every allocation slice and
/// position_ctrl_state): with hot standby on, EXCLUSIVE ownership for every reader and writer,
/// so that a consumer takes only the strongest live writer's samples (docs/failsafe.md).
bool is_standby_topic(const std::string& topic);

/// Hot standby on or off for this process (control.standby.enabled; set once by the service
/// context before any endpoint exists): qos_for gives the standby topics EXCLUSIVE ownership.
void use_standby_ownership(bool on);
bool standby_ownership();

/// A writer's QoS on a standby topic: its ownership strength and a liveliness lease (readers
/// keep an infinite requested lease, which accepts any offered one).
bus::Qos standby_writer_qos(bus::Qos qos, double liveliness_lease_ms, int32_t strength);

/// QoS of a topic in a mode. Lockstep: reliable with deep history (no sample of a step may be
/// lost, and keyed topics keep every instance). Realtime: the control streams are best-effort
/// KEEP_LAST 1 (a late sample is worth nothing; the newest wins) with a deadline of a few
/// periods as an extra staleness signal. Heartbeats are reliable in both.
bus::Qos qos_for(const std::string& topic, Mode mode, double rate_hz);

}  // namespace tandem::runtime
