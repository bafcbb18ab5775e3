plant:
  payload_mass_kg: 0.9
control:
  rate_hz: 500
  position: {kv_max: [5, 5, 5]}
