# Take-off to 1.5 m, then 20 s of hover with no human force.
name: hover
duration_s: 24.0
initial_position_m: [0.0, 0.0, 0.0]
takeoff: {altitude_m: 1.5, duration_s: 4.0}
forces: []
