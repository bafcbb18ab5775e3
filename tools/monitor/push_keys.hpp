// `tandem push`: the terminal's bytes as keys, and the force a person holds with them. Pure
// (no terminal, no clock, no DDS), so that the decoding and the holding are tested alone.
//
// A terminal reports key presses, never releases; a held key repeats (after the terminal's
// repeat delay, typically 250-600 ms, then some 30 times a second). So a push lasts while the
// presses keep coming: until hold_s after the last press of its key (default 0.6 s, longer than
// the usual repeat delay), or at once on Space or another direction.
#pragma once

#include <algorithm>
#include <array>
#include <cstddef>
#include <string>
#include <string_view>
#include <vector>

namespace tandem::monitor::push {

enum class Key { up, down, left, right, page_up, page_down, stronger, weaker, release, quit };

/// Decodes ANSI/VT key sequences: arrows (ESC [ A..D and ESC O A..D), PgUp (ESC [ 5 ~), PgDn
/// (ESC [ 6 ~), '+'/'=' stronger, '-'/'_' weaker, Space release, 'q'/Ctrl-C quit. Other bytes
/// are skipped; an incomplete sequence waits for the rest of its bytes.
class KeyDecoder {
 public:
  std::vector<Key> feed(std::string_view bytes) {
    std::vector<Key> keys;
    pending_.append(bytes);
    std::size_t i = 0;
    while (i < pending_.size()) {
      const char c = pending_[i];
      if (c != '\x1b') {
        if (c == '+' || c == '=') keys.push_back(Key::stronger);
        else if (c == '-' || c == '_') keys.push_back(Key::weaker);
        else if (c == ' ') keys.push_back(Key::release);
        else if (c == 'q' || c == 'Q' || c == '\x03') keys.push_back(Key::quit);
        ++i;
        continue;
      }
      // ESC: a CSI (ESC [) or SS3 (ESC O) sequence; its end is a byte in 0x40..0x7e.
      if (i + 1 >= pending_.size()) break;   // wait for the rest
      const char kind = pending_[i + 1];
      if (kind != '[' && kind != 'O') {
        i += 1;   // a lone ESC: skip it
        continue;
      }
      std::size_t end = i + 2;
      while (end < pending_.size() && !(pending_[end] >= 0x40 && pending_[end] <= 0x7e)) ++end;
      if (end >= pending_.size()) break;   // wait for the final byte
      const std::string_view body(pending_.data() + i + 2, end - (i + 2));
      switch (pending_[end]) {
        case 'A': keys.push_back(Key::up); break;
        case 'B': keys.push_back(Key::down); break;
        case 'C': keys.push_back(Key::right); break;
        case 'D': keys.push_back(Key::left); break;
        case '~':
          if (body == "5") keys.push_back(Key::page_up);
          else if (body == "6") keys.push_back(Key::page_down);
          break;
        default: break;
      }
      i = end + 1;
    }
    pending_.erase(0, i);
    return keys;
  }

 private:
  std::string pending_;
};

/// The force a person holds (world frame, N): the direction of the last direction key, at the
/// chosen magnitude, until hold_s after its last press. Up/down push along +x/-x, left/right
/// along +y/-y (x forward, y left, z up), PgUp/PgDn along +z/-z.
class HeldPush {
 public:
  HeldPush(double magnitude_n, double step_n, double max_n, double hold_s)
      : magnitude_n_(magnitude_n), step_n_(step_n), max_n_(max_n), hold_s_(hold_s) {}

  /// Returns false for quit.
  bool key(Key k, double now_s) {
    switch (k) {
      case Key::up: return press({1, 0, 0}, now_s);
      case Key::down: return press({-1, 0, 0}, now_s);
      case Key::left: return press({0, 1, 0}, now_s);
      case Key::right: return press({0, -1, 0}, now_s);
      case Key::page_up: return press({0, 0, 1}, now_s);
      case Key::page_down: return press({0, 0, -1}, now_s);
      case Key::stronger: magnitude_n_ = std::min(max_n_, magnitude_n_ + step_n_); return true;
      case Key::weaker: magnitude_n_ = std::max(0.0, magnitude_n_ - step_n_); return true;
      case Key::release: until_s_ = -1.0; return true;
      case Key::quit: until_s_ = -1.0; return false;
    }
    return true;
  }
  bool pushing(double now_s) const { return now_s < until_s_; }
  std::array<double, 3> force_n(double now_s) const {
    if (!pushing(now_s)) return {0.0, 0.0, 0.0};
    return {direction_[0] * magnitude_n_, direction_[1] * magnitude_n_, direction_[2] * magnitude_n_};
  }
  double magnitude_n() const { return magnitude_n_; }
  double hold_s() const { return hold_s_; }

 private:
  bool press(std::array<double, 3> direction, double now_s) {
    direction_ = direction;
    until_s_ = now_s + hold_s_;
    return true;
  }
  double magnitude_n_, step_n_, max_n_, hold_s_;
  std::array<double, 3> direction_{0.0, 0.0, 0.0};
  double until_s_ = -1.0;
};

}  // namespace tandem::monitor::push
