plant:
  integrator_substeps: 2.5
  gravity_mps2: .nan
  noise_seed: -1
control: [1, 2]
