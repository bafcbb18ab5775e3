// Table-driven YAML schema (private to tandem_config).
//
// A Codec<T> reads one YAML value into a T with all of its checks (type, finiteness, range,
// list size) and writes it back; a Field<S> binds one key of a mapping to a member of S; a
// Table<S> is the list of keys of one mapping. Adding a parameter is one Field line in a table:
// reading, validation, error messages and dumping all follow from it.
#pragma once

#include <yaml-cpp/yaml.h>

#include <cstddef>
#include <cstdint>
#include <functional>
#include <limits>
#include <map>
#include <optional>
#include <set>
#include <string>
#include <string_view>
#include <utility>
#include <vector>

#include "tandem/config/config.hpp"

namespace tandem::config::detail {

/// Which source gave each dotted key its current value, so that a cross-field error, found only
/// after all overlays, can still name the file or "--set" responsible.
class Provenance {
 public:
  void record(const std::string& key, const std::string& source);
  /// The source of whichever of `keys` was set last; "defaults" if none was set.
  std::string latest(const std::vector<std::string>& keys) const;

 private:
  std::map<std::string, std::pair<long, std::string>> entries_;
  long counter_ = 0;
};

struct Context {
  std::string source;                  // file path or "--set"
  Provenance* provenance = nullptr;
  /// While reading a parameter file, the controller model follows the plant (same_as_plant);
  /// --set items must not propagate, so that they create model mismatch.
  bool model_follows_plant = false;

  void record(const std::string& key) const {
    if (provenance != nullptr) provenance->record(key, source);
  }
};

// ---- errors and text ---------------------------------------------------------------------

/// Throws ConfigError with the complete `message` (which starts with the source).
[[noreturn]] void fail(const std::string& source, const std::string& key,
                       const std::string& message);
/// Throws "<source>: key '<path>': value <value> <problem>: expected <expected>".
[[noreturn]] void fail_value(const Context& ctx, const std::string& path, const YAML::Node& value,
                             const std::string& problem, const std::string& expected);
/// Same, for a value already rendered as text (cross-field checks on loaded structs).
[[noreturn]] void fail_value_text(const std::string& source, const std::string& path,
                                  const std::string& value, const std::string& problem,
                                  const std::string& expected);

/// The value as it should appear in a message: numbers raw, other scalars quoted, collections
/// in flow style.
std::string render(const YAML::Node& node);
/// Shortest decimal text that parses back to exactly `value`.
std::string format_number(double value);
/// Parses a YAML number (decimal, or .inf/.nan forms); false if the text is not a number.
bool parse_number(std::string_view text, double& out);

std::string join_path(const std::string& path, const std::string& key);
std::string index_path(const std::string& path, std::size_t index);
std::string join_words(const std::vector<std::string>& words, const std::string& last_sep);

/// Parses YAML text, turning parser errors into ConfigError naming the source and position.
YAML::Node parse_yaml(std::string_view text, const std::string& source);
/// Reads and parses a file; errors name the path.
YAML::Node load_yaml_file(const std::filesystem::path& file);

// ---- codecs ------------------------------------------------------------------------------

template <class T>
struct Codec {
  std::string expected;   // the accepted form, for messages ("a number > 0 (metres)")
  /// `current` is the value being overlaid (used by sections; scalars replace it).
  std::function<T(const Context&, const std::string& path, const YAML::Node&, const T& current)>
      parse;
  std::function<YAML::Node(const T&)> emit;
};

/// An interval of accepted numbers; unbounded ends are infinite.
struct Range {
  double lo = -std::numeric_limits<double>::infinity();
  double hi = std::numeric_limits<double>::infinity();
  bool lo_open = false;
  bool hi_open = false;

