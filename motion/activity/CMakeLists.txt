# Activity classification: features, node classifiers, the hybrid tree (thesis ch. 2).
target_sources(ambulo_motion PRIVATE
  dataset.cc
  dsads.cc
  evaluation.cc
  scenario.cc
  stream.cc
  features.cc
  hybrid_tree.cc
  model.cc
  naive_bayes.cc
  svm.cc
)
