# The paper's pure control laws, for reproducing the paper (tandem-sim --params config/paper-laws.yaml).
# An overlay of config/default.yaml: it undoes the saturation-aware defaults of docs/control.md
# ("Saturation"). With these, a push that the reference does not follow (every upstream
# failsafe holds the reference) can diverge: tests/unit/chain_held_reference_test.cpp.
control:
  position:
    adaptation_law: paper          # K_v hat' = B E_v^2, no projection, no freeze, no compensation
    kv_max: null
    max_tilt_deg: 45               # ERRATA E5
  command_filter:
    max_rate_radps: 0              # the linear filter of E13
    accel_authority_fraction: 0
  attitude:
    saturation_aware: false        # U_m unbounded; the allocator desaturates
