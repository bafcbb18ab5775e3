plant: {quad_mass_kg: 1.4
  - [
