// tandem-monitor: watch a running Tandem system on either DDS vendor (or a mixed one), from
// DDS built-in discovery and the project's message types. docs/monitoring.md.
#include "tandem/cli/parse.hpp"

#include <cstdio>

#include "monitor.hpp"

using namespace tandem::monitor;

int main(int argc, char** argv) {
  CLI::App app{"tandem-monitor: list, hz, echo, latency, health, foxglove, push of a running Tandem system on Fast DDS, "
               "Cyclone DDS or both (DDS built-in discovery; loopback-only by default)"};
  app.name("tandem monitor");
  app.require_subcommand(1);
  // The common options (--json, --dds...) also after the subcommand: `list --json`.
  app.fallthrough();
  Options options;
  app.add_option("--dds", options.dds, "DDS vendor of the monitor itself: fastdds or cyclonedds (default: $TANDEM_DDS, "
                                       "else cyclonedds); it sees participants of both");
  app.add_option("--domain", options.domain, "DDS domain id (default: $TANDEM_DOMAIN_ID, else 0)")->check(CLI::Range(0, 232));
  app.add_option("--network-profile", options.network_profile, "localhost (default) or lan")->capture_default_str();
  app.add_option("--dds-profile", options.dds_profile_file, "vendor XML profile file (overrides the built-in one)");
  app.add_flag("--json", options.json, "machine-readable output");
  app.add_option("--mode", options.mode, "the system's mode, realtime or lockstep: the monitor takes the scheduling "
                                         "plan's entry for it (lockstep: with the chain, which keeps every core busy)")
      ->capture_default_str();
  app.add_option("--sched-config", options.sched_config_file,
                 "scheduling overlay YAML (layout: config/scheduling.yaml; default: $TANDEM_SCHED_CONFIG, else the built-in)")
      ->envname("TANDEM_SCHED_CONFIG");
  app.add_option("--sched-policy", options.sched_policy, "fifo (SCHED_FIFO where allowed) or other (default: "
                                                         "$TANDEM_SCHED_POLICY, else the scheduling file's)")
      ->envname("TANDEM_SCHED_POLICY");
  app.add_option("--sched-priority", options.sched_priority,
                 "SCHED_FIFO priority of the monitor, 1..98 (default: the scheduling file's for --mode)");

  ListOptions list;
  auto* list_cmd = app.add_subcommand("list", "participants (vendor, host, process), topics (type, writers, readers)");
  list_cmd->add_option("--wait-s", list.wait_s, "how long to let discovery run first")->capture_default_str()->check(CLI::Range(0.0, 600.0));
  list_cmd->add_flag("--all", list.all, "include the monitor's own participant");

  HzOptions hz;
  auto* hz_cmd = app.add_subcommand("hz", "rate and jitter of a topic");
  hz_cmd->add_option("topic", hz.topic, "topic name, e.g. tandem/state")->required();
  hz_cmd->add_option("--duration-s", hz.duration_s, "measure this long, then print the total and exit (default: until Ctrl-C)")
      ->check(CLI::Range(0.0, 86400.0));
  hz_cmd->add_option("--window-s", hz.window_s, "one line per window")->capture_default_str()->check(CLI::Range(0.05, 3600.0));
  hz_cmd->add_option("--timeout-s", hz.timeout_s, "wait this long for the topic and its first sample")->capture_default_str();

  EchoOptions echo;
  auto* echo_cmd = app.add_subcommand("echo", "print the samples of a topic, decoded");
  echo_cmd->add_option("topic", echo.topic, "topic name, e.g. tandem/heartbeat")->required();
  echo_cmd->add_option("--format", echo.format, "line (one per sample), yaml or json")->capture_default_str();
  echo_cmd->add_option("--count", echo.count, "exit after this many samples (default: until Ctrl-C)");
  echo_cmd->add_option("--field", echo.field, "print only this field (dotted, e.g. header.step)");
  echo_cmd->add_option("--timeout-s", echo.timeout_s, "wait this long for the topic and its first sample")->capture_default_str();

  LatencyOptions latency;
  auto* latency_cmd = app.add_subcommand("latency", "per-hop and end-to-end latency of the control chain");
  latency_cmd->add_option("--duration-s", latency.duration_s, "measure this long, print the total and exit (default: a table per window until Ctrl-C)");
  latency_cmd->add_option("--window-s", latency.window_s, "one table per window")->capture_default_str()->check(CLI::Range(0.1, 3600.0));

  HealthOptions health;
  auto* health_cmd = app.add_subcommand("health", "heartbeat, mode, failsafe state and counters of every service");
  health_cmd->add_flag("--plain", health.plain, "print a table per refresh instead of redrawing (also when stdout is not a terminal)");
  health_cmd->add_option("--period-s", health.period_s, "refresh period")->capture_default_str()->check(CLI::Range(0.05, 60.0));
  health_cmd->add_option("--duration-s", health.duration_s, "exit after this long (default: until Ctrl-C)");
  health_cmd->add_option("--stale-after-s", health.stale_after_s, "flag a heartbeat older than this (!)")->capture_default_str();

  FoxgloveOptions foxglove;
  auto* foxglove_cmd = app.add_subcommand("foxglove", "a Foxglove WebSocket server (foxglove.websocket.v1): every "
                                                      "Tandem topic as a channel, live");
  foxglove_cmd->add_option("--port", foxglove.port, "TCP port (0: any free one, printed)")->capture_default_str()->check(CLI::Range(0, 65535));
  foxglove_cmd->add_option("--listen", foxglove.listen, "address to listen on; not a loopback one is warned about")
      ->capture_default_str();
  foxglove_cmd->add_option("--params", foxglove.params_file, "the run's parameter YAML, for the 3D scene's geometry "
                                                             "(default: built-in = config/default.yaml)");
  foxglove_cmd->add_option("--set", foxglove.sets, "KEY=VALUE parameter override, as for the services (repeatable)");
  foxglove_cmd->add_option("--teleop-force-n", foxglove.teleop_force_n, "a client's Twist pushes this many N per unit of "
                                                                        "linear x, y, z (Foxglove's Teleop panel)")
      ->capture_default_str()->check(CLI::Range(0.0, 1000.0));
  foxglove_cmd->add_option("--teleop-hold-s", foxglove.teleop_hold_s, "how long a client's push holds (set the Teleop "
                                                                      "panel's publish rate above 1 / this)")
      ->capture_default_str()->check(CLI::Range(0.01, 10.0));

  PushOptions push;
  auto* push_cmd = app.add_subcommand("push", "push the beam yourself from this terminal (realtime runs): arrows along "
                                              "x and y, PgUp/PgDn along z, +/- the force, Space releases, q quits");
  push_cmd->add_option("--force-n", push.force_n, "the force a key pushes with")->capture_default_str()->check(CLI::Range(0.0, 1000.0));
  push_cmd->add_option("--step-n", push.step_n, "+/- change the force by this much")->capture_default_str()->check(CLI::Range(0.0, 1000.0));
  push_cmd->add_option("--max-force-n", push.max_force_n, "the largest force + reaches (the plant bounds it too: "
                                                          "plant.live_push.max_force_n)")->capture_default_str()->check(CLI::Range(0.0, 1000.0));
  push_cmd->add_option("--hold-s", push.hold_s, "a push lasts this long after the last press of its key (longer than "
                                                "the terminal's key repeat delay)")->capture_default_str()->check(CLI::Range(0.05, 10.0));
  push_cmd->add_option("--rate-hz", push.rate_hz, "commands per second while pushing")->capture_default_str()->check(CLI::Range(5.0, 1000.0));
  push_cmd->add_option("--duration-s", push.duration_s, "exit after this long (default: until q or Ctrl-C)")->check(CLI::Range(0.0, 86400.0));

  if (const auto code = tandem::cli::parse(app, argc, argv)) return *code;
  try {
    Session session(options);
    if (*list_cmd) return run_list(session, options, list);
    if (*hz_cmd) return run_hz(session, options, hz);
    if (*echo_cmd) return run_echo(session, options, echo);
    if (*latency_cmd) return run_latency(session, options, latency);
    if (*health_cmd) return run_health(session, options, health);
    if (*foxglove_cmd) return run_foxglove(session, options, foxglove);
    if (*push_cmd) return run_push(session, options, push);
  } catch (const MonitorError& e) {
    std::fprintf(stderr, "tandem-monitor: %s\n", e.what());
    return 1;
  } catch (const tandem::bus::BusError& e) {
    std::fprintf(stderr, "tandem-monitor: %s\n", e.what());
    return 2;
  }
  return 2;
}
