# A vehicle sweep with an engine whose gimbal commands are given in the flight:
# two_mode_example.yaml (two bending modes, two IMUs, the main engine at the gimbal station with
# its 15 Hz actuator limited to 20 deg/s and 5 deg) flown through the regime by the 1 g pass,
# with the gimbal_main_rad column of config/flights/transonic_1g_gimbal.csv as commands (50 Hz
# rows, each held from its time: a slow 0.2 deg wander, a +-1.5 deg doublet at 1-2 s that hits
# the rate limit, a 0.5 deg burst at the first mode's 1.8 Hz at 3-4.5 s and a 6 deg request at
# 5-5.6 s held at the position limit; the file's Mach and angle of attack are not used, the
# pass is the flight keys'). Dispersed as vehicle_buffet_1000.yaml. Every case goes to the
# vehicle batch kernel with the engine terms (sweep/batch_engines.py); summary.json's
# `scalar_cases` lists any that cannot, and why. Run it with
#   lv_aeroelastic sweep config/sweeps/vehicle_engine_1000.yaml --out sweep_engine
cases: 1000
seed: 152
base: {vehicle: config/vehicles/two_mode_example.yaml}
flight: {mach_start: 0.78, mach_end: 1.04, acceleration_g: 1.0, speed_of_sound_mps: 304.8,
         aoa_deg: 0.5, commands: config/flights/transonic_1g_gimbal.csv}
after_exit_s: 1.0
dispersions:
  modes.bending_1.frequency_hz: {uniform: [1.5, 2.2]}
  modes.bending_1.damping_ratio: {loguniform: [0.005, 0.03]}
  flow.critical_deflection_m: {uniform: [0.0005, 0.004]}
  flight.acceleration_g: {truncnormal: [1.0, 0.2, 0.6, 1.6]}
levels:
  peak_over_limit_cycle: [0.5, 0.9, 1.0]
  peak_in_regime: [1.0, 2.0, 3.0]
