// The scheduling plan (config/scheduling.yaml) and its application to a process.
#include <gtest/gtest.h>
#include <pthread.h>
#include <sched.h>
#include <sys/wait.h>
#include <unistd.h>

#include <string>
#include <thread>

#include "tandem/config/config.hpp"
#include "tandem/runtime/scheduling.hpp"

namespace tandem::runtime {
namespace {

using config::ConfigError;

std::string error_of(const std::string& yaml) {
  try {
    config::scheduling_from_yaml(yaml, "test.yaml");
  } catch (const ConfigError& e) {
    return e.what();
  }
  return "";
}

TEST(SchedulingPlan, BuiltInNamesEveryServiceKindWithAPriority) {
  const config::SchedulingConfig plan = config::load_scheduling(std::nullopt);
  EXPECT_EQ(plan.policy, "fifo");
  EXPECT_TRUE(plan.lock_memory);
  EXPECT_GT(plan.prefault_heap_mib, 0);
  for (const char* kind : {"plant", "agent", "allocator", "attitude-ctrl", "position-ctrl", "admittance", "force-bridge"}) {
    const int priority = plan.service(kind).priority;
    EXPECT_GE(priority, 1) << kind;
    EXPECT_LE(priority, 98) << kind;
  }
  EXPECT_EQ(plan.service("recorder").priority, 0);   // outside the loop
  EXPECT_EQ(plan.service("recorder-lockstep").priority, plan.service("plant").priority);   // with the chain in lockstep
  EXPECT_EQ(plan.service("monitor").priority, 0);    // an observer never delays a realtime loop
  EXPECT_EQ(plan.service("monitor-lockstep").priority, plan.service("plant").priority);
  EXPECT_THROW(plan.service("no-such-service"), ConfigError);
}

TEST(SchedulingPlan, AnOverlayChangesOnlyWhatItNames) {
  const auto base = config::load_scheduling(std::nullopt);
  const auto plan = config::scheduling_from_yaml("services: {allocator: {priority: 30, cpus: [1]}}\n", "test.yaml");
  EXPECT_EQ(plan.service("allocator").priority, 30);
  EXPECT_EQ(plan.service("allocator").cpus, std::vector<int>{1});
  EXPECT_EQ(plan.service("plant").priority, base.service("plant").priority);
  EXPECT_EQ(plan.services.size(), base.services.size());
}

TEST(SchedulingPlan, BadInputNamesTheKeyTheValueAndWhatWasExpected) {
  std::string e = error_of("services: {alocator: {priority: 30}}\n");
  EXPECT_NE(e.find("alocator"), std::string::npos) << e;
  EXPECT_NE(e.find("allocator"), std::string::npos) << e;   // the known kinds are listed
  e = error_of("services: {plant: {priority: 99}}\n");
  EXPECT_NE(e.find("services.plant.priority"), std::string::npos) << e;
  EXPECT_NE(e.find("99"), std::string::npos) << e;
  EXPECT_NE(e.find("0..98"), std::string::npos) << e;
  e = error_of("policy: rr\n");
  EXPECT_NE(e.find("'policy'"), std::string::npos) << e;
  EXPECT_NE(e.find("fifo or other"), std::string::npos) << e;
  e = error_of("services: {plant: {cpus: [one]}}\n");
  EXPECT_NE(e.find("services.plant.cpus[0]"), std::string::npos) << e;
  e = error_of("thread_stack_kib: 1\n");
  EXPECT_NE(e.find("thread_stack_kib"), std::string::npos) << e;
}

TEST(SchedulingRequest, OverridesAndTheNormalScheduler) {
  const auto plan = config::load_scheduling(std::nullopt);
  SchedulingRequest r = scheduling_request(plan, "plant", std::nullopt, std::nullopt, std::nullopt);
  EXPECT_TRUE(r.fifo);
  EXPECT_EQ(r.priority, plan.service("plant").priority);
  EXPECT_EQ(r.prefault_heap_bytes, static_cast<std::size_t>(plan.prefault_heap_mib) << 20);
  r = scheduling_request(plan, "plant", std::string("other"), std::nullopt, std::nullopt);
  EXPECT_FALSE(r.fifo);
  r = scheduling_request(plan, "recorder", std::nullopt, std::nullopt, std::nullopt);
  EXPECT_FALSE(r.fifo);   // priority 0
  r = scheduling_request(plan, "allocator", std::nullopt, 12, std::vector<int>{0});
  EXPECT_EQ(r.priority, 12);
  EXPECT_EQ(r.cpus, std::vector<int>{0});
  try {
    scheduling_request(plan, "plant", std::nullopt, 99, std::nullopt);
    ADD_FAILURE() << "priority 99 accepted";
  } catch (const std::invalid_argument& e) {
    EXPECT_NE(std::string(e.what()).find("--sched-priority 99"), std::string::npos) << e.what();
  }
}

// In a child process (the test's own scheduling stays as it was): what apply_scheduling reports
// is what the kernel says, and a thread created afterwards inherits the policy, the priority and
// the stack size. Exit status: 0 as expected, 10 + n for failure n.
int child_applies(const SchedulingRequest& request) {
  const SchedulingOutcome outcome = apply_scheduling(request);
  sched_param param{};
  sched_getparam(0, &param);
  if (outcome.policy != policy_name(sched_getscheduler(0)) || outcome.priority != param.sched_priority) return 11;
  const bool granted = outcome.warnings.empty();
  if (granted && (outcome.policy != "SCHED_FIFO" || outcome.priority != request.priority)) return 12;
  if (!granted && outcome.policy != "SCHED_OTHER") return 13;
  int thread_policy = -1, thread_priority = -1;
  std::size_t stack = 0;
  std::thread([&] {
    sched_param p{};
    pthread_getschedparam(pthread_self(), &thread_policy, &p);
    thread_priority = p.sched_priority;
    pthread_attr_t attr;
    pthread_getattr_np(pthread_self(), &attr);
    pthread_attr_getstacksize(&attr, &stack);
    pthread_attr_destroy(&attr);
  }).join();
  if (policy_name(thread_policy) != outcome.policy || thread_priority != outcome.priority) return 14;
  if (stack != request.thread_stack_bytes) return 15;
  return 0;
}

int in_child(const std::function<int()>& body) {
  const pid_t pid = fork();
  if (pid == 0) _exit(body());
  int status = 0;
  waitpid(pid, &status, 0);
  return WIFEXITED(status) ? WEXITSTATUS(status) : 100 + WTERMSIG(status);
}

TEST(ApplyScheduling, WhatItReportsIsWhatTheKernelSaysAndThreadsInherit) {
  SchedulingRequest request;
  request.fifo = true;
  request.priority = 10;
  request.lock_memory = false;
  request.prefault_heap_bytes = 1 << 20;
  request.thread_stack_bytes = 512 << 10;
  EXPECT_EQ(in_child([&] { return child_applies(request); }), 0);
}

TEST(ApplyScheduling, ACpuThatDoesNotExistIsAnErrorNamingIt) {
  SchedulingRequest request;
  request.cpus = {1023};
  const int code = in_child([&] {
    try {
      apply_scheduling(request);
    } catch (const std::invalid_argument& e) {
      return std::string(e.what()).find("cpus [1023]") != std::string::npos ? 0 : 2;
    }
    return 1;
  });
  EXPECT_EQ(code, 0);
}

}  // namespace
}  // namespace tandem::runtime
