# Clinical rules over classified timelines and raw IMU (issue 7 point 2), plus the small pure
# helpers the pipeline needs (runs of labels, stream data quality).
target_sources(ambulo_motion PRIVATE
  falls.cc
  immobility.cc
  compliance.cc
  quality.cc
  runs.cc
)
