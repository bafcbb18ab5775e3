// Fuzz target for the generic sample validators of tandem/runtime/validate.hpp.
//
// Every message type of tandem::msg::AllMessages is filled from the same input bytes, field by
// field through the generated visit(): doubles (and floats) take raw bit patterns, so NaN,
// infinities, denormals and negative zero all occur; integers take raw bytes, bools one bit,
// strings a length byte and then that many bytes. Bytes past the end of the input read as 0.
//
// Checks, per type:
//  - first_non_finite(sample) reports a field iff some floating-point field is non-finite, and
//    the field it names is the first one in visit() order, spelt "path = value" with the path
//    as validate.hpp writes it ("header.stamp_ns", "force_n[1]"). The harness decides
//    finiteness from the exponent bits, independently of std::isfinite.
//  - first_out_of_bounds(sample), when validate.hpp provides it, must not crash, must report
//    something whenever a field is non-finite (no bound admits NaN or infinity), and its
//    report must not be empty. Which finite values it rejects is its own table's business
//    and is not judged here.
#include <algorithm>
#include <array>
#include <cstddef>
#include <cstdint>
#include <cstdio>
#include <cstring>
#include <optional>
#include <string>
#include <tuple>
#include <type_traits>
#include <utility>
#include <vector>

#include "fuzz_support.hpp"
#include "tandem/msg/messages.hpp"
#include "tandem/runtime/validate.hpp"

namespace {

/// The input as a stream that yields zeros once exhausted, so every field gets a value
/// whatever the input length.
class ByteStream {
 public:
  ByteStream(const uint8_t* data, size_t size) : data_(data), size_(size) {}

  void read(void* out, size_t n) {
    const size_t available = pos_ < size_ ? std::min(n, size_ - pos_) : 0;
    if (available > 0) std::memcpy(out, data_ + pos_, available);
    std::memset(static_cast<uint8_t*>(out) + available, 0, n - available);
    pos_ += available;
  }
  uint8_t byte() {
    uint8_t b = 0;
    read(&b, 1);
    return b;
  }

 private:
  const uint8_t* data_;
  size_t size_;
  size_t pos_ = 0;
};

template <class T>
struct is_std_array : std::false_type {};
template <class T, std::size_t N>
struct is_std_array<std::array<T, N>> : std::true_type {};
template <class T>
struct is_std_vector : std::false_type {};
template <class T, class A>
struct is_std_vector<std::vector<T, A>> : std::true_type {};

template <class T>
concept Visitable = requires(T& t) { t.visit([](const char*, auto&) {}); };

template <class T>
void fill(T& value, ByteStream& in) {
  if constexpr (std::is_same_v<T, bool>) {
    value = (in.byte() & 1U) != 0;  // any other byte would be an invalid bool (UB)
  } else if constexpr (std::is_arithmetic_v<T> || std::is_enum_v<T>) {
    in.read(&value, sizeof value);
  } else if constexpr (std::is_same_v<T, std::string>) {
    value.resize(in.byte());
    in.read(value.data(), value.size());
  } else if constexpr (is_std_array<T>::value) {
    for (auto& element : value) fill(element, in);
  } else if constexpr (is_std_vector<T>::value) {
    value.resize(in.byte() % 8);  // IDL sequences: short, the elements are what matter
    for (auto& element : value) fill(element, in);
  } else if constexpr (Visitable<T>) {
    value.visit([&](const char*, auto& field) { fill(field, in); });
  } else {
    // A new kind of IDL field: extend fill() and first_bad() rather than skip it silently.
    static_assert(sizeof(T) == 0, "fuzz_messages: unhandled field type");
  }
}

/// Non-finite from the bits: exponent all ones (infinity or NaN).
template <class F>
bool non_finite_bits(F value) {
  if constexpr (sizeof(F) == 8) {
    uint64_t bits = 0;
    std::memcpy(&bits, &value, sizeof bits);
    return ((bits >> 52) & 0x7FFU) == 0x7FFU;
  } else if constexpr (sizeof(F) == 4) {
    uint32_t bits = 0;
    std::memcpy(&bits, &value, sizeof bits);
    return ((bits >> 23) & 0xFFU) == 0xFFU;
  } else {
    static_assert(sizeof(F) == 0, "fuzz_messages: unhandled floating-point width");
  }
}

/// The path of the first non-finite floating-point field, in visit() order.
template <class T>
void first_bad(const std::string& path, const T& value, std::optional<std::string>& bad) {
  if (bad) return;
  if constexpr (std::is_floating_point_v<T>) {
    if (non_finite_bits(value)) bad = path;
  } else if constexpr (is_std_array<T>::value || is_std_vector<T>::value) {
    for (std::size_t i = 0; i < value.size(); ++i)
      first_bad(path + "[" + std::to_string(i) + "]", value[i], bad);
  } else if constexpr (Visitable<T>) {
    value.visit([&](const char* field, const auto& v) {
      first_bad(path.empty() ? std::string(field) : path + "." + field, v, bad);
    });
  }
}

bool is_non_finite_text(const std::string& text) {
  return text == "nan" || text == "-nan" || text == "inf" || text == "-inf";
}

}  // namespace

