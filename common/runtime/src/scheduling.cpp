// Real-time scheduling: see scheduling.hpp. Each refusal names what the system lacks, so that a
// user on a laptop without privileges gets one line saying why and a normal run.
#include "tandem/runtime/scheduling.hpp"

#include <alloca.h>
#include <malloc.h>
#include <pthread.h>
#include <sched.h>
#include <sys/mman.h>
#include <sys/resource.h>
#include <unistd.h>

#include <cerrno>
#include <cstdlib>
#include <cstring>
#include <fstream>
#include <sstream>
#include <stdexcept>

namespace tandem::runtime {

namespace {

constexpr int kCapIpcLock = 14;   // linux/capability.h
constexpr int kCapSysNice = 23;

/// Whether the effective capability set (/proc/self/status CapEff) holds `cap`.
bool has_capability(int cap) {
  std::ifstream status("/proc/self/status");
  std::string line;
  while (std::getline(status, line)) {
    if (line.rfind("CapEff:", 0) == 0) {
      const unsigned long long mask = std::stoull(line.substr(7), nullptr, 16);
      return (mask >> cap) & 1ULL;
    }
  }
  return false;
}

std::string limit_text(int resource, const char* unit, unsigned long long divisor = 1) {
  rlimit limit{};
  if (getrlimit(resource, &limit) != 0) return "unknown";
  if (limit.rlim_cur == RLIM_INFINITY) return "unlimited";
  return std::to_string(static_cast<unsigned long long>(limit.rlim_cur) / divisor) + unit;
}

bool memlock_unlimited() {
  rlimit limit{};
  return getrlimit(RLIMIT_MEMLOCK, &limit) == 0 && limit.rlim_cur == RLIM_INFINITY;
}

// Touches every page of `bytes` of stack once, so that the step path finds it mapped.
__attribute__((noinline)) void prefault_stack(std::size_t bytes) {
  volatile char* block = static_cast<volatile char*>(alloca(bytes));
  const long page = sysconf(_SC_PAGESIZE);
  for (std::size_t i = 0; i < bytes; i += static_cast<std::size_t>(page)) block[i] = 0;
}

void prefault_heap(std::size_t bytes) {
  if (bytes == 0) return;
  // Kept in the heap once freed: no trimming, no separate mappings, one arena for every thread
  // (each thread's own arena would start unfaulted).
  mallopt(M_MMAP_MAX, 0);
  mallopt(M_TRIM_THRESHOLD, -1);
  mallopt(M_ARENA_MAX, 1);
  auto* block = static_cast<volatile char*>(std::malloc(bytes));
  if (block == nullptr) return;
  const long page = sysconf(_SC_PAGESIZE);
  for (std::size_t i = 0; i < bytes; i += static_cast<std::size_t>(page)) block[i] = 0;
  std::free(const_cast<char*>(block));
}

std::vector<int> affinity_of_this_thread() {
  std::vector<int> cpus;
  cpu_set_t set;
  CPU_ZERO(&set);
  if (sched_getaffinity(0, sizeof(set), &set) == 0) {
    for (int cpu = 0; cpu < CPU_SETSIZE; ++cpu) {
      if (CPU_ISSET(cpu, &set)) cpus.push_back(cpu);
    }
  }
  return cpus;
}

std::string cpu_list(const std::vector<int>& cpus) {
  std::string text;
  for (int cpu : cpus) text += (text.empty() ? "" : ",") + std::to_string(cpu);
  return text;
}

}  // namespace

std::string policy_name(int policy) {
  switch (policy) {
    case SCHED_OTHER: return "SCHED_OTHER";
    case SCHED_FIFO: return "SCHED_FIFO";
    case SCHED_RR: return "SCHED_RR";
    case SCHED_BATCH: return "SCHED_BATCH";
    case SCHED_IDLE: return "SCHED_IDLE";
    default: return "policy " + std::to_string(policy);
  }
}

SchedulingRequest scheduling_request(const config::SchedulingConfig& plan, const std::string& kind,
                                     const std::optional<std::string>& policy_override,
                                     const std::optional<int>& priority_override,
                                     const std::optional<std::vector<int>>& cpus_override) {
  const config::ServiceScheduling& entry = plan.service(kind);
  SchedulingRequest request;
  const std::string policy = policy_override.value_or(plan.policy);
  if (policy != "fifo" && policy != "other") {
    throw std::invalid_argument("--sched-policy '" + policy + "': expected fifo or other");
  }
  if (priority_override && (*priority_override < 1 || *priority_override > 98)) {
    throw std::invalid_argument("--sched-priority " + std::to_string(*priority_override) +
                                ": expected a SCHED_FIFO priority in 1..98");
  }
  request.priority = priority_override.value_or(entry.priority);
  request.fifo = policy == "fifo" && request.priority > 0;
  request.lock_memory = plan.lock_memory;
  request.prefault_heap_bytes = static_cast<std::size_t>(plan.prefault_heap_mib) << 20;
  request.thread_stack_bytes = static_cast<std::size_t>(plan.thread_stack_kib) << 10;
  request.cpus = cpus_override.value_or(entry.cpus);
  return request;
}

SchedulingOutcome apply_scheduling(const SchedulingRequest& request) {
  SchedulingOutcome outcome;

  if (!request.cpus.empty()) {
    const long online = sysconf(_SC_NPROCESSORS_ONLN);
    cpu_set_t set;
    CPU_ZERO(&set);
    for (int cpu : request.cpus) {
      if (cpu < 0 || cpu >= CPU_SETSIZE) throw std::invalid_argument("cpus: CPU " + std::to_string(cpu) + ": expected 0.." + std::to_string(online - 1));
      CPU_SET(cpu, &set);
    }
    if (sched_setaffinity(0, sizeof(set), &set) != 0) {
      throw std::invalid_argument("cpus [" + cpu_list(request.cpus) + "]: " + std::strerror(errno) +
                                  ": expected CPUs this process may use (" + cpu_list(affinity_of_this_thread()) + ")");
    }
  }

  // Threads created from here on (the middleware's) get this stack; with MCL_FUTURE each is
  // faulted in and locked whole.
  if (request.thread_stack_bytes > 0) {
    pthread_attr_t attr;
    if (pthread_getattr_default_np(&attr) == 0) {
      pthread_attr_setstacksize(&attr, request.thread_stack_bytes);
      pthread_setattr_default_np(&attr);
      pthread_attr_destroy(&attr);
    }
  }

  if (request.lock_memory) {
    if (!memlock_unlimited() && !has_capability(kCapIpcLock)) {
      // MCL_FUTURE under a limit would make a later allocation fail instead of the lock.
      outcome.warnings.push_back("memory not locked: needs CAP_IPC_LOCK or an unlimited memlock limit, which is " +
                                 limit_text(RLIMIT_MEMLOCK, " KiB", 1024) + " (compose: cap_add IPC_LOCK); running unlocked");
    } else if (mlockall(MCL_CURRENT | MCL_FUTURE) != 0) {
      outcome.warnings.push_back(std::string("memory not locked: mlockall: ") + std::strerror(errno));
    } else {
      outcome.memory_locked = true;
    }
  }
  prefault_heap(request.prefault_heap_bytes);
  prefault_stack(256 * 1024);

  if (request.fifo) {
    sched_param param{};
    param.sched_priority = request.priority;
    if (sched_setscheduler(0, SCHED_FIFO, &param) != 0) {
      const int error = errno;
      std::string why = std::strerror(error);
      if (error == EPERM && has_capability(kCapSysNice)) {
        // Allowed by capability, refused by the kernel: real-time group scheduling, and this
        // process's cgroup has no real-time budget (a container's, by default).
        why += "; the process has CAP_SYS_NICE, so its cgroup has no real-time budget: cpu.rt_runtime_us 0 "
               "(a container: podman --cpu-rt-runtime)";
      } else if (error == EPERM) {
        why += "; needs CAP_SYS_NICE or an rtprio limit >= " + std::to_string(request.priority) + ", which is " +
               limit_text(RLIMIT_RTPRIO, "") + "; compose: cap_add SYS_NICE";
      }
      outcome.warnings.push_back("real-time scheduling not available: SCHED_FIFO priority " +
                                 std::to_string(request.priority) + " refused (" + why +
                                 "); running with the normal scheduler");
    }
  }

  const int policy = sched_getscheduler(0);
  sched_param param{};
  sched_getparam(0, &param);
  outcome.policy = policy_name(policy);
  outcome.priority = param.sched_priority;
  outcome.cpus = affinity_of_this_thread();
  return outcome;
}

std::string SchedulingOutcome::describe() const {
  std::ostringstream text;
  text << policy;
  if (priority > 0) text << " priority " << priority;
  text << (memory_locked ? ", memory locked" : ", memory not locked") << ", CPUs " << cpu_list(cpus);
  return text.str();
}

}  // namespace tandem::runtime
