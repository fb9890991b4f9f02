# Dead reckoning: zero-velocity detection, drift removal, ESKF + RTS smoother; hand-tracker
# fusion (thesis ch. 5) (issue 6).
target_sources(ambulo_motion PRIVATE
  dead_reckoning.cc
  hand_fusion.cc
  zero_velocity.cc
)
