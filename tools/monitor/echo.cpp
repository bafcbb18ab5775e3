// `echo TOPIC`: every sample decoded with the project's message types, one line, YAML or JSON.
#include <condition_variable>
#include <cstdio>
#include <deque>
#include <mutex>
#include <vector>

#include "monitor.hpp"

namespace tandem::monitor {

namespace {

// `a.b.c` into a sample; throws naming the path and the fields there are.
const Json& select(const Json& sample, const std::string& path) {
  const Json* at = &sample;
  std::size_t pos = 0;
  while (pos <= path.size()) {
    const std::size_t end = std::min(path.find('.', pos), path.size());
    const std::string key = path.substr(pos, end - pos);
    if (!at->is_object() || !at->contains(key)) {
      std::string fields;
      if (at->is_object()) {
        for (const auto& [k, v] : at->items()) fields += (fields.empty() ? "" : ", ") + k;
      }
      throw MonitorError("--field '" + path + "': no field '" + key + "' here: expected one of " +
                         (fields.empty() ? "(none: not a struct)" : fields));
    }
    at = &(*at)[key];
    pos = end + 1;
  }
  return *at;
}

}  // namespace

int run_echo(Session& session, const Options& options, const EchoOptions& echo) {
  session.wait_while_a_system_starts(std::chrono::seconds(30));
  using namespace std::chrono;
  if (echo.format != "line" && echo.format != "yaml" && echo.format != "json") {
    throw MonitorError("--format '" + echo.format + "': expected line, yaml or json");
  }
  const std::string format = options.json ? "json" : echo.format;
  const auto timeout = duration_cast<nanoseconds>(duration<double>(echo.timeout_s));
  // A name with topics under it (tandem/allocation) echoes them all.
  const Session::Stream stream = session.stream(echo.topic, timeout);
  const std::string& type = stream.type;

  // Samples are printed on this thread, not the middleware's: a slow terminal must not block DDS.
  std::mutex mutex;
  std::condition_variable cv;
  std::deque<Json> queue;
  std::vector<std::shared_ptr<void>> readers;
  const bool known = with_message_type(type, [&](auto sample) {
    using T = decltype(sample);
    for (const std::string& topic : stream.topics) {
      auto r = std::make_shared<bus::Reader<T>>(session.participant().reader<T>(topic, reader_qos()));
      r->on_sample([&](const T& s, const bus::SampleInfo&) {
        Json j = field_json(s);
        std::lock_guard lock(mutex);
        if (queue.size() < 10000) queue.push_back(std::move(j));
        cv.notify_one();
      });
      readers.push_back(r);
    }
  });
  if (!known) throw MonitorError("topic '" + echo.topic + "' has type " + type + ", which is not a Tandem message type");

  long printed = 0;
  const auto first_deadline = steady_clock::now() + timeout;
  while (!session.stopped() && (echo.count <= 0 || printed < echo.count)) {
    Json sample;
    {
      std::unique_lock lock(mutex);
      if (!cv.wait_for(lock, milliseconds(100), [&] { return !queue.empty(); })) {
        if (printed == 0 && steady_clock::now() >= first_deadline) {
          throw MonitorError("no sample on topic '" + echo.topic + "' within " + std::to_string(echo.timeout_s) + " s");
        }
        continue;
      }
      sample = std::move(queue.front());
      queue.pop_front();
    }
    const Json& out = echo.field.empty() ? sample : select(sample, echo.field);
    if (format == "json") {
      std::printf("%s\n", out.dump().c_str());
    } else if (format == "yaml") {
      std::printf("---\n%s", out.is_object() ? yaml(out).c_str() : (yaml(Json{{echo.field, out}})).c_str());
    } else {
      std::printf("%s\n", out.is_object() ? one_line(out).c_str() : one_line(Json{{echo.field, out}}).c_str());
    }
    std::fflush(stdout);
    ++printed;
  }
  readers.clear();
  return session.stopped() && echo.count > 0 && printed < echo.count ? 130 : 0;
}

}  // namespace tandem::monitor
