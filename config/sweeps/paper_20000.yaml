# The example dispersion sweep: the paper's mode (config/paper_example.yaml) flown through
# the transonic regime by the embedded 1 g pass (Mach 0.78 -> 1.04, regime 0.85-0.95, Eq. 48:
# about 3.3 s in it), with the uncertain values drawn per case. Run it with
#   lv_aeroelastic sweep config/sweeps/paper_20000.yaml --out sweep_out
# (Paths are looked up in the working directory, beside this file, then in the package tree.)
cases: 20000
seed: 1
base: {params: config/paper_example.yaml}
flight: {mach_start: 0.78, mach_end: 1.04, acceleration_g: 1.0, speed_of_sound_mps: 304.8,
         aoa_deg: 0.5}
after_exit_s: 1.0
dispersions:
  frequency_hz: {uniform: [1.0, 3.0]}
  damping_ratio: {loguniform: [0.005, 0.03]}
  critical_deflection: {uniform: [0.0, 0.5]}
  initial_displacement: {normal: [1.0, 0.2]}
  flight.acceleration_g: {truncnormal: [1.0, 0.2, 0.6, 1.6]}
  flow_lag_s: {grid: [0.005, 0.01, 0.02]}
levels:
  peak_over_limit_cycle: [0.5, 0.9, 1.0]
  peak_in_regime: [1.0, 2.0, 3.0]
