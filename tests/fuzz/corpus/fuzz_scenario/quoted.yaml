name: "q"
duration_s: "10"
takeoff: {altitude_m: 1e300, duration_s: +4}
