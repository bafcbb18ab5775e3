// A vendor-neutral CDR encoder for the project's message structs, written over the generated
// visit(), so that it needs no per-type code. The bytes are what RTPS carries for our @final
// types: the 4-byte encapsulation header CDR_LE {0x00, 0x01, 0x00, 0x00}, then plain XCDR1 --
// every primitive aligned to its size (at most 8) relative to the end of the header, booleans
// as one byte, strings as a uint32 length (with the terminating NUL) and the characters plus
// NUL, fixed arrays element by element, nested structs member by member in IDL order.
// tools/tandem_cli/recording.py decodes them from the same IDL.
#pragma once

#include <array>
#include <bit>
#include <cstdint>
#include <cstring>
#include <string>
#include <type_traits>
#include <vector>

namespace tandem::record {

static_assert(std::endian::native == std::endian::little, "the encoder writes host order as CDR_LE");

inline constexpr std::array<std::uint8_t, 4> kCdrLeHeader{0x00, 0x01, 0x00, 0x00};

class CdrWriter {
 public:
  CdrWriter() { bytes_.assign(kCdrLeHeader.begin(), kCdrLeHeader.end()); }

  template <class T>
  void put(const T& value) {
    if constexpr (std::is_same_v<T, bool>) {
      bytes_.push_back(value ? 1 : 0);
    } else if constexpr (std::is_arithmetic_v<T>) {
      align(sizeof(T));
      const auto* p = reinterpret_cast<const std::uint8_t*>(&value);
      bytes_.insert(bytes_.end(), p, p + sizeof(T));
    } else if constexpr (std::is_same_v<T, std::string>) {
      put(static_cast<std::uint32_t>(value.size() + 1));
      bytes_.insert(bytes_.end(), value.begin(), value.end());
      bytes_.push_back(0);
    } else if constexpr (requires { std::tuple_size<T>::value; typename T::value_type; }) {
      for (const auto& element : value) put(element);
    } else {
      value.visit([this](const char*, const auto& member) { put(member); });
    }
  }

  const std::vector<std::uint8_t>& bytes() const { return bytes_; }
  std::vector<std::uint8_t> take() { return std::move(bytes_); }

 private:
  // XCDR1 aligns to the size of the primitive, measured from the end of the encapsulation header.
  void align(std::size_t size) {
    const std::size_t offset = bytes_.size() - kCdrLeHeader.size();
    const std::size_t pad = (size - offset % size) % size;
    bytes_.insert(bytes_.end(), pad, 0);
  }
  std::vector<std::uint8_t> bytes_;
};

/// The serialized sample with its encapsulation header.
template <class T>
std::vector<std::uint8_t> encode_cdr(const T& sample) {
  CdrWriter w;
  w.put(sample);
  return w.take();
}

}  // namespace tandem::record
