# Smoothing and numerical differentiation (thesis ch. 3 and 4).
target_sources(ambulo_motion PRIVATE
  rotation.cc
  smoothing.cc
)
