# The HIL bench vehicle of `make hil` (tools/hil.py): the modes and the main engine of
# two_mode_example.yaml, its IMUs without noise or bias so that the closed loop is a
# deterministic function of the flight software alone (docs/model.md sec. 10). The engine sits at
# the aft end (station gimbal): 600 kN, a 1.2 t gimballed part 0.8 m aft of the pivot (the
# tail-wags-dog zero sqrt(T / (m l)) at 4.0 Hz), 900 kg m^2, a 15 Hz, 0.7-damped actuator limited
# to 20 deg/s and 5 deg. The aft end moves with the nose in the first free-free mode (1.8 Hz) and
# against it in the second (5.2 Hz).
fairing_station: fairing
flow:
  force_n: 4000.0
  critical_deflection_m: 0.002
  flow_lag_s: 0.01
  hysteresis_m: 0.0
modes:
  - name: bending_1
    frequency_hz: 1.8
    damping_ratio: 0.01
    generalized_mass_kg: 8000.0
    shape: {fairing: 1.0, imu_fwd: 0.85, imu_aft: -0.55, gimbal: 0.9}
    slope: {fairing: 0.065, imu_fwd: 0.07, imu_aft: 0.09, gimbal: -0.07}
    initial_displacement: 0.004
    initial_velocity: 0.0
  - name: bending_2
    frequency_hz: 5.2
    damping_ratio: 0.015
    generalized_mass_kg: 5000.0
    shape: {fairing: 0.6, imu_fwd: 0.3, imu_aft: 0.8, gimbal: -0.7}
    slope: {fairing: -0.15, imu_fwd: -0.2, imu_aft: 0.3, gimbal: 0.25}
sensors:
  - name: imu_fwd
    frame_id: imu_fwd_link
    plane: pitch
    rate_hz: 400
  - name: imu_aft
    frame_id: imu_aft_link
    plane: pitch
    rate_hz: 400
engines:
  - name: main
    station: gimbal
    thrust_n: 6.0e5
    mass_kg: 1200.0
    cg_offset_m: 0.8
    inertia_kg_m2: 900.0
    actuator: {frequency_hz: 15.0, damping_ratio: 0.7, rate_limit_deg_s: 20.0, position_limit_deg: 5.0}
