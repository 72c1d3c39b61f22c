# The two-mode example (two_mode_example.yaml) with a third bending mode and transonic buffet:
# the vehicle of make bench's vehicle sweep (three modes, two IMUs, buffet). Values of our choosing,
# not flight data. The third mode (9.6 Hz, 2 % damping, a heavier generalized mass) moves the
# fairing less; the buffet force at the fairing station is broadband, 3000 N^2/Hz from 1 to
# 10 Hz falling to 120 N^2/Hz at 50 Hz (RMS about 200 N at scale 1, a twentieth of F0 = 4 kN),
# strongest at Mach 0.9, sampled at 200 Hz (Nyquist 100 Hz, above the table and the modes).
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
    shape: {fairing: 1.0, imu_fwd: 0.85, imu_aft: -0.55}
    slope: {fairing: 0.065, imu_fwd: 0.07, imu_aft: 0.09}
    initial_displacement: 0.004
    initial_velocity: 0.0
  - name: bending_2
    frequency_hz: 5.2
    damping_ratio: 0.015
    generalized_mass_kg: 5000.0
    shape: {fairing: 0.6, imu_fwd: 0.3, imu_aft: 0.8}
    slope: {fairing: -0.15, imu_fwd: -0.2, imu_aft: 0.3}
  - name: bending_3
    frequency_hz: 9.6
    damping_ratio: 0.02
    generalized_mass_kg: 12000.0
    shape: {fairing: -0.4, imu_fwd: 0.5, imu_aft: -0.3}
    slope: {fairing: 0.25, imu_fwd: -0.1, imu_aft: 0.35}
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
buffet:
  seed: 3
  rate_hz: 200
  psd_frequency_hz: [1.0, 10.0, 50.0]
  psd: [3000.0, 3000.0, 120.0]
  mach: [0.7, 0.85, 0.9, 0.95, 1.1]
  rms_scale: [0.2, 0.8, 1.0, 0.8, 0.3]
