# fusion/: normals, consistency filtering and fusion runners. No LibTorch.
wtmvs_add_library(
  NAME wtmvs_fusion
  SRCS normals.cc consistency_filter.cc stereo_fusion_runner.cc depth_evaluation.cc nearest_neighbors.cc
       point_cloud_evaluation.cc alignment.cc builtin_fusion.cc
  PUBLIC_LINK wtmvs_colmap_bridge Threads::Threads nanoflann::nanoflann)
