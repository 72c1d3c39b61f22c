# The example flight software of `make hil` with its bending notch, as a ROS 2 params file:
#   ros2 run lv_aeroelastic flight_software_example --ros-args --params-file THIS
#   lv_aeroelastic bode --vehicle config/vehicles/hil_example.yaml --controller THIS
# A rate loop on imu_fwd's pitch gyro commanding the main engine, gain 0.3 rad/(rad/s), the
# notch at the first bending frequency (1.8 Hz), discretized at the IMU rate (400 Hz).
flight_software_example:
  ros__parameters:
    imu: imu_fwd
    axis: y
    engine: main
    gain: 0.3
    notch: true
    notch_frequency_hz: 1.8
    notch_depth: 0.02
    notch_width: 0.5
    imu_rate_hz: 400.0
