# One 4 N push along +x for 2 s; with K = 0 the reference moves by 4*2/1.54 = 5.2 m.
name: push-x
duration_s: 25.0
initial_position_m: [0.0, 0.0, 0.0]
takeoff: {altitude_m: 1.5, duration_s: 4.0}
forces:                            # human force on the payload, world frame
  - {start_s: 6.0, duration_s: 2.0, force_n: [4.0, 0.0, 0.0]}