  bool contains(double v) const;
  /// "> 0", ">= 1", "in [10, 20000]", "in (0, 90)"; empty when unbounded.
  std::string describe() const;
};
inline Range any() { return {}; }
inline Range gt(double lo) { return {lo, std::numeric_limits<double>::infinity(), true, false}; }
inline Range ge(double lo) { return {lo, std::numeric_limits<double>::infinity(), false, false}; }
inline Range closed(double lo, double hi) { return {lo, hi, false, false}; }
inline Range open(double lo, double hi) { return {lo, hi, true, true}; }
inline Range left_open(double lo, double hi) { return {lo, hi, true, false}; }

/// "a number > 0 (metres)".
std::string describe_number(const Range& range, const std::string& unit);

Codec<double> number(Range range, std::string unit = "");
/// A value written in degrees and held in radians (deg * pi / 180).
Codec<double> degrees(Range degree_range);
/// A number that must be exactly -1 or +1.
Codec<double> sign();
Codec<int> integer(int lo, int hi);
Codec<std::uint64_t> unsigned_integer();
Codec<bool> boolean();
/// A non-empty string scalar.
Codec<std::string> text();
Codec<control::Vec3> vec3(Range range, std::string unit = "");

template <class E>
Codec<E> enumeration(std::vector<std::pair<std::string, E>> choices) {
  std::vector<std::string> names;
  for (const auto& c : choices) names.push_back(c.first);
  Codec<E> codec;
  codec.expected = join_words(names, " or ");
  codec.parse = [choices, expected = codec.expected](const Context& ctx, const std::string& path,
                                                     const YAML::Node& node, const E&) {
    if (node.IsScalar()) {
      for (const auto& c : choices)
        if (node.Scalar() == c.first) return c.second;
    }
    fail_value(ctx, path, node, "is not a valid choice", expected);
  };
  codec.emit = [choices](const E& value) {
    for (const auto& c : choices)
      if (c.second == value) return YAML::Node(c.first);
    return YAML::Node(std::string("invalid"));
  };
  return codec;
}

/// A list whose elements are read by `element`; `description` is the whole accepted form, e.g.
/// "a list of at least 2 points [x, y, z] (metres)". A list replaces the current value whole.
template <class T>
Codec<std::vector<T>> list(Codec<T> element, std::size_t min_size, std::size_t max_size,
                           std::string description, bool flow = true) {
  Codec<std::vector<T>> codec;
  codec.expected = std::move(description);
  codec.parse = [element, min_size, max_size, expected = codec.expected](
                    const Context& ctx, const std::string& path, const YAML::Node& node,
                    const std::vector<T>&) {
    if (!node.IsSequence()) fail_value(ctx, path, node, "is not a list", expected);
    if (node.size() < min_size || node.size() > max_size)
      fail_value(ctx, path, node, "has " + std::to_string(node.size()) + " elements", expected);
    std::vector<T> out;
    out.reserve(node.size());
    for (std::size_t i = 0; i < node.size(); ++i)
      out.push_back(element.parse(ctx, index_path(path, i), node[i], T{}));
    return out;
  };
  codec.emit = [element, flow](const std::vector<T>& values) {
    YAML::Node seq(YAML::NodeType::Sequence);
    for (const T& v : values) seq.push_back(element.emit(v));
    // An empty block list would print as a dangling "[]" on its own line.
    if (flow || values.empty()) seq.SetStyle(YAML::EmitterStyle::Flow);
    return seq;
  };
  return codec;
}

/// Either `keyword` (or null, when keyword is empty) meaning "not set", or a list read by
/// `inner` (which must be a list codec, so the two forms cannot be confused).
template <class T>
Codec<std::optional<T>> optional_or(std::string keyword, Codec<T> inner) {
  Codec<std::optional<T>> codec;
  codec.expected = (keyword.empty() ? std::string("null") : keyword) + " or " + inner.expected;
  codec.parse = [keyword, inner, expected = codec.expected](
                    const Context& ctx, const std::string& path, const YAML::Node& node,
                    const std::optional<T>&) -> std::optional<T> {
    if (keyword.empty() && node.IsNull()) return std::nullopt;
    if (!keyword.empty() && node.IsScalar() && node.Scalar() == keyword) return std::nullopt;
    if (!node.IsSequence()) fail_value(ctx, path, node, "is not valid", expected);
    return inner.parse(ctx, path, node, T{});
  };
  codec.emit = [keyword, inner](const std::optional<T>& value) {
    if (value) return inner.emit(*value);
    return keyword.empty() ? YAML::Node(YAML::NodeType::Null) : YAML::Node(keyword);
  };
  return codec;
}

/// Either `keyword` meaning "not set" or a scalar read by `inner` (a number: a keyword that is a
/// word cannot be confused with it).
template <class T>
Codec<std::optional<T>> keyword_or(std::string keyword, Codec<T> inner) {
  Codec<std::optional<T>> codec;
  codec.expected = keyword + " or " + inner.expected;
  codec.parse = [keyword, inner, expected = codec.expected](
                    const Context& ctx, const std::string& path, const YAML::Node& node,
                    const std::optional<T>&) -> std::optional<T> {
    if (node.IsScalar() && node.Scalar() == keyword) return std::nullopt;
    if (!node.IsScalar()) fail_value(ctx, path, node, "is not valid", expected);
    return inner.parse(ctx, path, node, T{});
  };
  codec.emit = [keyword, inner](const std::optional<T>& value) {
    if (value) return inner.emit(*value);
    return YAML::Node(keyword);
  };
  return codec;
}

// ---- fields and tables -------------------------------------------------------------------

template <class S>
struct Field {
  std::string key;
  bool required = false;
  std::string expected;
  std::function<void(const Context&, const std::string& path, const YAML::Node&, S&)> read;
  std::function<YAML::Node(const S&)> write;
};

template <class S>
using Table = std::vector<Field<S>>;

/// Binds `key` to `member` through `codec`.
template <class S, class T>
Field<S> field(std::string key, T S::*member, Codec<T> codec, bool required = false) {
  Field<S> f;
  f.key = std::move(key);
  f.required = required;
  f.expected = codec.expected;
  f.read = [member, codec](const Context& ctx, const std::string& path, const YAML::Node& node,
                           S& obj) {
    obj.*member = codec.parse(ctx, path, node, obj.*member);
    ctx.record(path);
  };
  f.write = [member, codec](const S& obj) { return codec.emit(obj.*member); };
  return f;
}

/// The fields of `inner` as fields of Outer, reaching Inner through `get` (a generic lambda
/// `[](auto& outer) -> auto& { ... }`, for const and non-const): keys that sit in one mapping
/// of the YAML but in different structs (control.standby beside control.failsafe).
template <class Outer, class Inner, class Get>
Table<Outer> lift_by(const Table<Inner>& inner, Get get) {
  Table<Outer> out;
  for (const Field<Inner>& f : inner) {
    Field<Outer> g;
    g.key = f.key;
    g.required = f.required;
    g.expected = f.expected;
    g.read = [f, get](const Context& ctx, const std::string& path, const YAML::Node& node,
                      Outer& obj) { f.read(ctx, path, node, get(obj)); };
    g.write = [f, get](const Outer& obj) { return f.write(get(obj)); };
    out.push_back(std::move(g));
  }
  return out;
}

/// The fields of `inner` as fields of Outer, reaching Inner through `member`: keys of a nested
/// struct that the YAML lays out flat (the vehicle keys directly under `plant`).
template <class Outer, class Inner>
Table<Outer> lift(const Table<Inner>& inner, Inner Outer::*member) {
  return lift_by<Outer>(inner, [member](auto& outer) -> auto& { return outer.*member; });
}

template <class S>
std::vector<std::string> keys_of(const Table<S>& table) {
  std::vector<std::string> keys;
  for (const Field<S>& f : table) keys.push_back(f.key);
  return keys;
}

/// Rejects non-string, duplicate and unknown keys of a mapping.
void check_keys(const Context& ctx, const std::string& path, const YAML::Node& map,
                const std::vector<std::string>& allowed);

/// Reads the keys present in `node` into `obj`, leaving the others as they are; a missing
/// required key is an error. Null counts as an empty mapping (a section with every key
/// commented out).
template <class S>
void overlay(const Context& ctx, const std::string& path, const YAML::Node& node,
             const Table<S>& table, S& obj) {
  const std::vector<std::string> keys = keys_of(table);
  if (!node.IsNull()) {
    if (!node.IsMap())
      fail_value(ctx, path, node, "is not a mapping",
                 "a mapping with keys " + join_words(keys, ", "));
    // Unknown keys first: a misspelt required key should read "unknown", not "missing".
    check_keys(ctx, path, node, keys);
  }
  for (const Field<S>& f : table) {
    const std::string child_path = join_path(path, f.key);
    const YAML::Node child = node.IsNull() ? YAML::Node() : node[f.key];
    if (child.IsDefined() && !node.IsNull()) {
      f.read(ctx, child_path, child, obj);
    } else if (f.required) {
      fail(ctx.source, child_path,
           ctx.source + ": missing key '" + child_path + "': expected " + f.expected);
    }
  }
}

template <class S>
YAML::Node dump(const Table<S>& table, const S& obj) {
  YAML::Node map(YAML::NodeType::Map);
  for (const Field<S>& f : table) map[f.key] = f.write(obj);
  return map;
}


/// `key` as a mapping whose keys `table` reads into the same object (which must outlive the
/// field: tables are statics).
template <class S>
Field<S> nested(std::string key, const Table<S>& table) {
  Field<S> f;
  f.key = std::move(key);
  f.expected = "a mapping with keys " + join_words(keys_of(table), ", ");
  f.read = [&table](const Context& ctx, const std::string& path, const YAML::Node& node, S& obj) {
    overlay(ctx, path, node, table, obj);
  };
  f.write = [&table](const S& obj) { return dump(table, obj); };
  return f;
}

/// A nested mapping described by `table` (which must outlive the codec: tables are statics).
template <class S>
Codec<S> section(const Table<S>& table, bool flow = false) {
  Codec<S> codec;
  codec.expected = "a mapping with keys " + join_words(keys_of(table), ", ");
  codec.parse = [&table](const Context& ctx, const std::string& path, const YAML::Node& node,
                         const S& current) {
    S obj = current;
    overlay(ctx, path, node, table, obj);
    return obj;
  };
  codec.emit = [&table, flow](const S& obj) {
    YAML::Node node = dump(table, obj);
    if (flow) node.SetStyle(YAML::EmitterStyle::Flow);
    return node;
  };
  return codec;
}

/// Block-style YAML text of a dumped tree.
std::string emit(const YAML::Node& node);

}  // namespace tandem::config::detail
