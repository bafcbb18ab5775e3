#include "faults.hpp"

#include <algorithm>
#include <cmath>

namespace tandem::sim {

namespace {
// The step of a sim time, as the bus turns a window's start into a step (faults.cpp).
long long step_at(double t_s, double dt_s) { return static_cast<long long>(std::max(0.0, std::ceil(t_s / dt_s - 1e-6))); }

const char* const kTopics[] = {"tandem/human_wrench", "tandem/reference", "tandem/setpoint", "tandem/wrench_cmd",
                               "tandem/allocation",   "tandem/rotor_cmd"};
}  // namespace

std::vector<std::string> faultable_services(int uav_count) {
  std::vector<std::string> names{"force-bridge", "admittance", "position-ctrl", "attitude-ctrl", "allocator"};
  for (int i = 1; i <= uav_count; ++i) names.push_back("agent-" + std::to_string(i));
  return names;
}

InProcessFaults build_faults(const std::vector<std::string>& specs, const control::Params& params, double restart_gap_s,
                             std::uint64_t seed) {
  InProcessFaults out;
  for (const std::string& s : specs) out.plan.add(s);
  out.plan.seed = seed;
  const double dt = params.control.dt_s();
  const std::vector<std::string> services = faultable_services(params.plant.vehicle.uav_count());
  for (const bus::FaultSpec& f : out.plan.specs()) {
    if (f.acts_on_bus()) {
      if (std::find(std::begin(kTopics), std::end(kTopics), f.target) == std::end(kTopics)) {
        std::string known;
        for (const char* t : kTopics) known += std::string(known.empty() ? "" : ", ") + t;
        throw bus::FaultSpecError("fault '" + f.text + "': topic '" + f.target +
                                  "' is not simulated in process: expected one of " + known);
      }
      continue;
    }
    if (std::find(services.begin(), services.end(), f.target) == services.end()) {
      std::string known;
      for (const std::string& n : services) known += (known.empty() ? "" : ", ") + n;
      throw bus::FaultSpecError("fault '" + f.text + "': service '" + f.target + "' does not exist: expected one of " + known +
                                " (the plant is the simulator)");
    }
    chain::ServiceOutage o;
    o.service = f.target;
    o.spec = f.text;
    o.from_step = step_at(f.start_s, dt);
    if (f.kind == bus::FaultKind::stop) o.until_step = step_at(f.start_s + f.duration_s, dt);
    if (f.kind == bus::FaultKind::restart) {
      o.until_step = step_at(f.start_s + restart_gap_s, dt);
      o.new_instance = true;
    }
    out.schedule.outages.push_back(o);
  }
  for (const char* topic : kTopics) {
    const auto compiled = bus::detail::compile_topic_faults(out.plan, topic, dt);
    if (!compiled) continue;
    out.compiled.push_back(compiled);
    chain::TopicFault t;
    t.topic = topic;
    for (const bus::FaultSpec& f : out.plan.for_topic(topic)) t.specs.push_back(f.text);
    const bus::detail::TopicFaults* decide = compiled.get();
    t.fate = [decide](long long step, std::uint64_t seq, long long key) {
      // bus::sample_identity: the writer's seq, and the key of a keyed topic.
      std::uint64_t identity = bus::detail::mix64(seq);
      if (key >= 0) identity = bus::detail::mix64(identity ^ static_cast<std::uint64_t>(key));
      const bus::detail::FaultAction a = decide->decide(step, identity);
      chain::SampleFate fate;
      fate.dropped = a.drop;
      fate.corrupted = a.corrupt;
      fate.delay_ms = std::chrono::duration<double, std::milli>(a.delay).count();
      return fate;
    };
    out.schedule.topics.push_back(std::move(t));
  }
  return out;
}

nlohmann::json fault_records(const InProcessFaults& faults, const chain::SimulationRun& run, double dt_s) {
  nlohmann::json out = nlohmann::json::array();
  for (const bus::FaultSpec& f : faults.plan.specs()) {
    const long long from = step_at(f.start_s, dt_s);
    nlohmann::json r{{"spec", f.text}, {"kind", std::string(bus::to_string(f.kind))}, {"target", f.target},
                     {"requested_t_s", f.start_s}, {"effective_t_s", from * dt_s}};
    if (!f.acts_on_bus()) {
      // In process the service answers every step up to the one before the fault.
      r["last_answered_step"] = from - 1;
    } else {
      r["last_answered_step"] = nullptr;
    }
    r["detected_t_s"] = nullptr;
    r["detection_latency_s"] = nullptr;
    for (const chain::FailsafeEvent& e : run.events) {
      if (e.transition.step >= from && e.transition.to != chain::FailsafeMode::normal) {
        r["detected_t_s"] = e.transition.step * dt_s;
        r["detected_by"] = e.service;
        r["detection_latency_s"] = (e.transition.step - from) * dt_s;
        break;
      }
    }
    out.push_back(r);
  }
  return out;
}

}  // namespace tandem::sim
