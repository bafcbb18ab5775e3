# The paper's mission (Fig. 4b): take-off to 1.5 m over 4 s, after which the admittance takes
# over; an upward push; a zigzag of horizontal pushes through the corridor, each followed by
# about 4 s for the system to settle; then landing. With K = 0 each pulse moves the reference by
# F T / C (C = 1.54 N s/m): 5.2 m forward, 3.4 m sideways, 1.9 m up. Every pulse stays at or
# below 5 N, within what two UAVs can follow.
name: paper-mission
duration_s: 60.0
initial_position_m: [0.0, 0.0, 0.0]
takeoff: {altitude_m: 1.5, duration_s: 4.0}
forces:                            # human force on the payload, world frame
  - {start_s: 7.0,  duration_s: 1.0, force_n: [0.0, 0.0, 3.0]}    # lift
  - {start_s: 12.0, duration_s: 2.0, force_n: [4.0, 0.0, 0.0]}    # forward
  - {start_s: 18.0, duration_s: 1.5, force_n: [0.0, 3.5, 0.0]}    # left
  - {start_s: 23.5, duration_s: 2.0, force_n: [4.0, 0.0, 0.0]}    # forward
  - {start_s: 29.5, duration_s: 1.5, force_n: [0.0, -3.5, 0.0]}   # right
  - {start_s: 35.0, duration_s: 2.0, force_n: [4.0, 0.0, 0.0]}    # forward
landing: {start_s: 50.0, duration_s: 5.0}
