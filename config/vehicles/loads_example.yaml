# hil_example.yaml's vehicle with loads at two stations (docs/model.md section 7, the
# mode-displacement method): each mode carries its internal bending moment (N m) and shear (N)
# per unit modal displacement at the interstage and the aft skirt, as a finite-element model's
# modal internal loads give them. The run adds <station>_bending_moment_nm and <station>_shear_n
# columns, a loads/<station> WrenchStamped per station, and a sweep their peaks. The values are
# of the size omega_i^2 M_i times a lever arm of a few metres (8000 kg at 1.8 Hz: 1.0e6 N per m
# of q; 5000 kg at 5.2 Hz: 5.3e6): illustrative, not a vehicle's.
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
    shape: {fairing: 1.0, imu_fwd: 0.85, interstage: -0.2, imu_aft: -0.55, aft_skirt: 0.7,
            gimbal: 0.9}
    slope: {fairing: 0.065, imu_fwd: 0.07, imu_aft: 0.09, gimbal: -0.07}
    moment: {interstage: 8.0e6, aft_skirt: 1.5e6}
    shear: {interstage: 5.0e5, aft_skirt: -9.0e5}
    initial_displacement: 0.004
    initial_velocity: 0.0
  - name: bending_2
    frequency_hz: 5.2
    damping_ratio: 0.015
    generalized_mass_kg: 5000.0
    shape: {fairing: 0.6, imu_fwd: 0.3, interstage: -0.5, imu_aft: 0.8, aft_skirt: -0.4,
            gimbal: -0.7}
    slope: {fairing: -0.15, imu_fwd: -0.2, imu_aft: 0.3, gimbal: 0.25}
    moment: {interstage: -1.6e7, aft_skirt: 4.0e6}
    shear: {interstage: 4.0e6, aft_skirt: 2.5e6}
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
