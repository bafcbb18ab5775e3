// Fault plan parsing, the process-wide installed plan, and the counters of injected faults.
#include "tandem/bus/faults.hpp"

#include <cctype>
#include <charconv>
#include <cmath>
#include <cstdio>
#include <cstdlib>

namespace tandem::bus {

std::string_view to_string(FaultKind kind) {
  switch (kind) {
    case FaultKind::delay: return "delay";
    case FaultKind::drop: return "drop";
    case FaultKind::corrupt: return "corrupt";
    case FaultKind::kill: return "kill";
    case FaultKind::stop: return "stop";
    case FaultKind::restart: return "restart";
    case FaultKind::netem: return "netem";
    case FaultKind::partition: return "partition";
  }
  return "?";
}

namespace {

constexpr const char* kGrammar =
    "delay:TOPIC@T=MS, drop:TOPIC@T+D=P, corrupt:TOPIC@T+D, kill:SERVICE@T, stop:SERVICE@T+D, restart:SERVICE@T, "
    "netem:HOST@T=MS[,jitter=MS][,loss=PCT] or partition:HOST@T+D "
    "(T, D in seconds of simulated time, MS in milliseconds, P a fraction in [0, 1], PCT a percentage)";

std::string_view trim(std::string_view s) {
  while (!s.empty() && std::isspace(static_cast<unsigned char>(s.front()))) s.remove_prefix(1);
  while (!s.empty() && std::isspace(static_cast<unsigned char>(s.back()))) s.remove_suffix(1);
  return s;
}

std::string format_number(double v) {
  char buf[32];
  std::snprintf(buf, sizeof buf, "%g", v);
  return buf;
}

// Plain decimal, shortest round trip, never an exponent (an exponent's '+' would read as T+D).
std::string plain_number(double v) {
  char buf[512];
  const auto [ptr, ec] = std::to_chars(buf, buf + sizeof buf, v, std::chars_format::fixed);
  if (ec != std::errc()) return format_number(v);
  return std::string(buf, ptr);
}

[[noreturn]] void fail(std::string_view spec, const std::string& what, std::string_view expected) {
  throw FaultSpecError("fault spec '" + std::string(spec) + "': " + what + ": expected " + std::string(expected));
}

std::string_view expected_form(FaultKind kind) {
  switch (kind) {
    case FaultKind::delay: return "delay:TOPIC@T=MS, e.g. delay:rotor_cmd@2=20 (from T s on, hold every sample MS ms)";
    case FaultKind::drop: return "drop:TOPIC@T+D=P, e.g. drop:state@2+1=0.5 (drop a fraction P in [0, 1] during [T, T+D) s)";
    case FaultKind::corrupt: return "corrupt:TOPIC@T+D, e.g. corrupt:rotor_cmd@2+0.5 (during [T, T+D) s)";
    case FaultKind::stop: return "stop:SERVICE@T+D, e.g. stop:agent-1@3+0.5 (handled by the runner)";
    case FaultKind::netem:
      return "netem:HOST@T=MS[,jitter=MS][,loss=PCT], e.g. netem:uav-1@5=20,jitter=5,loss=10 (the host's link, "
             "by the runner with --hosts)";
    case FaultKind::partition: return "partition:HOST@T+D, e.g. partition:uav-1@5+0.5 (by the runner with --hosts)";
    default: return "kill:SERVICE@T or restart:SERVICE@T, e.g. kill:agent-1@3 (handled by the runner)";
  }
}

// `unit` may follow the number ("12.5s", "20ms"), as the runner's --fault allows.
double parse_number(std::string_view spec, std::string_view text, std::string_view what, FaultKind kind,
                    std::string_view unit = {}) {
  double value = 0.0;
  const auto* begin = text.data();
  const auto* end = text.data() + text.size();
  if (!unit.empty() && text.size() > unit.size() && text.ends_with(unit)) end -= unit.size();
  // from_chars does not take a leading '+'; "T=+20" reads naturally, so allow it.
  if (begin != end && *begin == '+') ++begin;
  const auto [ptr, ec] = std::from_chars(begin, end, value);
  if (text.empty() || ec != std::errc() || ptr != end || !std::isfinite(value)) {
    fail(spec, std::string(what) + " '" + std::string(text) + "' is not a finite number", expected_form(kind));
  }
  return value;
}

// The '+' between T and D, not one of an exponent ("1e+3+2").
std::size_t find_plus(std::string_view s) {
  for (std::size_t i = 1; i < s.size(); ++i) {
    if (s[i] == '+' && s[i - 1] != 'e' && s[i - 1] != 'E') return i;
  }
  return std::string_view::npos;
}

bool valid_name(std::string_view name, bool topic) {
  if (name.empty() || name.front() == '/' || name.back() == '/') return false;
  for (char c : name) {
    const bool ok = std::isalnum(static_cast<unsigned char>(c)) || c == '_' || (topic ? c == '/' : (c == '-' || c == '.'));
    if (!ok) return false;
  }
  return true;
}

// netem's value: MS[,jitter=MS][,loss=PCT].
void parse_netem_value(std::string_view spec, std::string_view value, FaultSpec& out, std::string_view form) {
  std::vector<std::string_view> parts;
  while (true) {
    const auto comma = value.find(',');
    parts.push_back(trim(value.substr(0, comma)));
    if (comma == std::string_view::npos) break;
    value.remove_prefix(comma + 1);
  }
  out.delay_ms = parse_number(spec, parts[0], "delay MS", FaultKind::netem, "ms");
  if (out.delay_ms < 0) fail(spec, "delay MS = " + std::string(parts[0]) + " is negative", form);
  for (std::size_t i = 1; i < parts.size(); ++i) {
    const auto eq = parts[i].find('=');
    const std::string_view key = parts[i].substr(0, eq);
    const std::string_view number = eq == std::string_view::npos ? std::string_view{} : parts[i].substr(eq + 1);
    if (eq == std::string_view::npos || (key != "jitter" && key != "loss")) {
      fail(spec, "'" + std::string(parts[i]) + "' is not jitter=MS or loss=PCT", form);
    }
    auto& slot = key == "jitter" ? out.jitter_ms : out.loss_percent;
    if (slot) fail(spec, std::string(key) + " given twice", form);
    if (key == "jitter") {
      slot = parse_number(spec, number, "jitter MS", FaultKind::netem, "ms");
      if (*slot < 0) fail(spec, "jitter MS = " + std::string(number) + " is negative", form);
    } else {
      slot = parse_number(spec, number, "loss PCT", FaultKind::netem, "%");
      if (*slot < 0 || *slot > 100) fail(spec, "loss PCT = " + std::string(number) + " is outside [0, 100]", form);
    }
  }
  if (out.delay_ms == 0 && !out.jitter_ms && !out.loss_percent) {
    fail(spec, "a netem of 0 ms without jitter or loss does nothing", form);
  }
}

}  // namespace

std::string_view fault_grammar() { return kGrammar; }

std::string FaultSpec::canonical() const {
  std::string out = std::string(to_string(kind)) + ":" + target + "@" + (immediate ? "now" : plain_number(start_s));
  const bool has_duration = kind == FaultKind::drop || kind == FaultKind::corrupt || kind == FaultKind::stop ||
                            kind == FaultKind::partition;
  if (has_duration) out += "+" + plain_number(duration_s);
  if (kind == FaultKind::delay || kind == FaultKind::netem) out += "=" + plain_number(delay_ms);
  if (kind == FaultKind::drop) out += "=" + plain_number(fraction);
  if (jitter_ms) out += ",jitter=" + plain_number(*jitter_ms);
  if (loss_percent) out += ",loss=" + plain_number(*loss_percent);
  return out;
}

FaultSpec parse_fault_spec(std::string_view raw, const FaultParseOptions& options) {
  const std::string_view spec = trim(raw);
  if (spec.empty()) throw FaultSpecError(std::string("empty fault spec: expected ") + kGrammar);
  FaultSpec out;
  out.text = std::string(spec);

  const auto colon = spec.find(':');
  if (colon == std::string_view::npos) fail(spec, "no ':' after the kind", kGrammar);
  const std::string_view kind = spec.substr(0, colon);
  if (kind == "delay") out.kind = FaultKind::delay;
  else if (kind == "drop") out.kind = FaultKind::drop;
  else if (kind == "corrupt") out.kind = FaultKind::corrupt;
  else if (kind == "kill") out.kind = FaultKind::kill;
  else if (kind == "stop") out.kind = FaultKind::stop;
  else if (kind == "restart") out.kind = FaultKind::restart;
  else if (kind == "netem") out.kind = FaultKind::netem;
  else if (kind == "partition") out.kind = FaultKind::partition;
  else fail(spec, "unknown kind '" + std::string(kind) + "'", "delay, drop, corrupt, kill, stop, restart, netem or partition");
  const std::string_view form = expected_form(out.kind);
  const bool topic = out.acts_on_bus();
  const std::string what = topic ? "topic" : out.acts_on_link() ? "host" : "service";

  std::string_view rest = spec.substr(colon + 1);
  std::string_view target, timing;
  const auto at = rest.find('@');
  if (at != std::string_view::npos) {
    target = rest.substr(0, at);
    timing = rest.substr(at + 1);
  } else if (options.allow_now) {
    // "kill:agent-1", "stop:agent-1+2": a name holds neither '+' nor '='.
    const auto end = std::min(rest.find('+'), rest.find('='));
    target = rest.substr(0, end);
    timing = end == std::string_view::npos ? std::string_view{} : rest.substr(end);
  } else {
    fail(spec, "no '@' after the " + what + " (T, the sim time in seconds, e.g. @12.5)", form);
  }
  if (!valid_name(target, topic)) {
    fail(spec, what + " '" + std::string(target) + "' is not a valid name",
         topic ? "a topic like rotor_cmd or tandem/rotor_cmd (letters, digits, '_', '/')"
               : "a " + what + " name like " + (out.acts_on_link() ? "uav-1" : "agent-1") +
                     " (letters, digits, '_', '-', '.')");
  }
  if (topic) {
    out.target = target.find('/') == std::string_view::npos ? "tandem/" + std::string(target) : std::string(target);
  } else {
    out.target = std::string(target);
  }

  std::string_view value;
  const auto eq = timing.find('=');
  const bool has_value = eq != std::string_view::npos;
  if (has_value) {
    value = timing.substr(eq + 1);
    timing = timing.substr(0, eq);
  }
  // Without '@T' the timing starts at '+' (or is empty); find_plus skips index 0.
  const auto plus = !timing.empty() && timing.front() == '+' ? std::size_t{0} : find_plus(timing);
  const bool has_duration = plus != std::string_view::npos;
  const std::string_view start = has_duration ? timing.substr(0, plus) : timing;

  const bool wants_duration = out.kind == FaultKind::drop || out.kind == FaultKind::corrupt ||
                              out.kind == FaultKind::stop || out.kind == FaultKind::partition;
  const bool wants_value = out.kind == FaultKind::delay || out.kind == FaultKind::drop || out.kind == FaultKind::netem;
  if ((out.kind == FaultKind::delay || out.kind == FaultKind::netem) && has_duration) {
    fail(spec, "a " + std::string(to_string(out.kind)) + " has no duration (it lasts from T on)", form);
  }
  if (!wants_duration && has_duration) fail(spec, std::string(to_string(out.kind)) + " takes no '+D' duration", form);
  if (wants_duration && !has_duration) fail(spec, "no '+D' duration after the start time", form);
  if (wants_value && !has_value) {
    fail(spec, std::string("no '=") + (out.kind == FaultKind::drop ? "P" : "MS") + "' value", form);
  }
  if (!wants_value && has_value) fail(spec, "unexpected '=" + std::string(value) + "'", form);

  if (options.allow_now && (start == "now" || start.empty())) {
    out.immediate = true;
  } else if (start == "now") {
    fail(spec, "start time T 'now' is only for 'tandem chaos' (immediately); give the sim time in seconds", form);
  } else {
    out.start_s = parse_number(spec, start, "start time T", out.kind, "s");
    if (out.start_s < 0) fail(spec, "start time T = " + std::string(start) + " is negative", form);
  }
  if (has_duration) {
    const std::string_view d = timing.substr(plus + 1);
    out.duration_s = parse_number(spec, d, "duration D", out.kind, "s");
    if (out.duration_s <= 0) fail(spec, "duration D = " + std::string(d) + " is not positive", form);
  }
  if (out.kind == FaultKind::delay) {
    out.delay_ms = parse_number(spec, value, "delay MS", out.kind, "ms");
    if (out.delay_ms <= 0) fail(spec, "delay MS = " + std::string(value) + " is not positive", form);
  } else if (out.kind == FaultKind::drop) {
    out.fraction = parse_number(spec, value, "fraction P", out.kind);
    if (out.fraction < 0 || out.fraction > 1) fail(spec, "fraction P = " + std::string(value) + " is outside [0, 1]", form);
  } else if (out.kind == FaultKind::netem) {
    parse_netem_value(spec, value, out, form);
  }
  return out;
}

FaultPlan FaultPlan::parse(std::string_view specs) {
  FaultPlan plan;
  while (!specs.empty()) {
    const auto semi = specs.find(';');
    const std::string_view one = trim(specs.substr(0, semi));
    if (!one.empty()) plan.add(one);
    if (semi == std::string_view::npos) break;
    specs.remove_prefix(semi + 1);
  }
  return plan;
}

FaultPlan FaultPlan::from_env() {
  FaultPlan plan;
  if (const char* env = std::getenv("TANDEM_FAULTS"); env && *env) {
    try {
      plan = parse(env);
    } catch (const FaultSpecError& e) {
      throw FaultSpecError(std::string("TANDEM_FAULTS: ") + e.what());
    }
  }
  if (const char* env = std::getenv("TANDEM_FAULTS_SEED"); env && *env) {
    const std::string_view text(env);
    uint64_t seed = 0;
    const auto [ptr, ec] = std::from_chars(text.data(), text.data() + text.size(), seed);
    if (ec != std::errc() || ptr != text.data() + text.size()) {
      throw FaultSpecError("TANDEM_FAULTS_SEED: value '" + std::string(text) +
                           "' is not a seed: expected an unsigned 64-bit integer");
    }
    plan.seed = seed;
  }
  return plan;
}

bool FaultPlan::empty() const {
  return std::none_of(specs_.begin(), specs_.end(), [](const FaultSpec& s) { return s.acts_on_bus(); });
}

std::vector<FaultSpec> FaultPlan::for_topic(const std::string& topic) const {
  std::vector<FaultSpec> out;
  for (const auto& s : specs_) {
    if (s.acts_on_bus() && s.target == topic) out.push_back(s);
  }
  return out;
}

std::string FaultPlan::describe() const {
  std::string out;
  for (const auto& s : specs_) {
    if (!out.empty()) out += "; ";
    const std::string window = "during [" + format_number(s.start_s) + ", " + format_number(s.start_s + s.duration_s) + ") s";
    switch (s.kind) {
      case FaultKind::delay:
        out += "delay " + s.target + " by " + format_number(s.delay_ms) + " ms from " + format_number(s.start_s) + " s on";
        break;
      case FaultKind::drop:
        out += "drop " + format_number(100 * s.fraction) + " % of " + s.target + " " + window;
        break;
      case FaultKind::corrupt:
        out += "corrupt " + s.target + " " + window;
        break;
      default:
        out += std::string(to_string(s.kind)) + " " + s.target + " at " + format_number(s.start_s) + " s (by the runner)";
        break;
    }
  }
  return out.empty() ? "none" : out;
}

// ------------------------------------------------------------------ installed plan, counters

namespace detail {

uint64_t mix64(uint64_t x) {
  // splitmix64's finalizer: every input bit affects every output bit.
  x += 0x9e3779b97f4a7c15ull;
  x = (x ^ (x >> 30)) * 0xbf58476d1ce4e5b9ull;
  x = (x ^ (x >> 27)) * 0x94d049bb133111ebull;
  return x ^ (x >> 31);
}

namespace {

// The first step k whose time k*dt is >= t. The tolerance keeps a time that is a whole number
// of steps in decimal (0.01 s at 1 kHz = step 10) on that step despite binary rounding.
int64_t first_step_at(double t, double dt) {
  constexpr double kMax = 4.0e18;   // far beyond any run, still within int64
  if (!std::isfinite(t)) return static_cast<int64_t>(kMax);
  const double k = std::ceil(t / dt - 1e-6);
  return static_cast<int64_t>(std::clamp(k, 0.0, kMax));
}

}  // namespace

TopicFaults::TopicFaults(std::string topic, const std::vector<FaultSpec>& specs, double dt_s, uint64_t seed,
                         CounterCells* counters)
    : topic_(std::move(topic)), seed_(mix64(seed ^ hash_value(topic_))), counters_(counters) {
  for (const auto& s : specs) {
    const int64_t begin = first_step_at(s.start_s, dt_s);
    const int64_t end = first_step_at(s.start_s + s.duration_s, dt_s);
    switch (s.kind) {
      case FaultKind::drop: drops_.push_back({begin, end, s.fraction}); break;
      case FaultKind::corrupt: corrupts_.push_back({begin, end, 0.0}); break;
      case FaultKind::delay:
        delays_.push_back({begin, std::chrono::duration_cast<Duration>(std::chrono::duration<double, std::milli>(s.delay_ms))});
        break;
      default: break;
    }
  }
}

double TopicFaults::drop_draw(int64_t step, uint64_t identity) const {
  const uint64_t h = mix64(mix64(seed_ ^ static_cast<uint64_t>(step)) ^ identity);
  return static_cast<double>(h >> 11) * 0x1.0p-53;
}

FaultAction TopicFaults::decide(int64_t step, uint64_t identity) const {
  FaultAction action;
  // Overlapping drop windows do not compound: the largest fraction of those open applies.
  double fraction = -1.0;
  for (const auto& w : drops_) {
    if (step >= w.begin_step && step < w.end_step) fraction = std::max(fraction, w.fraction);
  }
  if (fraction > 0.0 && drop_draw(step, identity) < fraction) {
    action.drop = true;
    return action;
  }
  for (const auto& w : corrupts_) {
    if (step >= w.begin_step && step < w.end_step) action.corrupt = true;
  }
  for (const auto& d : delays_) {
    if (step >= d.from_step) action.delay = std::max(action.delay, d.delay);
  }
  return action;
}

namespace {

struct Registry {
  std::mutex mutex;
  // Never erased: TopicFaults keep a pointer to their topic's cells.
  std::map<std::string, std::unique_ptr<CounterCells>> counters;
  std::map<std::string, std::shared_ptr<const TopicFaults>> installed;

