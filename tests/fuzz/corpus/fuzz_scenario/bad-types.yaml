name: [a]
duration_s: .inf
initial_position_m: [0, 0]
takeoff: 3
forces: {a: 1}
