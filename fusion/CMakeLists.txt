# fusion/: normals, consistency filtering and fusion runners. No LibTorch.
# Readers of outside files (torch- and nanoflann-free; also the fuzz build's).
wtmvs_add_library(
  NAME wtmvs_bounding_box
  SRCS bounding_box.cc
  PUBLIC_LINK wtmvs_colmap_bridge)
if(WTMVS_BUILD_FUZZERS)
  return()
endif()

wtmvs_add_library(
  NAME wtmvs_fusion
  SRCS normals.cc consistency_filter.cc stereo_fusion_runner.cc depth_evaluation.cc nearest_neighbors.cc
       point_cloud_evaluation.cc alignment.cc builtin_fusion.cc occlusion_fill.cc
  PUBLIC_LINK wtmvs_colmap_bridge wtmvs_bounding_box Threads::Threads nanoflann::nanoflann)
