# Default vehicle of lv_aeroelastic: the paper's example bending mode (f = 2 Hz, zeta = 1 %,
# flow lag 10 ms) with flow changes at z_cr = 0.25 (unstable limit cycle 0.25), flying the
# transonic flow-alternation regime between Mach 0.85 and 0.95 at up to 4 deg angle of attack,
# excited all along by transonic buffet (docs/model.md section 8: the shape of the table of
# config/buffet_example.yaml at twice its PSD, RMS 0.16 F0 at scale 1, broadband 1-50 Hz,
# strongest near Mach 0.9; a plausible order of magnitude, not flight data: the mode's linear
# buffet response, RMS z = 0.42 at scale 1, reaches z_cr). The mode starts at rest: the amplitude it enters the regime with is the buffet's,
# not a ring-down that depends on how long the replay took to start. Used by `make demo` with
# the embedded 1 g pass (config/flights/transonic_1g.csv). Same file for
# `--ros-args --params-file` and `lv_aeroelastic ... --params`.
/**:
  ros__parameters:
    frequency_hz: 2.0
    damping_ratio: 0.01
    flow_lag_s: 0.01
    critical_deflection: 0.25
    hysteresis: 0.0
    initial_displacement: 0.0
    initial_velocity: 0.0
    mach_min: 0.85
    mach_max: 0.95
    mach_hysteresis: 0.005
    aoa_max_deg: 4.0
    aoa_hysteresis_deg: 0.1
    aoa_per_unit_z_deg: 0.0
    rate_hz: 1000.0
    buffet_seed: 2026
    buffet_rate_hz: 200.0
    buffet_psd_frequency_hz: [1.0, 4.0, 10.0, 50.0]
    buffet_psd: [8.0e-4, 1.6e-3, 1.6e-3, 6.4e-5]
    buffet_mach: [0.7, 0.85, 0.9, 0.95, 1.1]
    buffet_rms_scale: [0.5, 0.9, 1.0, 0.9, 0.4]
