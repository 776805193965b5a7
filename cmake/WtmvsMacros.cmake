# Helpers shared by every folder, after COLMAP's COLMAP_ADD_LIBRARY/COLMAP_ADD_TEST.

set(WTMVS_WARNING_FLAGS -Wall -Wextra -Wno-unused-parameter)

# wtmvs_add_library(NAME name SRCS ... [PUBLIC_LINK ...] [PRIVATE_LINK ...])
function(wtmvs_add_library)
  cmake_parse_arguments(ARG "" "NAME" "SRCS;PUBLIC_LINK;PRIVATE_LINK" ${ARGN})
  add_library(${ARG_NAME} STATIC ${ARG_SRCS})
  target_compile_options(${ARG_NAME} PRIVATE ${WTMVS_WARNING_FLAGS})
  target_link_libraries(${ARG_NAME} PUBLIC ${ARG_PUBLIC_LINK} PRIVATE ${ARG_PRIVATE_LINK})
  set_target_properties(${ARG_NAME} PROPERTIES POSITION_INDEPENDENT_CODE ON)
endfunction()

# wtmvs_add_test(FOLDER folder NAME name SRCS ... LINK ...)
# Builds wtmvs_<folder>_<name> and registers the CTest test <folder>/<name>.
function(wtmvs_add_test)
  cmake_parse_arguments(ARG "" "FOLDER;NAME;TIMEOUT" "SRCS;LINK;LABELS" ${ARGN})
  string(REPLACE "/" "_" folder_id "${ARG_FOLDER}")
  set(target wtmvs_${folder_id}_${ARG_NAME})
  add_executable(${target} ${ARG_SRCS})
  target_compile_options(${target} PRIVATE ${WTMVS_WARNING_FLAGS})
  target_link_libraries(${target} PRIVATE ${ARG_LINK} wtmvs_test_main)
  if(NOT ARG_TIMEOUT)
    set(ARG_TIMEOUT 600)
  endif()
  add_test(NAME ${ARG_FOLDER}/${ARG_NAME} COMMAND ${target})
  set_tests_properties(${ARG_FOLDER}/${ARG_NAME} PROPERTIES TIMEOUT ${ARG_TIMEOUT}
                       LABELS "${ARG_LABELS}")
endfunction()
