# Dead reckoning: zero-velocity detection, drift removal, ESKF + RTS smoother (issue 6).
target_sources(ambulo_motion PRIVATE
  dead_reckoning.cc
  zero_velocity.cc
)