  CounterCells* cells(const std::string& topic) {
    auto& c = counters[topic];
    if (!c) c = std::make_unique<CounterCells>();
    return c.get();
  }
};

Registry& registry() {
  static Registry r;
  return r;
}

void check_dt(double dt_s) {
  if (!std::isfinite(dt_s) || dt_s <= 0) {
    throw FaultSpecError("fault plan: control period dt = " + format_number(dt_s) +
                         " s is not usable: expected a positive finite number of seconds");
  }
}

std::map<std::string, std::shared_ptr<const TopicFaults>> compile(const FaultPlan& plan, double dt_s, Registry& r) {
  std::map<std::string, std::vector<FaultSpec>> by_topic;
  for (const auto& s : plan.specs()) {
    if (s.acts_on_bus()) by_topic[s.target].push_back(s);
  }
  std::map<std::string, std::shared_ptr<const TopicFaults>> out;
  for (const auto& [topic, specs] : by_topic) {
    out[topic] = std::make_shared<const TopicFaults>(topic, specs, dt_s, plan.seed, r.cells(topic));
  }
  return out;
}

}  // namespace

std::shared_ptr<const TopicFaults> faults_for_topic(const std::string& topic) {
  auto& r = registry();
  std::lock_guard lock(r.mutex);
  // The topic's own faults, else those of the nearest topic above it ("tandem/allocation" for
  // "tandem/allocation/uav2"): one decision rule, seed and count for all the slices.
  for (std::string name = topic;;) {
    const auto it = r.installed.find(name);
    if (it != r.installed.end()) return it->second;
    const auto slash = name.rfind('/');
    if (slash == std::string::npos || slash == 0) return nullptr;
    name.resize(slash);
  }
}

std::shared_ptr<const TopicFaults> compile_topic_faults(const FaultPlan& plan, const std::string& topic, double dt_s) {
  check_dt(dt_s);
  auto& r = registry();
  std::lock_guard lock(r.mutex);
  auto compiled = compile(plan, dt_s, r);
  const auto it = compiled.find(topic);
  return it == compiled.end() ? nullptr : it->second;
}

}  // namespace detail

int64_t fault_first_step(double t_s, double dt_s) { return detail::first_step_at(t_s, dt_s); }

void install_fault_plan(const FaultPlan& plan, double dt_s) {
  detail::check_dt(dt_s);
  auto& r = detail::registry();
  std::lock_guard lock(r.mutex);
  r.installed = detail::compile(plan, dt_s, r);
}

void clear_fault_plan() {
  auto& r = detail::registry();
  std::lock_guard lock(r.mutex);
  r.installed.clear();
}

std::map<std::string, FaultCounters> fault_counters_by_topic() {
  auto& r = detail::registry();
  std::lock_guard lock(r.mutex);
  std::map<std::string, FaultCounters> out;
  for (const auto& [topic, c] : r.counters) {
    out[topic] = {c->dropped.load(), c->corrupted.load(), c->delayed.load()};
  }
  return out;
}

FaultCounters fault_counters() {
  FaultCounters total;
  for (const auto& [topic, c] : fault_counters_by_topic()) {
    total.dropped += c.dropped;
    total.corrupted += c.corrupted;
    total.delayed += c.delayed;
  }
  return total;
}

void reset_fault_counters() {
  auto& r = detail::registry();
  std::lock_guard lock(r.mutex);
  for (auto& [topic, c] : r.counters) {
    c->dropped.store(0);
    c->corrupted.store(0);
    c->delayed.store(0);
  }
}

}  // namespace tandem::bus
