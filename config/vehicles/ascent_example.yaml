# A first stage from lift-off to 140 s of flight time (docs/model.md 11), flown with
# config/flights/ascent.csv (its dynamic pressure peaks at 37.6 kPa at 74 s, 12.0 km).
#
# Where the numbers come from:
# * bending_1 follows Greensite's fictitious launch vehicle (the data set of launch-vehicle
#   control courses, public copy nickdambr/dynamics-control-launch-vehicles, HM3): 16.5 rad/s
#   (2.626 Hz) at lift-off, 18.9 rad/s (3.008 Hz) at its max-q time 72 s, 31.8 rad/s (5.061 Hz)
#   at 140 s, damping 0.005. Those three points are the data set's; the rows between them are
#   ours, a smooth rise that steepens as the propellant burns off (2 pi f: 17.1, 17.7, 18.4,
#   19.6, 22.2, 26.2 rad/s at 20, 40, 60, 80, 100, 120 s).
# * bending_2 is ours: about 2.7 times the first mode throughout (45 -> 80 rad/s), damping 0.008,
#   not from a data set. The slope at the IMU of bending_1 drifts as the data set's INS slope
#   does (the mode shape changes with the mass distribution); its values are ours.
# * The engine: 600 kN and the gimbal and actuator of config/vehicles/hil_example.yaml, with a
#   throttle bucket to 72 % from 55 to 88 s around max-q (ours, the common practice).
# * The IMU is a rate gyro of +-10 deg/s (0.1745 rad/s, the Shuttle solid boosters' range) with
#   a 1e-5 rad/s resolution, and a 20 ms latency: the transport delay of Greensite's loop.
# * reference_dynamic_pressure_pa: F0 and the buffet RMS are given at max-q of the flight.
fairing_station: fairing
flow:
  force_n: 4000.0
  critical_deflection_m: 0.002
  flow_lag_s: 0.01
  hysteresis_m: 0.0
  reference_dynamic_pressure_pa: 37600.0
modes:
  - name: bending_1
    frequency_hz: 2.626
    damping_ratio: 0.005
    generalized_mass_kg: 8000.0
    shape: {fairing: 1.0, imu: 0.85, gimbal: 0.9}
    slope: {fairing: 0.065, imu: 0.07, gimbal: -0.07}
    initial_displacement: 0.002
  - name: bending_2
    frequency_hz: 7.162
    damping_ratio: 0.008
    generalized_mass_kg: 5000.0
    shape: {fairing: 0.6, imu: 0.3, gimbal: -0.7}
    slope: {fairing: -0.15, imu: -0.2, gimbal: 0.25}
sensors:
  - name: imu
    frame_id: imu_link
    plane: pitch
    rate_hz: 400
    gyro_range_rad_s: 0.1745
    gyro_resolution_rad_s: 1.0e-5
    accel_range_m_s2: 160.0
    accel_resolution_m_s2: 1.0e-3
    latency_s: 0.02
engines:
  - name: main
    station: gimbal
    thrust_n: 6.0e5
    mass_kg: 1200.0
    cg_offset_m: 0.8
    inertia_kg_m2: 900.0
    actuator: {frequency_hz: 15.0, damping_ratio: 0.7, rate_limit_deg_s: 20.0, position_limit_deg: 5.0}
schedule:
  time_s:       [0.0,   20.0,  40.0,  55.0,  60.0,  72.0,  80.0,  88.0,  100.0, 120.0, 140.0]
  update_rate_hz: 100.0
  modes:
    bending_1:
      frequency_hz: [2.626, 2.722, 2.817, 2.899, 2.928, 3.008, 3.119, 3.292, 3.533, 4.170, 5.061]
      slope: {imu: [0.070, 0.071, 0.072, 0.073, 0.073, 0.074, 0.075, 0.076, 0.078, 0.081, 0.085]}
    bending_2:
      frequency_hz: [7.162, 7.321, 7.560, 7.800, 7.878, 8.117, 8.356, 8.650, 9.231, 10.663, 12.732]
  engines:
    main:
      thrust_n: [6.0e5, 6.1e5, 6.2e5, 4.5e5, 4.5e5, 4.5e5, 4.5e5, 6.3e5, 6.4e5, 6.5e5, 6.6e5]
