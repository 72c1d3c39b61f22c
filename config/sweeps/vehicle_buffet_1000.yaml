# A vehicle sweep at batch speed: three bending modes, two IMUs and transonic buffet
# (config/vehicles/three_mode_buffet.yaml) flown through the regime by the embedded 1 g pass,
# dispersed in the four values of the issue (first-mode frequency and damping, the critical
# deflection, the acceleration). Each case has its own buffet seed (the sweep derives one per
# case). Every case goes to the vehicle batch kernel (sweep/batch_vehicle.py); summary.json's
# `scalar_cases` lists any that cannot, and why. Run it with
#   lv_aeroelastic sweep config/sweeps/vehicle_buffet_1000.yaml --out sweep_vehicle
cases: 1000
seed: 15
base: {vehicle: config/vehicles/three_mode_buffet.yaml}
flight: {mach_start: 0.78, mach_end: 1.04, acceleration_g: 1.0, speed_of_sound_mps: 304.8,
         aoa_deg: 0.5}
after_exit_s: 1.0
dispersions:
  modes.bending_1.frequency_hz: {uniform: [1.5, 2.2]}
  modes.bending_1.damping_ratio: {loguniform: [0.005, 0.03]}
  flow.critical_deflection_m: {uniform: [0.0005, 0.004]}
  flight.acceleration_g: {truncnormal: [1.0, 0.2, 0.6, 1.6]}
levels:
  peak_over_limit_cycle: [0.5, 0.9, 1.0]
  peak_in_regime: [1.0, 2.0, 3.0]
