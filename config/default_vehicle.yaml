# Default vehicle of lv_aeroelastic: the paper's example bending mode (f = 2 Hz, zeta = 1 %,
# flow lag 10 ms) with flow changes at z_cr = 0.25 (unstable limit cycle 0.25, so a mode that
# rang down for a few seconds before the regime still couples), flying the transonic
# flow-alternation regime between Mach 0.85 and 0.95 at up to 4 deg angle of attack. Used by `make demo` with the embedded 1 g pass
# (config/flights/transonic_1g.csv). Same file for `--ros-args --params-file` and
# `lv_aeroelastic ... --params`.
/**:
  ros__parameters:
    frequency_hz: 2.0
    damping_ratio: 0.01
    flow_lag_s: 0.01
    critical_deflection: 0.25
    hysteresis: 0.0
    initial_displacement: 1.0
    initial_velocity: 0.0
    mach_min: 0.85
    mach_max: 0.95
    mach_hysteresis: 0.005
    aoa_max_deg: 4.0
    aoa_hysteresis_deg: 0.1
    aoa_per_unit_z_deg: 0.0
    rate_hz: 1000.0
