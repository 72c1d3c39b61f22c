# A plausible medium launch vehicle, two lateral bending modes in the pitch plane, two IMUs.
# Values of our choosing, not flight data: a first bending mode at 1.8 Hz and a second at 5.2 Hz
# with 1-1.5 % damping are typical of a 40-60 m vehicle in transonic flight (the paper: fundamental
# modes are generally below 3 Hz, damping 1-3 %); generalized masses of a few tonnes for shapes
# normalized to 1 at the fairing; F0 = 4 kN is the order of magnitude of a one-sided pressure change
# of a few kPa over a small part of the fairing's cylinder. The critical deflection (2 mm) gives
# z_cr = 0.48 of the static deflection y_s = 4.2 mm. Noise densities are those of a tactical-grade
# IMU (gyro 0.0003 rad/s/sqrt(Hz), accelerometer 0.002 m/s^2/sqrt(Hz)).
# One gimballed main engine at the aft end (station gimbal; docs/model.md 10): 600 kN of thrust,
# a 1.2 t gimballed part with its mass centre 0.8 m aft of the pivot (m l = 960 kg m, so the
# tail-wags-dog zero is at sqrt(T / (m l)) = 25 rad/s = 4.0 Hz) and 900 kg m^2 about the pivot, and a
# 15 Hz, 0.7-damped actuator limited to 20 deg/s and 5 deg. The aft end moves with the nose in the
# first free-free mode and against it in the second; its slope is opposite to the nose's.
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
    gyro_noise_density: 0.0003
    gyro_bias_random_walk: 0.00001
    gyro_turn_on_bias_sigma: 0.0005
    accel_noise_density: 0.002
    accel_bias_random_walk: 0.0001
    accel_turn_on_bias_sigma: 0.01
    seed: 1
  - name: imu_aft
    frame_id: imu_aft_link
    plane: pitch
    rate_hz: 400
    gyro_noise_density: 0.0003
    accel_noise_density: 0.002
    seed: 2
engines:
  - name: main
    station: gimbal
    thrust_n: 600000.0
    mass_kg: 1200.0
    cg_offset_m: 0.8
    inertia_kg_m2: 900.0
    actuator: {frequency_hz: 15.0, damping_ratio: 0.7, rate_limit_deg_s: 20.0, position_limit_deg: 5.0}
