# The default vehicle (config/default_vehicle.yaml: the paper's 2 Hz, 1 % mode, 10 ms lag,
# z_cr = 0.25, regime Mach 0.85-0.95) with transonic buffet (docs/model.md sec. 8). The force is in
# units of F0 (one fully developed flow-state change), so the PSD is in 1/Hz.
#
# Where the numbers come from: a plausible order of magnitude, NOT flight or wind-tunnel data.
# Buffet of a cone/cylinder fairing is broadband (separated flow and shock oscillation at the
# shoulder: a few Hz to tens of Hz at full scale) and strongest near Mach 0.9, where the shock
# sits at the junction. The table rises from 1 to 4 Hz, is flat to 10 Hz and falls like f^-2 to
# 50 Hz: RMS 0.11 F0 at scale 1 (the closed-form log-log integral), a buffet force about a tenth
# of one flow-state change. The 2 Hz mode alone then responds with an RMS of z = 0.30 at
# Mach 0.9 (core.buffet.oscillator_rms), so buffet reaches z_cr = 0.25 on its own, and 0.06 at
# Mach 0.7 (scale 0.2).
# 200 samples/s: 100 per period of the mode, Nyquist 100 Hz above the table's 50 Hz.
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
    buffet_seed: 2026
    buffet_rate_hz: 200.0
    buffet_psd_frequency_hz: [1.0, 4.0, 10.0, 50.0]
    buffet_psd: [4.0e-4, 8.0e-4, 8.0e-4, 3.2e-5]
    buffet_mach: [0.7, 0.85, 0.9, 0.95, 1.1]
    buffet_rms_scale: [0.2, 0.8, 1.0, 0.8, 0.3]
