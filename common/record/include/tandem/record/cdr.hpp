// A vendor-neutral CDR encoder for the project's message structs, written over the generated
// visit(), so that it needs no per-type code. The bytes are what RTPS carries for our @final
// types: the 4-byte encapsulation header CDR_LE {0x00, 0x01, 0x00, 0x00}, then plain XCDR1 --
// every primitive aligned to its size (at most 8) relative to the end of the header, booleans
// as one byte, strings as a uint32 length (with the terminating NUL) and the characters plus
// NUL, fixed arrays element by element, nested structs member by member in IDL order.
// CdrReader is its inverse (a recording read back); tools/tandem_cli/recording.py decodes the
// same bytes from the IDL.
#pragma once

#include <array>
#include <bit>
#include <cstdint>
#include <cstring>
#include <optional>
#include <span>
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

/// Decodes what CdrWriter encodes (and what either vendor sends for our @final types): the
/// CDR_LE encapsulation, then the members in IDL order. Trailing bytes (the encapsulation's
/// padding) are allowed.
class CdrReader {
 public:
  explicit CdrReader(std::span<const std::uint8_t> bytes) : bytes_(bytes) {}

  /// False (with error()) if the bytes are not this type's encoding.
  template <class T>
  bool read(T& sample) {
    if (bytes_.size() < kCdrLeHeader.size() || bytes_[0] != 0x00 || bytes_[1] != 0x01) {
      error_ = bytes_.size() < 2 ? "shorter than the encapsulation header"
                                 : "encapsulation " + std::to_string(bytes_[0]) + " " + std::to_string(bytes_[1]) +
                                       ": expected CDR_LE (0 1)";
      return false;
    }
    at_ = kCdrLeHeader.size();
    get(sample);
    return error_.empty();
  }
  const std::string& error() const { return error_; }

 private:
  template <class T>
  void get(T& value) {
    if (!error_.empty()) return;
    if constexpr (std::is_same_v<T, bool>) {
      if (!need(1)) return;
      value = bytes_[at_++] != 0;
    } else if constexpr (std::is_arithmetic_v<T>) {
      at_ += (sizeof(T) - (at_ - kCdrLeHeader.size()) % sizeof(T)) % sizeof(T);
      if (!need(sizeof(T))) return;
      std::memcpy(&value, bytes_.data() + at_, sizeof(T));
      at_ += sizeof(T);
    } else if constexpr (std::is_same_v<T, std::string>) {
      std::uint32_t n = 0;
      get(n);
      if (!error_.empty()) return;
      if (n == 0 || !need(n)) {
        if (n == 0) error_ = "a string of length 0 (CDR strings end with a NUL)";
        return;
      }
      value.assign(reinterpret_cast<const char*>(bytes_.data() + at_), n - 1);
      at_ += n;
    } else if constexpr (requires { std::tuple_size<T>::value; typename T::value_type; }) {
      for (auto& element : value) get(element);
    } else {
      value.visit([this](const char*, auto& member) { get(member); });
    }
  }
  bool need(std::size_t n) {
    if (at_ <= bytes_.size() && bytes_.size() - at_ >= n) return true;
    error_ = "ends after " + std::to_string(bytes_.size()) + " bytes, inside a member at byte " + std::to_string(at_);
    return false;
  }
  std::span<const std::uint8_t> bytes_;
  std::size_t at_ = 0;
  std::string error_;
};

/// The sample the bytes encode, or nullopt (`error`, if given, says why).
template <class T>
std::optional<T> decode_cdr(std::span<const std::uint8_t> bytes, std::string* error = nullptr) {
  CdrReader r(bytes);
  T sample{};
  if (r.read(sample)) return sample;
  if (error) *error = r.error();
  return std::nullopt;
}

}  // namespace tandem::record
