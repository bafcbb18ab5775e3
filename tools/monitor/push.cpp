// `push`: push the beam yourself from a terminal (docs/monitoring.md, "Push it yourself"). The
// keys (push_keys.hpp) become a held force, published on tandem/human_force_cmd while it acts;
// the plant applies it at the grip in a realtime run. A status line shows the force, the
// payload's position and who flies (the chain, a failsafe) in which mission phase.
#include <poll.h>
#include <termios.h>
#include <unistd.h>

#include <chrono>
#include <cstdio>
#include <mutex>
#include <optional>

#include "monitor.hpp"
#include "push_keys.hpp"
#include "tandem/runtime/topics.hpp"

namespace tandem::monitor {

namespace {

// The terminal in raw mode (no line buffering, no echo; Ctrl-C still signals) while it lives.
class RawTerminal {
 public:
  RawTerminal() {
    if (!::isatty(STDIN_FILENO) || ::tcgetattr(STDIN_FILENO, &saved_) != 0) return;
    termios raw = saved_;
    raw.c_lflag &= ~static_cast<tcflag_t>(ICANON | ECHO);
    raw.c_cc[VMIN] = 0;
    raw.c_cc[VTIME] = 0;
    active_ = ::tcsetattr(STDIN_FILENO, TCSANOW, &raw) == 0;
  }
  ~RawTerminal() {
    if (active_) ::tcsetattr(STDIN_FILENO, TCSANOW, &saved_);
  }
  RawTerminal(const RawTerminal&) = delete;
  RawTerminal& operator=(const RawTerminal&) = delete;

 private:
  termios saved_{};
  bool active_ = false;
};

// The IDL's names of a uint8 field's enum value ("?" for a value that is none).
template <class E>
std::string name_of(std::uint8_t value) {
  const auto known = msg::enum_from_value<E>(value);
  return known ? std::string(msg::to_string(*known)) : "?";
}

}  // namespace

int run_push(Session& session, const Options&, const PushOptions& options) {
  using Clock = std::chrono::steady_clock;
  if (!(options.force_n >= 0.0 && options.force_n <= options.max_force_n)) {
    throw MonitorError("--force-n " + std::to_string(options.force_n) + ": expected 0 <= force <= --max-force-n (" +
                       std::to_string(options.max_force_n) + " N)");
  }
  auto& participant = session.participant();
  PushWriter writer(participant);
  std::mutex mutex;
  std::optional<msg::PlantState> state;
  std::optional<msg::Reference> reference;
  auto state_reader = participant.reader<msg::PlantState>(runtime::topics::state, reader_qos(1));
  state_reader.on_sample([&](const msg::PlantState& s, const bus::SampleInfo&) {
    std::lock_guard lock(mutex);
    state = s;
  });
  auto reference_reader = participant.reader<msg::Reference>(runtime::topics::reference, reader_qos(1));
  reference_reader.on_sample([&](const msg::Reference& r, const bus::SampleInfo&) {
    std::lock_guard lock(mutex);
    reference = r;
  });

  push::KeyDecoder decoder;
  push::HeldPush held(options.force_n, options.step_n, options.max_force_n, options.hold_s);
  RawTerminal terminal;
  std::fprintf(stderr, "tandem push: arrows push along x (up/down) and y (left/right), PgUp/PgDn along z, "
                       "+/- change the force, Space releases, q quits\n");
  const auto start = Clock::now();
  const auto seconds = [&] { return std::chrono::duration<double>(Clock::now() - start).count(); };
  const auto period = std::chrono::duration<double>(1.0 / options.rate_hz);
  bool was_pushing = false, quit = false, input_open = true;
  auto next_publish = Clock::now(), next_status = Clock::now();
  const auto publish = [&](const std::array<double, 3>& force, double hold_s) { writer.write(force, hold_s, "tandem-push"); };
  while (!quit && !session.stopped() && (options.duration_s <= 0.0 || seconds() < options.duration_s)) {
    pollfd in{STDIN_FILENO, POLLIN, 0};
    const int ready = input_open ? ::poll(&in, 1, 10) : (::usleep(10000), 0);
    if (ready > 0) {
      char bytes[256];
      const ssize_t n = ::read(STDIN_FILENO, bytes, sizeof bytes);
      if (n <= 0) {
        input_open = false;   // end of input: the push so far runs out, then quit
      } else {
        for (push::Key k : decoder.feed(std::string_view(bytes, static_cast<std::size_t>(n)))) {
          if (!held.key(k, seconds())) quit = true;
        }
      }
    }
    const double now = seconds();
    const bool pushing = held.pushing(now);
    // While pushing, the force again every period with a short hold: if this program dies, the
    // plant stops pushing within 2 periods + the hold. At the release, once with hold 0.
    if (pushing && Clock::now() >= next_publish) {
      publish(held.force_n(now), 2.0 * period.count());
      next_publish = Clock::now() + std::chrono::duration_cast<Clock::duration>(period);
    } else if (!pushing && was_pushing) {
      publish({0.0, 0.0, 0.0}, 0.0);
    }
    was_pushing = pushing;
    if (!input_open && !pushing) quit = true;
    if (Clock::now() >= next_status) {
      next_status = Clock::now() + std::chrono::milliseconds(100);
      const auto f = held.force_n(now);
      // Who takes the pushes: a plant of a realtime run reads tandem/human_force_cmd.
      const char* taken = writer.taken() ? "plant listening" : "no plant takes pushes (a realtime run?)";
      std::lock_guard lock(mutex);
      char line[320];
      if (state) {
        std::snprintf(line, sizeof line, "force [%5.1f %5.1f %5.1f] N (set %.1f N) | position [%6.3f %6.3f %6.3f] m | %s, %s | %s",
                      f[0], f[1], f[2], held.magnitude_n(), state->position_m[0], state->position_m[1], state->position_m[2],
                      name_of<msg::RotorMode>(state->control_mode).c_str(),
                      reference ? name_of<msg::MissionPhase>(reference->phase).c_str() : "no reference", taken);
      } else {
        std::snprintf(line, sizeof line, "force [%5.1f %5.1f %5.1f] N (set %.1f N) | waiting for tandem/state on domain %d",
                      f[0], f[1], f[2], held.magnitude_n(), session.domain());
      }
      std::fprintf(stdout, "\r%s\x1b[K", line);
      std::fflush(stdout);
    }
  }
  if (was_pushing) publish({0.0, 0.0, 0.0}, 0.0);
  // Time for the reliable writer to deliver the release (without it the last force still ends
  // within its short hold).
  if (writer.written() > 0) session.sleep_for(std::chrono::milliseconds(300));
  std::fprintf(stdout, "\n");
  return 0;
}

}  // namespace tandem::monitor
