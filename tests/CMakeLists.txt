add_library(wtmvs_test_main STATIC test_main.cc testing/testing.cc)
target_link_libraries(wtmvs_test_main PUBLIC GTest::gtest wtmvs_colmap_bridge glog::glog)
target_include_directories(wtmvs_test_main PUBLIC ${PROJECT_SOURCE_DIR})

set(BRIDGE_TESTS camera_models sparse_model sparse_model_colmap mat_io workspace mvs_camera
                 view_selection image_io file_utils ply_io colmap_process)
foreach(name ${BRIDGE_TESTS})
  wtmvs_add_test(FOLDER colmap_bridge NAME ${name} SRCS colmap_bridge/${name}_test.cc
                 LINK wtmvs_colmap_bridge)
endforeach()

foreach(name scene renderer synth_workspace)
  wtmvs_add_test(FOLDER model/synth NAME ${name} SRCS model/synth/${name}_test.cc LINK wtmvs_synth)
endforeach()
add_library(wtmvs_model_testing STATIC model/model_testing.cc)
target_link_libraries(wtmvs_model_testing PUBLIC wtmvs_train wtmvs_dense wtmvs_synth)
foreach(name runtime cuda_backend image_tensor fpn window_attention epipolar_attention cost_volume cost_transformer
             wtmvsnet feature_cache losses checkpoint overfit state_dict_import dense_controller patch_ncc)
  wtmvs_add_test(FOLDER model NAME ${name} SRCS model/${name}_test.cc LINK wtmvs_model_testing)
endforeach()
target_compile_definitions(wtmvs_model_state_dict_import PRIVATE WTMVS_SOURCE_DIR="${PROJECT_SOURCE_DIR}")
foreach(name mvsnet_io dataset trainer)
  wtmvs_add_test(FOLDER model/train NAME ${name} SRCS model/train/${name}_test.cc LINK wtmvs_model_testing)
endforeach()
foreach(name photometric_loss scene_adaptation)
  wtmvs_add_test(FOLDER model/adapt NAME ${name} SRCS model/adapt/${name}_test.cc LINK wtmvs_model_testing)
endforeach()
wtmvs_add_test(FOLDER model/refine NAME patch_match_refinement SRCS model/refine/patch_match_refinement_test.cc
               LINK wtmvs_refine wtmvs_synth)
wtmvs_add_test(FOLDER model/refine NAME planar_fill SRCS model/refine/planar_fill_test.cc LINK wtmvs_refine)
wtmvs_add_test(FOLDER model/refine NAME window_cost SRCS model/refine/window_cost_test.cc LINK wtmvs_refine)
foreach(name avx2_math gemm warping warped_correlation small_head_attention patch_embedding pointwise_conv block_conv_transpose channels_last_conv batch_norm_relu gelu geo_consistency views parallel_chunks
             matmul_precision flop_counter
             memory_tracker)
  wtmvs_add_test(FOLDER model/functional NAME ${name} SRCS model/functional/${name}_test.cc
                 LINK wtmvs_model_testing)
endforeach()

foreach(name normals consistency_filter stereo_fusion_runner depth_evaluation nearest_neighbors
             point_cloud_evaluation alignment builtin_fusion occlusion_fill)
  wtmvs_add_test(FOLDER fusion NAME ${name} SRCS fusion/${name}_test.cc LINK wtmvs_fusion wtmvs_synth)
endforeach()

foreach(name option_manager commands fusion_options)
  wtmvs_add_test(FOLDER plugin NAME ${name} SRCS plugin/${name}_test.cc LINK wtmvs_plugin)
endforeach()

wtmvs_add_test(FOLDER e2e NAME stereo_fusion_gt SRCS e2e/stereo_fusion_gt_test.cc
               LINK wtmvs_synth wtmvs_fusion LABELS colmap)
wtmvs_add_test(FOLDER e2e NAME colmap_mapper SRCS e2e/colmap_mapper_test.cc
               LINK wtmvs_synth LABELS colmap)
wtmvs_add_test(FOLDER e2e NAME cli SRCS e2e/cli_test.cc LINK wtmvs_model_testing LABELS colmap)
# 76 s alone; under ctest -j2 beside the colmap tests 206-424 s, and once past
# the default 600 s on a slow VM (2026-12-24): a timeout for a hang, not a speed test.
wtmvs_add_test(FOLDER e2e NAME dense_cli TIMEOUT 1200 SRCS e2e/dense_cli_test.cc LINK wtmvs_model_testing
               LABELS colmap)
target_compile_definitions(wtmvs_e2e_dense_cli PRIVATE
                           WTMVS_CLI_PATH="$<TARGET_FILE:colmap-wtmvs>" WTMVS_SOURCE_DIR="${PROJECT_SOURCE_DIR}")
add_dependencies(wtmvs_e2e_dense_cli colmap-wtmvs)
wtmvs_add_test(FOLDER e2e NAME shipped_weights SRCS e2e/shipped_weights_test.cc
               LINK wtmvs_model_testing LABELS colmap)
wtmvs_add_test(FOLDER e2e NAME cuda_device SRCS e2e/cuda_device_test.cc
               LINK wtmvs_model_testing LABELS cuda)
target_compile_definitions(wtmvs_e2e_cli PRIVATE
                           WTMVS_CLI_PATH="$<TARGET_FILE:colmap-wtmvs>")
add_dependencies(wtmvs_e2e_cli colmap-wtmvs)

add_subdirectory(fuzz)
if(WTMVS_BUILD_BENCHMARKS)
  add_subdirectory(bench)
endif()
