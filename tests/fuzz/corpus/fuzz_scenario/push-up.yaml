# One 3 N upward push for 1 s; the hover altitude rises by 3*1/1.54 = 1.9 m.
name: push-up
duration_s: 25.0
initial_position_m: [0.0, 0.0, 0.0]
takeoff: {altitude_m: 1.5, duration_s: 4.0}
forces:                            # human force on the payload, world frame
  - {start_s: 6.0, duration_s: 1.0, force_n: [0.0, 0.0, 3.0]}
