# model/: the network (LibTorch) and the scene synthesizer (no LibTorch).
# MVSNet dataset files (PFM, cams, pair.txt): no LibTorch.
wtmvs_add_library(
  NAME wtmvs_mvsnet_io
  SRCS train/mvsnet_io.cc
  PUBLIC_LINK wtmvs_colmap_bridge)
if(WTMVS_BUILD_FUZZERS)
  return()  # the fuzz build needs only the parsers above
endif()

wtmvs_add_library(
  NAME wtmvs_synth
  SRCS synth/scene.cc synth/renderer.cc synth/synth_workspace.cc synth/texture_pool.cc
  PUBLIC_LINK wtmvs_colmap_bridge wtmvs_mvsnet_io)

wtmvs_add_library(
  NAME wtmvs_model_options
  SRCS wtmvsnet_options.cc default_weights.cc adapt/adapt_options.cc refine/refine_options.cc
  PUBLIC_LINK wtmvs_colmap_bridge)
include(GNUInstallDirs)
target_compile_definitions(wtmvs_model_options PRIVATE
  WTMVS_SOURCE_WEIGHTS_DIR="${CMAKE_CURRENT_SOURCE_DIR}/weights"
  WTMVS_INSTALL_WEIGHTS_DIR="${CMAKE_INSTALL_FULL_DATADIR}/colmap-wtmvs")
install(FILES weights/wtmvsnet_synth.ckpt DESTINATION ${CMAKE_INSTALL_DATADIR}/colmap-wtmvs OPTIONAL)

wtmvs_add_library(
  NAME wtmvs_model
  SRCS runtime.cc image_tensor.cc functional/warping.cc functional/warped_correlation.cc functional/small_head_attention.cc functional/patch_embedding.cc functional/pointwise_conv.cc functional/block_conv_transpose.cc functional/channels_last_conv.cc functional/batch_norm_relu.cc functional/gelu.cc functional/views.cc functional/geo_consistency.cc functional/matmul_precision.cc functional/gemm.cc functional/flop_counter.cc functional/memory_tracker.cc fpn.cc window_attention.cc epipolar_attention.cc
       patch_ncc.cc cost_volume.cc cost_transformer.cc regnet3d.cc wtmvsnet.cc feature_cache.cc losses.cc checkpoint.cc
       state_dict_import.cc adapt/photometric_loss.cc adapt/scene_adaptation.cc
  PUBLIC_LINK wtmvs_colmap_bridge wtmvs_model_options wtmvs_torch)
# The warp + correlation kernel's portable rows are cloned for AVX-512 (which
# implies FMA), and GCC would fuse their multiplies and adds there: the rows
# are to give the AVX2 rows' bits, and the mean's backward recomputes the
# forward's values bitwise (docs/model.md), so no contraction in this file.
set_source_files_properties(functional/warped_correlation.cc PROPERTIES COMPILE_OPTIONS -ffp-contract=off)
if(WTMVS_TORCH_CUDA_DEFINITION)  # LibTorch's CUDA backend loaded on demand (cmake/WtmvsTorch.cmake)
  set_source_files_properties(runtime.cc PROPERTIES COMPILE_DEFINITIONS "${WTMVS_TORCH_CUDA_DEFINITION}")
endif()

wtmvs_add_library(
  NAME wtmvs_train
  SRCS train/dataset.cc train/trainer.cc
  PUBLIC_LINK wtmvs_model wtmvs_mvsnet_io)

wtmvs_add_library(
  NAME wtmvs_refine
  SRCS refine/patch_match_refinement.cc refine/window_cost.cc refine/planar_fill.cc
  PUBLIC_LINK wtmvs_colmap_bridge wtmvs_model_options wtmvs_fusion wtmvs_torch)

wtmvs_add_library(
  NAME wtmvs_dense
  SRCS dense_controller.cc
  PUBLIC_LINK wtmvs_model wtmvs_refine wtmvs_fusion)
