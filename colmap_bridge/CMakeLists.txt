# colmap_bridge: COLMAP's files (sparse models, dense maps, cfg files, images)
# and the view geometry built on them. No LibTorch.
wtmvs_add_library(
  NAME wtmvs_colmap_bridge
  SRCS errors.cc file_utils.cc camera_models.cc sparse_model.cc mat_io.cc workspace.cc
       mvs_camera.cc view_selection.cc image_io.cc ply_io.cc colmap_process.cc
  PUBLIC_LINK Eigen3::Eigen glog::glog
  PRIVATE_LINK ${OpenCV_LIBS})
target_include_directories(wtmvs_colmap_bridge SYSTEM PRIVATE ${OpenCV_INCLUDE_DIRS})
