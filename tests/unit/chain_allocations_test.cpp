// Heap allocations on the step path: each chain stage's step, counted at malloc (glibc's
// __libc_* underneath, so C, C++ and Eigen allocations all count), over steps of a flight.
#include <gtest/gtest.h>

#include <cstdio>
#include <cstdlib>
#include <map>
#include <string>

#include "tandem/chain/stages.hpp"
#include "tandem/config/config.hpp"

extern "C" {
void* __libc_malloc(std::size_t);
void* __libc_calloc(std::size_t, std::size_t);
void* __libc_realloc(void*, std::size_t);
void* __libc_memalign(std::size_t, std::size_t);
void __libc_free(void*);
}

namespace {
long g_allocations = 0;
}

extern "C" {
void* malloc(std::size_t n) { ++g_allocations; return __libc_malloc(n); }
void* calloc(std::size_t n, std::size_t size) { ++g_allocations; return __libc_calloc(n, size); }
void* realloc(void* p, std::size_t n) { ++g_allocations; return __libc_realloc(p, n); }
void* memalign(std::size_t alignment, std::size_t n) { ++g_allocations; return __libc_memalign(alignment, n); }
void* aligned_alloc(std::size_t alignment, std::size_t n) { ++g_allocations; return __libc_memalign(alignment, n); }
int posix_memalign(void** out, std::size_t alignment, std::size_t n) {
  ++g_allocations;
  *out = __libc_memalign(alignment, n);
  return *out ? 0 : 12;
}
void free(void* p) { __libc_free(p); }
}

namespace tandem::chain {
namespace {

TEST(StepAllocations, PerStageOverAPushedFlight) {
  const control::Params params = config::load_params(std::nullopt, {});
  const control::Scenario scenario = config::load_scenario(std::string(TANDEM_SOURCE_DIR) + "/scenarios/push-x.yaml");
  PlantStage plant(params, scenario);
  ForceBridgeStage bridge(params);
  AdmittanceStage admittance(params, scenario);
  PositionStage position(params);
  const AttitudeStage attitude(params);
  const AllocatorStage allocator(params);
  std::vector<AgentStage> agents;
  for (int i = 1; i <= allocator.uav_count(); ++i) agents.emplace_back(params, i);

  std::map<std::string, long> counted;
  const auto count = [&](const char* stage, auto&& body) -> decltype(auto) {
    const long before = g_allocations;
    decltype(auto) result = body();   // a reference stays one: the stage's buffer, no copy
    const long n = g_allocations - before;   // before counted[] (its key may allocate)
    counted[stage] += n;
    return result;
  };
  const long warmup = 200, steps = 8000;   // through the 4 N push at 6 s
  for (long k = 0; k < warmup + steps; ++k) {
    if (k == warmup) counted.clear();
    const msg::PlantState state = count("plant.state_message", [&] { return plant.state_message(); });
    const auto& readings = count("plant.sensor_messages", [&]() -> const auto& { return plant.sensor_messages(state); });
    const msg::HumanWrench wrench = count("force-bridge", [&] { return bridge.step(readings, state); });
    const msg::Reference reference = count("admittance", [&] { return admittance.step(wrench); });
    const msg::AttitudeSetpoint setpoint = count("position-ctrl", [&] { return position.step(reference, state); });
    const msg::WrenchCmd command = count("attitude-ctrl", [&] { return attitude.step(setpoint, state); });
    const auto& slices = count("allocator", [&]() -> const auto& { return allocator.step(command); });
    std::vector<msg::RotorCmd> rotors;
    rotors.reserve(agents.size());
    for (std::size_t i = 0; i < agents.size(); ++i) {
      rotors.push_back(count("agent", [&] { return agents[i].step(slices[i]); }));
    }
    count("plant.apply", [&] { plant.apply(rotors); return 0; });
  }
  for (const auto& [stage, n] : counted) {
    std::printf("%-24s %8.3f allocations per step\n", stage.c_str(), static_cast<double>(n) / steps);
  }
  // Every stage computes on fixed-size Eigen types and arrays of at most kMaxUavs, and hands
  // out its per-UAV messages in a buffer of its own: none of them allocates (docs/realtime.md).
  for (const char* stage : {"plant.state_message", "plant.sensor_messages", "force-bridge", "admittance",
                            "position-ctrl", "attitude-ctrl", "allocator", "agent", "plant.apply"}) {
    EXPECT_EQ(counted[stage], 0) << stage;
  }
}

}  // namespace
}  // namespace tandem::chain
