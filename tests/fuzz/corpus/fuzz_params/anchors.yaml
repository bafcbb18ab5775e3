plant:
  quad_inertia_kgm2: &v [0.1, 0.1, 0.1]
  inertia_kgm2: *v
  rotor: &r {speed_min_radps: 10}
controller_model:
  rotor: *r
