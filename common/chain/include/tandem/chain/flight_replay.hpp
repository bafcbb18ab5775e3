// The flight record of a recording: the recorded samples, in the order they were received,
// become the StepRecords the plant gave chain::FlightLog during the flight, so that
// trajectory.csv and the flight figures of summary.json come from the same code either way
// (tandem-record-derive, docs/recording.md).
//
// Step k is assembled as the plant does: the state of step k (which carries the force the world
// applied in it), and of each other input -- reference, setpoint, wrench command, every UAV's
// rotor command -- the sample of step k, or where it is missing the newest one of an earlier
// step (the plant flies on with the newest it has). Where every input of every step was on
// time (a lockstep flight without failsafe) the result is the plant's own, bit for bit. Steps
// are recorded once no sample of theirs can still come: `settle_steps` behind the newest state.
#pragma once

#include <map>
#include <optional>
#include <vector>

#include "tandem/chain/flight_log.hpp"
#include "tandem/msg/messages.hpp"

namespace tandem::chain {

class FlightReplay {
 public:
  struct Counts {
    long long steps = 0;               // recorded into the log
    long long steps_without_state = 0; // a gap in the recorded states: not in the log
    long long inputs_filled = 0;       // an input of a step taken from an earlier step
    long long late_samples = 0;        // a sample of a step already recorded: not used
  };

  FlightReplay(int uav_count, FlightLog& log, long long settle_steps = 200);

  void add(const msg::PlantState& state);
  void add(const msg::Reference& reference);
  void add(const msg::AttitudeSetpoint& setpoint);
  void add(const msg::WrenchCmd& wrench);
  void add(const msg::RotorCmd& command);
  /// Records every step still pending (the recording ended).
  void finish();
  const Counts& counts() const { return counts_; }

 private:
  struct Pending {
    std::optional<msg::PlantState> state;
    std::optional<msg::Reference> reference;
    std::optional<msg::AttitudeSetpoint> setpoint;
    std::optional<msg::WrenchCmd> wrench;
    std::vector<std::optional<msg::RotorCmd>> commands;
  };
  Pending* pending_for(long long step);
  void record_until(long long last_step);

  int uav_count_;
  FlightLog& log_;
  long long settle_steps_;
  std::map<long long, Pending> pending_;
  long long next_step_ = 0;            // every step below is recorded
  long long newest_state_step_ = -1;
  // The newest of each input so far, in step order.
  std::optional<msg::Reference> reference_;
  std::optional<msg::AttitudeSetpoint> setpoint_;
  std::optional<msg::WrenchCmd> wrench_;
  std::vector<std::optional<msg::RotorCmd>> commands_;
  std::vector<msg::RotorCmd> step_commands_;
  Counts counts_;
};

}  // namespace tandem::chain
