// The recorder's vendor-neutral CDR encoder (common/record) against Fast DDS's own serializer
// (fastddsgen's types, filled through the backend's generated conversion): for every message
// type, with every field set to a distinct value, the bytes must be identical -- the recording
// holds the samples exactly as RTPS carries them.
#include <gtest/gtest.h>

#include <fastdds/rtps/common/SerializedPayload.h>

#include <string>
#include <tuple>
#include <type_traits>
#include <vector>

#include "fastdds_types.hpp"
#include "tandem/msg/messages.hpp"
#include "tandem/record/cdr.hpp"

namespace {

template <class T>
struct is_array : std::false_type {};
template <class T, std::size_t N>
struct is_array<std::array<T, N>> : std::true_type {};

// Every primitive a different value, every string a different length.
struct Filler {
  int n = 0;
  template <class V>
  void operator()(const char*, V& v) {
    ++n;
    if constexpr (std::is_same_v<V, bool>) {
      v = n % 2 == 1;
    } else if constexpr (std::is_floating_point_v<V>) {
      v = static_cast<V>(n * 1.25 - 100.0);
    } else if constexpr (std::is_integral_v<V>) {
      v = static_cast<V>(n * 7 + 1);
    } else if constexpr (std::is_same_v<V, std::string>) {
      v = std::string(static_cast<std::size_t>(n % 5), static_cast<char>('a' + n % 26));
    } else if constexpr (is_array<V>::value) {
      for (auto& e : v) (*this)("", e);
    } else {
      v.visit(*this);
    }
  }
};

template <class T>
void check_type() {
  SCOPED_TRACE(T::kTypeName);
  T app;
  Filler fill;
  app.visit(fill);
  const std::vector<std::uint8_t> ours = tandem::record::encode_cdr(app);

  const auto* entry = tandem::bus::fastdds_gen::find_type(T::kTypeName);
  ASSERT_NE(entry, nullptr);
  auto* type = entry->create_type();
  void* fast = entry->create_sample();
  entry->to_fast(&app, fast);
  eprosima::fastrtps::rtps::SerializedPayload_t payload(type->m_typeSize + 64);
  ASSERT_TRUE(type->serialize(fast, &payload));
  const std::vector<std::uint8_t> theirs(payload.data, payload.data + payload.length);
  entry->delete_sample(fast);
  delete type;

  ASSERT_GE(theirs.size(), ours.size());
  EXPECT_EQ(std::vector<std::uint8_t>(theirs.begin(), theirs.begin() + static_cast<long>(ours.size())), ours);
  // Fast DDS may pad the payload to a multiple of 4; anything beyond our bytes is that padding.
  for (std::size_t i = ours.size(); i < theirs.size(); ++i) EXPECT_EQ(theirs[i], 0) << "byte " << i;
  EXPECT_LT(theirs.size() - ours.size(), 4u);
}

template <class Tuple, std::size_t... I>
void check_all(std::index_sequence<I...>) {
  (check_type<std::tuple_element_t<I, Tuple>>(), ...);
}

}  // namespace

TEST(CdrCrossCheck, EveryMessageTypeEncodesLikeFastDds) {
  check_all<tandem::msg::AllMessages>(std::make_index_sequence<std::tuple_size_v<tandem::msg::AllMessages>>{});
}
