// The scheduling plan of the services (config/scheduling.yaml, built in): the same schema
// machinery as parameters. The built-in file names the service kinds; an overlay may change
// them but not add one (a misspelt kind would otherwise be silently ignored).
#include <algorithm>
#include <string>

#include "embedded_scheduling.hpp"
#include "schema.hpp"
#include "tandem/config/config.hpp"

namespace tandem::config {

using namespace detail;

namespace {

using Services = std::vector<std::pair<std::string, ServiceScheduling>>;

const Table<ServiceScheduling>& service_table() {
  static const Table<ServiceScheduling> table{
      field("priority", &ServiceScheduling::priority, integer(0, 98)),
      field("cpus", &ServiceScheduling::cpus, list(integer(0, 1023), 0, 1024, "a list of CPU numbers 0..1023 ([]: any)")),
  };
  return table;
}

/// `services`: a mapping of service kinds. With `open`, a kind not yet known is added (the
/// built-in file); otherwise an unknown kind is an error naming the known ones.
Codec<Services> services(bool open) {
  Codec<Services> codec;
  codec.expected = "a mapping of service kinds to {priority, cpus}";
  codec.parse = [open, expected = codec.expected](const Context& ctx, const std::string& path, const YAML::Node& node,
                                                   const Services& current) {
    if (!node.IsMap()) fail_value(ctx, path, node, "is not a mapping", expected);
    Services out = current;
    if (!open) {
      std::vector<std::string> kinds;
      for (const auto& entry : current) kinds.push_back(entry.first);
      check_keys(ctx, path, node, kinds);
    }
    for (const auto& item : node) {
      if (!item.first.IsScalar()) fail_value(ctx, path, item.first, "is not a service kind", expected);
      const std::string kind = item.first.Scalar();
      auto it = std::find_if(out.begin(), out.end(), [&](const auto& entry) { return entry.first == kind; });
      if (it == out.end()) it = out.insert(out.end(), {kind, ServiceScheduling{}});
      overlay(ctx, join_path(path, kind), item.second, service_table(), it->second);
    }
    return out;
  };
  codec.emit = [](const Services& value) {
    YAML::Node map(YAML::NodeType::Map);
    for (const auto& [kind, s] : value) map[kind] = dump(service_table(), s);
    return map;
  };
  return codec;
}

Table<SchedulingConfig> scheduling_table(bool open) {
  return {
      field("policy", &SchedulingConfig::policy,
            enumeration<std::string>({{"fifo", "fifo"}, {"other", "other"}})),
      field("lock_memory", &SchedulingConfig::lock_memory, boolean()),
      field("prefault_heap_mib", &SchedulingConfig::prefault_heap_mib, integer(0, 65536)),
      field("thread_stack_kib", &SchedulingConfig::thread_stack_kib, integer(64, 1048576)),
      field("services", &SchedulingConfig::services, services(open)),
  };
}

SchedulingConfig builtin() {
  const std::string source = "the built-in config/scheduling.yaml";
  const Context ctx{source, nullptr, false};
  SchedulingConfig config;
  overlay(ctx, "", parse_yaml(kBuiltinSchedulingYaml, source), scheduling_table(true), config);
  return config;
}

}  // namespace

const ServiceScheduling& SchedulingConfig::service(const std::string& kind) const {
  for (const auto& [name, s] : services) {
    if (name == kind) return s;
  }
  std::string kinds;
  for (const auto& entry : services) kinds += (kinds.empty() ? "" : ", ") + entry.first;
  throw ConfigError("scheduling", "services." + kind,
                    "scheduling: no entry services." + kind + ": expected one of the kinds " + kinds);
}

SchedulingConfig load_scheduling(const std::optional<std::filesystem::path>& file) {
  SchedulingConfig config = builtin();
  if (file) {
    const Context ctx{file->string(), nullptr, false};
    overlay(ctx, "", load_yaml_file(*file), scheduling_table(false), config);
  }
  return config;
}

SchedulingConfig scheduling_from_yaml(std::string_view yaml_text, std::string_view source) {
  SchedulingConfig config = builtin();
  const std::string name(source);
  const Context ctx{name, nullptr, false};
  overlay(ctx, "", parse_yaml(yaml_text, name), scheduling_table(false), config);
  return config;
}

}  // namespace tandem::config
