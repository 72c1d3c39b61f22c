# The paper's example, Figs. 7-9: f = 2 Hz, zeta = 1 %, flow lag 10 ms, z_cr = 0.5, z_ic = 1.
# Offline (`lv_aeroelastic simulate --params config/paper_example.yaml`) the coupling is
# active throughout, as in the paper; Eq. (30) gives a limit cycle of 3.97.
aeroelastic_node:
  ros__parameters:
    frequency_hz: 2.0
    damping_ratio: 0.01
    flow_lag_s: 0.01
    critical_deflection: 0.5
    hysteresis: 0.0
    initial_displacement: 1.0
    initial_velocity: 0.0
