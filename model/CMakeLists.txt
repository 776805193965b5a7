# model/: the network (LibTorch) and the scene synthesizer (no LibTorch).
wtmvs_add_library(
  NAME wtmvs_synth
  SRCS synth/scene.cc synth/renderer.cc synth/synth_workspace.cc
  PUBLIC_LINK wtmvs_colmap_bridge)

wtmvs_add_library(
  NAME wtmvs_model
  SRCS runtime.cc image_tensor.cc
  PUBLIC_LINK wtmvs_colmap_bridge wtmvs_torch)
