// tandem::bus::Qos -> Cyclone QoS.
#include <string>

#include "cyclone_backend.hpp"

namespace tandem::bus::cyclonedds {

namespace {

dds_duration_t to_dds(Duration d, const std::string& what, const std::string& topic) {
  if (d < Duration::zero()) {
    throw BusError("topic '" + topic + "': " + what + " is " + std::to_string(d.count()) +
                   " ns: expected zero (none) or a positive duration");
  }
  // Zero means "not set" in tandem::bus::Qos, infinite in DDS terms.
  return d == Duration::zero() ? DDS_INFINITY : static_cast<dds_duration_t>(d.count());
}

}  // namespace

// The history depth is the bus's to check (check_endpoint), for both vendors.
dds_qos_t* make_qos(const Qos& qos, bool for_writer, const std::string& topic) {
  const dds_duration_t deadline = to_dds(qos.deadline, "deadline", topic);
  const dds_duration_t lease = to_dds(qos.liveliness_lease, "liveliness_lease", topic);

  dds_qos_t* q = dds_create_qos();
  // A reliable write blocks at most 1 s when the writer's history is full of unacknowledged
  // samples, then fails: a stuck reader must not stall a control loop indefinitely.
  if (qos.reliability == Reliability::reliable) {
    dds_qset_reliability(q, DDS_RELIABILITY_RELIABLE, DDS_SECS(1));
  } else {
    dds_qset_reliability(q, DDS_RELIABILITY_BEST_EFFORT, 0);
  }
  dds_qset_durability(q, qos.durability == Durability::transient_local ? DDS_DURABILITY_TRANSIENT_LOCAL
                                                                        : DDS_DURABILITY_VOLATILE);
  dds_qset_history(q, DDS_HISTORY_KEEP_LAST, qos.history_depth);
  // KEEP_LAST bounds what is kept per instance by the depth; instances (keys) and the total
  // stay unlimited so that a new key is never rejected.
  dds_qset_resource_limits(q, DDS_LENGTH_UNLIMITED, DDS_LENGTH_UNLIMITED, qos.history_depth);
  dds_qset_deadline(q, deadline);
  dds_qset_liveliness(q, DDS_LIVELINESS_AUTOMATIC, lease);
  dds_qset_ownership(q, qos.ownership == Ownership::exclusive ? DDS_OWNERSHIP_EXCLUSIVE
                                                              : DDS_OWNERSHIP_SHARED);
  if (for_writer) dds_qset_ownership_strength(q, qos.ownership_strength);
  return q;
}

}  // namespace tandem::bus::cyclonedds
