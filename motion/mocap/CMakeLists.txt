# ASF/AMC parsing, forward kinematics and the virtual IMU (thesis ch. 3).
target_sources(ambulo_motion PRIVATE
  asf_amc.cc
  kinematics.cc
  virtual_imu.cc
  virtual_session.cc
)
