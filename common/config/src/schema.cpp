#include "schema.hpp"

#include <algorithm>
#include <array>
#include <charconv>
#include <cmath>
#include <fstream>
#include <sstream>
#include <system_error>

namespace tandem::config::detail {

// ---- provenance --------------------------------------------------------------------------

void Provenance::record(const std::string& key, const std::string& source) {
  entries_[key] = {++counter_, source};
}

std::string Provenance::latest(const std::vector<std::string>& keys) const {
  long best = -1;
  std::string source = "defaults";
  for (const std::string& key : keys) {
    const auto it = entries_.find(key);
    if (it != entries_.end() && it->second.first > best) {
      best = it->second.first;
      source = it->second.second;
    }
  }
  return source;
}

// ---- text --------------------------------------------------------------------------------

void fail(const std::string& source, const std::string& key, const std::string& message) {
  throw ConfigError(source, key, message);
}

namespace {

std::string where(const std::string& source, const std::string& path) {
  return source + (path.empty() ? std::string(": top level") : ": key '" + path + "'");
}

}  // namespace

void fail_value_text(const std::string& source, const std::string& path, const std::string& value,
                     const std::string& problem, const std::string& expected) {
  fail(source, path,
       where(source, path) + ": value " + value + " " + problem + ": expected " + expected);
}

void fail_value(const Context& ctx, const std::string& path, const YAML::Node& value,
                const std::string& problem, const std::string& expected) {
  fail_value_text(ctx.source, path, render(value), problem, expected);
}

bool parse_number(std::string_view text, double& out) {
  // YAML 1.2 core schema spellings of the non-finite values, which from_chars does not know.
  static const std::array<std::string_view, 6> inf{".inf", ".Inf", ".INF", "+.inf", "+.Inf",
                                                   "+.INF"};
  static const std::array<std::string_view, 3> ninf{"-.inf", "-.Inf", "-.INF"};
  static const std::array<std::string_view, 3> nan{".nan", ".NaN", ".NAN"};
  if (std::find(inf.begin(), inf.end(), text) != inf.end()) {
    out = std::numeric_limits<double>::infinity();
    return true;
  }
  if (std::find(ninf.begin(), ninf.end(), text) != ninf.end()) {
    out = -std::numeric_limits<double>::infinity();
    return true;
  }
  if (std::find(nan.begin(), nan.end(), text) != nan.end()) {
    out = std::numeric_limits<double>::quiet_NaN();
    return true;
  }
  // from_chars rejects a leading '+', which YAML allows.
  if (!text.empty() && text.front() == '+') {
    text.remove_prefix(1);
    if (!text.empty() && (text.front() == '+' || text.front() == '-')) return false;
  }
  if (text.empty()) return false;
  const char* end = text.data() + text.size();
  const auto result = std::from_chars(text.data(), end, out, std::chars_format::general);
  return result.ec == std::errc() && result.ptr == end;
}

std::string format_number(double value) {
  std::array<char, 64> buffer{};
  const auto result = std::to_chars(buffer.data(), buffer.data() + buffer.size(), value);
  return std::string(buffer.data(), result.ptr);
}

std::string render(const YAML::Node& node) {
  if (!node.IsDefined() || node.IsNull()) return "null";
  if (node.IsScalar()) {
    double ignored = 0.0;
    // A quoted scalar is a string even when it spells a number: show the quotes.
    if (node.Tag() != "!" && parse_number(node.Scalar(), ignored)) return node.Scalar();
    return "'" + node.Scalar() + "'";
  }
  YAML::Emitter out;
  out << YAML::Flow << node;
  std::string text = out.c_str();
  constexpr std::size_t kMax = 160;  // keep one-line messages readable
  if (text.size() > kMax) text = text.substr(0, kMax) + " ...";
  return text;
}

std::string join_path(const std::string& path, const std::string& key) {
  return path.empty() ? key : path + "." + key;
}

std::string index_path(const std::string& path, std::size_t index) {
  return path + "[" + std::to_string(index) + "]";
}

std::string join_words(const std::vector<std::string>& words, const std::string& last_sep) {
  std::string out;
  for (std::size_t i = 0; i < words.size(); ++i) {
    if (i > 0) out += (i + 1 == words.size()) ? last_sep : std::string(", ");
    out += words[i];
  }
  return out;
}

YAML::Node parse_yaml(std::string_view text, const std::string& source) {
  try {
    return YAML::Load(std::string(text));
  } catch (const YAML::ParserException& e) {
    fail(source, "",
         source + ": invalid YAML at line " + std::to_string(e.mark.line + 1) + ", column " +
             std::to_string(e.mark.column + 1) + ": " + e.msg);
  }
}

YAML::Node load_yaml_file(const std::filesystem::path& file) {
  const std::string source = file.string();
  std::ifstream in(file, std::ios::binary);
  if (!in) fail(source, "", source + ": cannot open file: expected a readable YAML file");
  std::ostringstream text;
  text << in.rdbuf();
  return parse_yaml(text.str(), source);
}

std::string emit(const YAML::Node& node) {
  YAML::Emitter out;
  out.SetNullFormat(YAML::LowerNull);  // "null", as config/default.yaml spells it, not "~"
  out << node;
  return std::string(out.c_str()) + "\n";
}

void check_keys(const Context& ctx, const std::string& path, const YAML::Node& map,
                const std::vector<std::string>& allowed) {
  std::set<std::string> seen;
  for (const auto& entry : map) {
    const YAML::Node& key = entry.first;
    if (!key.IsScalar())
      fail(ctx.source, path,
           where(ctx.source, path) + ": key " + render(key) +
               " is not a name: expected one of " + join_words(allowed, ", "));
    const std::string& name = key.Scalar();
    const std::string full = join_path(path, name);
    if (std::find(allowed.begin(), allowed.end(), name) == allowed.end())
      fail(ctx.source, full,
           ctx.source + ": unknown key '" + full + "': expected one of " +
               join_words(allowed, ", "));
    if (!seen.insert(name).second)
      fail(ctx.source, full,
           ctx.source + ": duplicate key '" + full + "': expected each key at most once");
  }
}

// ---- ranges and scalar codecs ------------------------------------------------------------

bool Range::contains(double v) const {
  const bool above = lo_open ? v > lo : v >= lo;
  const bool below = hi_open ? v < hi : v <= hi;
  return above && below;
}

std::string Range::describe() const {
  const bool has_lo = std::isfinite(lo);
  const bool has_hi = std::isfinite(hi);
  if (has_lo && has_hi)
    return std::string("in ") + (lo_open ? "(" : "[") + format_number(lo) + ", " +
           format_number(hi) + (hi_open ? ")" : "]");
  if (has_lo) return (lo_open ? "> " : ">= ") + format_number(lo);
  if (has_hi) return (hi_open ? "< " : "<= ") + format_number(hi);
  return "";
}

std::string describe_number(const Range& range, const std::string& unit) {
  const std::string bound = range.describe();
  return "a number" + (bound.empty() ? "" : " " + bound) + (unit.empty() ? "" : " (" + unit + ")");
}

namespace {

/// The finite number in `node`, or an error saying why it is not one.
double read_number(const Context& ctx, const std::string& path, const YAML::Node& node,
                   const std::string& expected) {
  double value = 0.0;
  // Quoted scalars (tag "!") are strings in YAML, whatever they spell.
  if (!node.IsScalar() || node.Tag() == "!" || !parse_number(node.Scalar(), value))
    fail_value(ctx, path, node, "is not a number", expected);
  if (!std::isfinite(value)) fail_value(ctx, path, node, "is not finite", expected);
  return value;
}

double deg_to_rad(double deg) { return deg * control::kPi / 180.0; }

/// Shortest degree text that loads back to exactly `rad`. Not every double is deg_to_rad of
/// some double, so for a radian value that did not come from a file the nearest is written.
std::string format_degrees(double rad) {
  const double centre = rad * 180.0 / control::kPi;
  std::vector<double> candidates{centre};
  double down = centre;
  double up = centre;
  for (int i = 0; i < 8; ++i) {
    down = std::nextafter(down, -std::numeric_limits<double>::infinity());
    up = std::nextafter(up, std::numeric_limits<double>::infinity());
    candidates.push_back(down);
    candidates.push_back(up);
  }
  // The shortest text of any candidate that maps back: a value read from "33.3" finds "33.3".
  std::string best;
  for (double candidate : candidates) {
    const std::string text = format_number(candidate);
    double back = 0.0;
    if (parse_number(text, back) && deg_to_rad(back) == rad &&
        (best.empty() || text.size() < best.size()))
      best = text;
  }
  if (!best.empty()) return best;
  return format_number(centre);
}

}  // namespace

Codec<double> number(Range range, std::string unit) {
  Codec<double> codec;
  codec.expected = describe_number(range, unit);
  codec.parse = [range, expected = codec.expected](const Context& ctx, const std::string& path,
                                                   const YAML::Node& node, const double&) {
    const double value = read_number(ctx, path, node, expected);
    if (!range.contains(value)) fail_value(ctx, path, node, "is out of range", expected);
    return value;
  };
  codec.emit = [](const double& value) { return YAML::Node(format_number(value)); };
  return codec;
}

Codec<double> degrees(Range degree_range) {
  Codec<double> codec;
  codec.expected = describe_number(degree_range, "degrees");
  codec.parse = [degree_range, expected = codec.expected](
                    const Context& ctx, const std::string& path, const YAML::Node& node,
                    const double&) {
    const double value = read_number(ctx, path, node, expected);
    if (!degree_range.contains(value)) fail_value(ctx, path, node, "is out of range", expected);
    return deg_to_rad(value);
  };
  codec.emit = [](const double& rad) { return YAML::Node(format_degrees(rad)); };
  return codec;
}

Codec<double> sign() {
  Codec<double> codec;
  codec.expected = "-1 or +1";
  codec.parse = [expected = codec.expected](const Context& ctx, const std::string& path,
                                            const YAML::Node& node, const double&) {
    const double value = read_number(ctx, path, node, expected);
    if (value != -1.0 && value != 1.0) fail_value(ctx, path, node, "is out of range", expected);
    return value;
  };
  codec.emit = [](const double& value) { return YAML::Node(format_number(value)); };
  return codec;
}

namespace {

/// Integer text in `node`; false if it is not an integer scalar.
template <class I>
bool read_integer_text(const YAML::Node& node, I& out) {
  if (!node.IsScalar() || node.Tag() == "!") return false;
  std::string_view text = node.Scalar();
  if (!text.empty() && text.front() == '+') text.remove_prefix(1);
  if (text.empty() || text.front() == '+') return false;
  const char* end = text.data() + text.size();
  const auto result = std::from_chars(text.data(), end, out);
  return result.ec == std::errc() && result.ptr == end;
}

}  // namespace

Codec<int> integer(int lo, int hi) {
  Codec<int> codec;
  codec.expected = "an integer in " + std::to_string(lo) + ".." + std::to_string(hi);
  codec.parse = [lo, hi, expected = codec.expected](const Context& ctx, const std::string& path,
                                                    const YAML::Node& node, const int&) {
    long long value = 0;
    if (!read_integer_text(node, value)) {
      double number = 0.0;
      const bool is_number = node.IsScalar() && parse_number(node.Scalar(), number);
      fail_value(ctx, path, node, is_number ? "is not an integer" : "is not a number", expected);
    }
    if (value < lo || value > hi) fail_value(ctx, path, node, "is out of range", expected);
    return static_cast<int>(value);
  };
  codec.emit = [](const int& value) { return YAML::Node(std::to_string(value)); };
  return codec;
}

Codec<std::uint64_t> unsigned_integer() {
  Codec<std::uint64_t> codec;
  codec.expected = "an integer in 0.." + std::to_string(std::numeric_limits<std::uint64_t>::max());
  codec.parse = [expected = codec.expected](const Context& ctx, const std::string& path,
                                            const YAML::Node& node, const std::uint64_t&) {
    unsigned long long value = 0;
    if (!read_integer_text(node, value)) {
      long long negative = 0;
      if (read_integer_text(node, negative)) fail_value(ctx, path, node, "is out of range", expected);
      fail_value(ctx, path, node, "is not an integer", expected);
    }
    return static_cast<std::uint64_t>(value);
  };
  codec.emit = [](const std::uint64_t& value) { return YAML::Node(std::to_string(value)); };
  return codec;
}

Codec<bool> boolean() {
  Codec<bool> codec;
  codec.expected = "true or false";
  codec.parse = [expected = codec.expected](const Context& ctx, const std::string& path,
                                            const YAML::Node& node, const bool&) {
    // Only the YAML 1.2 spellings: yes/no/on/off are strings there.
    if (node.IsScalar() && node.Tag() != "!") {
      const std::string& s = node.Scalar();
      if (s == "true" || s == "True" || s == "TRUE") return true;
      if (s == "false" || s == "False" || s == "FALSE") return false;
    }
    fail_value(ctx, path, node, "is not a boolean", expected);
  };
  codec.emit = [](const bool& value) { return YAML::Node(value ? "true" : "false"); };
  return codec;
}

Codec<std::string> text() {
  Codec<std::string> codec;
  codec.expected = "a non-empty string";
  codec.parse = [expected = codec.expected](const Context& ctx, const std::string& path,
                                            const YAML::Node& node, const std::string&) {
    if (!node.IsScalar()) fail_value(ctx, path, node, "is not a string", expected);
    if (node.Scalar().empty()) fail_value(ctx, path, node, "is empty", expected);
    return node.Scalar();
  };
  codec.emit = [](const std::string& value) { return YAML::Node(value); };
  return codec;
}

Codec<control::Vec3> vec3(Range range, std::string unit) {
  const Codec<double> element = number(range, unit);
  const std::string bound = range.describe();
  Codec<control::Vec3> codec;
  codec.expected = "a list of 3 numbers" + (bound.empty() ? "" : " " + bound) +
                   (unit.empty() ? "" : " (" + unit + ")");
  codec.parse = [element, expected = codec.expected](const Context& ctx, const std::string& path,
                                                     const YAML::Node& node,
                                                     const control::Vec3&) {
    if (!node.IsSequence()) fail_value(ctx, path, node, "is not a list", expected);
    if (node.size() != 3)
      fail_value(ctx, path, node, "has " + std::to_string(node.size()) + " elements", expected);
    control::Vec3 v;
    for (std::size_t i = 0; i < 3; ++i)
      v[static_cast<Eigen::Index>(i)] = element.parse(ctx, index_path(path, i), node[i], 0.0);
    return v;
  };
  codec.emit = [element](const control::Vec3& v) {
    YAML::Node seq(YAML::NodeType::Sequence);
    for (Eigen::Index i = 0; i < 3; ++i) seq.push_back(element.emit(v[i]));
    seq.SetStyle(YAML::EmitterStyle::Flow);
    return seq;
  };
  return codec;
}

}  // namespace tandem::config::detail
