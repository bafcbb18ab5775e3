// The state a participant's writers and readers share: the participant, its publisher and
// subscriber, its topics and their types.
#include <fastdds/dds/domain/DomainParticipantFactory.hpp>
#include <fastdds/dds/topic/TypeSupport.hpp>

#include "capturing_type.hpp"
#include "fast_backend.hpp"

namespace tandem::bus::fastdds {

ParticipantState::~ParticipantState() {
  if (participant) {
    participant->delete_contained_entities();
    dds::DomainParticipantFactory::get_instance()->delete_participant(participant);
  }
  if (participant_id >= 0) release_participant_id(participant_id);
}

ParticipantState::TopicEntry ParticipantState::topic(const std::string& name, const std::string& type_name) {
  std::lock_guard lock(mutex);
  if (auto it = topics.find(name); it != topics.end()) {
    if (type_name != it->second.type->name) {
      throw BusError("topic '" + name + "' has type " + it->second.type->name +
                     " in this participant: cannot use it with type " + type_name);
    }
    return it->second;
  }
  const TypeEntry* type = fastdds_gen::find_type(type_name);
  if (!type) {
    std::string known;
    for (auto* t = fastdds_gen::types_begin(); t != fastdds_gen::types_end(); ++t) {
      known += (known.empty() ? "" : ", ") + std::string(t->name);
    }
    throw BusError("topic '" + name + "': no Fast DDS type '" + type_name +
                   "' in this build: expected one of " + known);
  }
  if (!participant->find_type(type->name).get()) {
    dds::TypeSupport support(new fastdds_detail::CapturingType(type->create_type()));
    // No type object/information: Cyclone DDS rejects Fast DDS's TYPE_INFORMATION and then no
    // data flows between the vendors even though both report a match.
    support->auto_fill_type_information(false);
    support->auto_fill_type_object(false);
    if (support.register_type(participant) != ReturnCode_t::RETCODE_OK) {
      throw BusError("Fast DDS could not register type " + type_name + " for topic '" + name + "'" + security_hint);
    }
  }
  dds::Topic* t = participant->create_topic(name, type->name, dds::TOPIC_QOS_DEFAULT);
  if (!t) {
    throw BusError("Fast DDS could not create topic '" + name + "' of type " + type_name + security_hint);
  }
  return topics.emplace(name, TopicEntry{t, type}).first->second;
}

}  // namespace tandem::bus::fastdds
