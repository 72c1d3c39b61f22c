# The paper's example mode (Figs. 7-9: f = 2 Hz, zeta = 1 %, flow lag 10 ms, z_cr = 0.5, z_ic = 1)
# as a vehicle: one mass-normalized mode with phi = 1 at the fairing and F0 = w^2 = (2 pi 2)^2 N,
# so the static deflection y_s = phi^2 F0 / (M w^2) = 1 m and every length in metres is the
# paper's normalized z. `displacement` equals the normalized run of config/paper_example.yaml.
fairing_station: fairing
flow:
  force_n: 157.91367041742973      # (2 pi 2 Hz)^2
  critical_deflection_m: 0.5
  flow_lag_s: 0.01
  hysteresis_m: 0.0
modes:
  - name: bending_1
    frequency_hz: 2.0
    damping_ratio: 0.01
    generalized_mass_kg: 1.0
    shape: {fairing: 1.0}
    slope: {fairing: 0.0}
    initial_displacement: 1.0
    initial_velocity: 0.0
