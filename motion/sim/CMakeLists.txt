# Synthetic session generator and the chapter-5 hand-tracker experiment (pure: no files,
# clocks or threads).
target_sources(ambulo_motion PRIVATE
  hand_sim.cc
  simulator.cc
)
