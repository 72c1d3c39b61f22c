# The paper's Fig. 10 as a sweep: z_cr = 0 and z_ic = 0 (exact rest, docs/model.md section 2), the
# flow lag of the paper's example (10 ms), f = 1, 2, 3 Hz by zeta = 1, 2, 3 % (9 cases, the grids
# cycle through their product), 0-4 s in the regime: the flight holds Mach 0.9 (inside the
# 0.85-0.95 regime) for duration_s = 4 s, so the regime starts at t = 0 and its end is the
# flight's end; nothing is simulated after it. sweep.png shows Eq. (47) beside the exact peaks;
# the paper: f = 3 Hz, zeta = 3 % reaches about 90 % of the limit cycle in 4 s.
cases: 9
seed: 10
base:
  params: config/paper_example.yaml
  set: {critical_deflection: 0.0, hysteresis: 0.0, initial_displacement: 0.0,
        initial_velocity: 0.0, mach_min: 0.85, mach_max: 0.95}
flight: {mach_start: 0.9, acceleration_g: 0.0, duration_s: 4.0, aoa_deg: 0.0}
after_exit_s: 0.0
dispersions:
  frequency_hz: {grid: [1.0, 2.0, 3.0]}
  damping_ratio: {grid: [0.01, 0.02, 0.03]}
levels:
  peak_over_limit_cycle: [0.25, 0.5, 0.9]
plot: fig10
