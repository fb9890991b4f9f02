# Opportunistic IMU calibration from a camera skeleton, and rectification (thesis ch. 4).
target_sources(ambulo_motion PRIVATE
  calibration.cc
)
