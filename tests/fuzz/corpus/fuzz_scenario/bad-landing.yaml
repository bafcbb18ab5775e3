name: land
duration_s: 10
takeoff: {altitude_m: 1, duration_s: 4}
landing: {start_s: 2, duration_s: 20}
forces:
  - {start_s: 9, duration_s: 5, force_n: [1, 2, 3]}
