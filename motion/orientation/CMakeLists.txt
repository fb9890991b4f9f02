# Orientation estimation: strapdown integration and the attitude filter (issue 6).
target_sources(ambulo_motion PRIVATE
  attitude_filter.cc
  estimate.cc
  quaternion.cc
)
