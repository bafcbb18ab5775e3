plant:
  attachment_points_m: [[0,1,0],[0,-1,0],[1,0,0]]
  rotor: {speed_min_radps: 2000}
control:
  position: {kv_initial: [1,1,1], kv_max: [0.5, 2, 2]}
