// One line per field between a message (tandem::msg, generated from the IDL) and the state a
// stage keeps (the control library's structs), used in both directions: what a stage publishes
// and what a restarted stage restores from are the same list, not two hand-written copies.
//
// A FieldMap knows how many of the message's fields it covers; covers_all() checks at compile
// time that the maps of a message (and the fields a stage writes itself, like the header) add
// up to the IDL's field count (Msg::kFieldCount), so a field added to the IDL does not build
// until its line is here. chain_state_messages_test checks that a stage restored from its
// message continues bit for bit.
#pragma once

#include <algorithm>
#include <array>
#include <cstddef>
#include <cstdint>
#include <tuple>
#include <type_traits>
#include <utility>

#include "tandem/control/params.hpp"
#include "tandem/msg/enums.hpp"

namespace tandem::chain::fields {

// ---- one value, either way ---------------------------------------------------------------

inline void assign(std::array<double, 3>& to, const control::Vec3& from) { to = {from.x(), from.y(), from.z()}; }
inline void assign(control::Vec3& to, const std::array<double, 3>& from) { to = control::Vec3(from[0], from[1], from[2]); }
template <msg::IdlEnum E>
void assign(std::uint8_t& to, const E& from) {
  to = msg::to_value(from);
}
/// A wire ordinal beyond the enum's last enumerator reads as the last one.
template <msg::IdlEnum E>
void assign(E& to, const std::uint8_t& from) {
  to = static_cast<E>(std::min<std::size_t>(from, msg::EnumInfo<E>::kNames.size() - 1));
}
/// Numbers of the same kind (integer to integer, floating to floating: int64 and long long).
template <class To, class From>
  requires(std::is_arithmetic_v<To> && std::is_arithmetic_v<From> && std::is_integral_v<To> == std::is_integral_v<From>)
void assign(To& to, const From& from) {
  to = static_cast<To>(from);
}

// ---- a map -------------------------------------------------------------------------------

/// A message member and where its value lives in the state: `get(state) -> auto&`, a generic
/// lambda so that one line serves a const and a non-const state.
template <class Msg, class Member, class Get>
struct Bind {
  Member Msg::*member;
  Get get;
};
template <class Msg, class Member, class Get>
Bind<Msg, Member, Get> bind(Member Msg::*member, Get get) {
  return {member, get};
}

template <class Msg, class... Binds>
class FieldMap {
 public:
  static constexpr std::size_t kSize = sizeof...(Binds);
  explicit FieldMap(Binds... binds) : binds_(std::move(binds)...) {}

  template <class State>
  void to_message(const State& state, Msg& m) const {
    std::apply([&](const auto&... b) { (assign(m.*(b.member), b.get(state)), ...); }, binds_);
  }
  template <class State>
  void from_message(const Msg& m, State& state) const {
    std::apply([&](const auto&... b) { (assign(b.get(state), m.*(b.member)), ...); }, binds_);
  }

 private:
  std::tuple<Binds...> binds_;
};
template <class Msg, class... Binds>
FieldMap<Msg, Binds...> map(Binds... binds) {
  return FieldMap<Msg, Binds...>(std::move(binds)...);
}

/// The maps of a message and `written_by_stage` further fields (its header, say) cover every
/// field of the IDL's struct.
template <class Msg, class... Maps>
constexpr bool covers_all(std::size_t written_by_stage) {
  return (Maps::kSize + ... + written_by_stage) == Msg::kFieldCount;
}

}  // namespace tandem::chain::fields
