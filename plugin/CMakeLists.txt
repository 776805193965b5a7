# plugin/: the colmap-wtmvs CLI, a thin layer over the libraries.
wtmvs_add_library(
  NAME wtmvs_plugin
  SRCS option_manager.cc view_options.cc command_util.cc commands.cc synth_command.cc model_converter_command.cc
       view_selection_command.cc train_command.cc dense_command.cc eval_command.cc fusion_options.cc
       fusion_command.cc compare_command.cc pipeline_command.cc
  PUBLIC_LINK wtmvs_colmap_bridge wtmvs_synth wtmvs_model wtmvs_train wtmvs_dense wtmvs_fusion Boost::program_options)

add_executable(colmap-wtmvs main.cc)
target_link_libraries(colmap-wtmvs PRIVATE wtmvs_plugin)
install(TARGETS colmap-wtmvs RUNTIME DESTINATION bin)
