controller_model:
  payload_mass_kg: 0.5
  rotor: {speed_min_radps: 50}
