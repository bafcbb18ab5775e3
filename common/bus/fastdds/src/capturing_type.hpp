// A Fast DDS type support that is the generated one, except that a reader can take a sample's
// serialized bytes instead of its decoded value (RawReader::take_serialized): Fast DDS 2.9's
// DataReader has no take of the serialized payload, but its take deserializes through the type
// support on the calling thread. While a CaptureScope is open on a thread, deserialize()
// copies the payload (the encapsulation header and the CDR, as they came off the wire) into the
// scope's buffer and decodes nothing. Everything else is the generated type's.
#pragma once

#include <fastdds/dds/topic/TopicDataType.hpp>

#include <cstdint>
#include <memory>
#include <vector>

namespace tandem::bus::fastdds_detail {

class CapturingType final : public eprosima::fastdds::dds::TopicDataType {
 public:
  explicit CapturingType(eprosima::fastdds::dds::TopicDataType* generated) : generated_(generated) {
    setName(generated_->getName());
    m_typeSize = generated_->m_typeSize;
    m_isGetKeyDefined = generated_->m_isGetKeyDefined;
  }

  /// While alive, deserialize() on this thread captures into `bytes`.
  class CaptureScope {
   public:
    explicit CaptureScope(std::vector<std::uint8_t>& bytes) { target() = &bytes; }
    ~CaptureScope() { target() = nullptr; }
    CaptureScope(const CaptureScope&) = delete;
    CaptureScope& operator=(const CaptureScope&) = delete;
  };

  bool serialize(void* data, eprosima::fastrtps::rtps::SerializedPayload_t* payload) override {
    return generated_->serialize(data, payload);
  }
  bool deserialize(eprosima::fastrtps::rtps::SerializedPayload_t* payload, void* data) override {
    if (std::vector<std::uint8_t>* bytes = target()) {
      bytes->assign(payload->data, payload->data + payload->length);
      return true;
    }
    return generated_->deserialize(payload, data);
  }
  std::function<uint32_t()> getSerializedSizeProvider(void* data) override {
    return generated_->getSerializedSizeProvider(data);
  }
  void* createData() override { return generated_->createData(); }
  void deleteData(void* data) override { generated_->deleteData(data); }
  bool getKey(void* data, eprosima::fastrtps::rtps::InstanceHandle_t* handle, bool force_md5 = false) override {
    return generated_->getKey(data, handle, force_md5);
  }
  bool is_bounded() const override { return generated_->is_bounded(); }
  // Not plain: a plain type's samples may be loaned out of shared memory without deserialize().
  bool is_plain() const override { return false; }

 private:
  static std::vector<std::uint8_t>*& target() {
    thread_local std::vector<std::uint8_t>* bytes = nullptr;
    return bytes;
  }
  std::unique_ptr<eprosima::fastdds::dds::TopicDataType> generated_;
};

}  // namespace tandem::bus::fastdds_detail
