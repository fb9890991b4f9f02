# Context classification (thesis ch. 2 §III.2–§IV): members, committee, schedules, serialization.
target_sources(ambulo_motion PRIVATE
  types.cc
  trees.cc
  members.cc
  committee.cc
  metrics.cc
  baseline.cc
  serialize.cc
  schedule.cc
  windows.cc
)
