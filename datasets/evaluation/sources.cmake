# Trajectory evaluation: readers/writers, association, alignment, ATE/RPE, report and plots.
list(APPEND CANOPY_DATASETS_SOURCES
  evaluation/trajectory_io.cc
  evaluation/association.cc
  evaluation/alignment.cc
  evaluation/trajectory_metrics.cc
  evaluation/evaluation_report.cc
)