// The out-of-bounds check may not exist yet: look it up the way a call site would, and fuzz it
// only if some overload accepts a bare sample.
namespace probe {
using namespace tandem::runtime;
template <class T>
concept HasOutOfBounds = requires(const T& sample) { first_out_of_bounds(sample); };

/// Runs first_out_of_bounds when it exists; a non-finite value is out of every bound, so it
/// must report something whenever `non_finite` is set.
template <class T>
void out_of_bounds(const T& sample, const std::optional<std::string>& non_finite) {
  if constexpr (HasOutOfBounds<T>) {
    const auto result = first_out_of_bounds(sample);
    if constexpr (requires { result.has_value(); std::string(*result); }) {
      if (result.has_value()) {
        // Copy the report in full, so that a dangling or garbled string shows up under ASan.
        const std::string text(*result);
        if (text.empty())
          tandem::fuzz::violated(std::string(T::kTypeName) +
                                 ": first_out_of_bounds reported an empty message");
      } else if (non_finite) {
        tandem::fuzz::violated(std::string(T::kTypeName) +
                               ": first_out_of_bounds accepted non-finite field " + *non_finite);
      }
    }
  }
}
}  // namespace probe

namespace {

template <class Msg>
void check(const uint8_t* data, size_t size) {
  Msg sample{};
  ByteStream in(data, size);
  fill(sample, in);

  std::optional<std::string> expected;
  first_bad(std::string(), sample, expected);
  const std::optional<std::string> reported = tandem::runtime::first_non_finite(sample);

  const std::string type = Msg::kTypeName;
  if (!expected && reported)
    tandem::fuzz::violated(type + ": first_non_finite reported '" + *reported +
                           "' but every floating-point field is finite");
  if (expected && !reported)
    tandem::fuzz::violated(type + ": first_non_finite missed non-finite field " + *expected);
  if (expected) {
    const std::string prefix = *expected + " = ";
    if (reported->compare(0, prefix.size(), prefix) != 0 ||
        !is_non_finite_text(reported->substr(prefix.size())))
      tandem::fuzz::violated(type + ": first_non_finite reported '" + *reported +
                             "', expected the first non-finite field '" + *expected +
                             " = nan|inf'");
  }
  probe::out_of_bounds(sample, expected);
}

template <class... Msgs>
void check_all(std::tuple<Msgs...>*, const uint8_t* data, size_t size) {
  (check<Msgs>(data, size), ...);
}

}  // namespace

extern "C" int LLVMFuzzerInitialize(int*, char***) {
  std::fprintf(stderr, "fuzz_messages: %zu message types, first_out_of_bounds %s\n",
               std::tuple_size_v<tandem::msg::AllMessages>,
               probe::HasOutOfBounds<tandem::msg::PlantState> ? "fuzzed" : "absent (skipped)");
  return 0;
}

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
  check_all(static_cast<tandem::msg::AllMessages*>(nullptr), data, size);
  return 0;
}
