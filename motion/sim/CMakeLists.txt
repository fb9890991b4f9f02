# Synthetic session generator (pure: no files, clocks or threads).
target_sources(ambulo_motion PRIVATE
  simulator.cc
)
