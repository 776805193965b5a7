# Locates LibTorch. Three supported sources:
#   - the PyPI `torch` wheel in the project-local virtual environment (default of setup.sh):
#     -DCMAKE_PREFIX_PATH=<venv>/lib/python3.X/site-packages/torch
#   - Debian's libtorch-dev 1.13 (fallback): -DTorch_DIR=/usr/lib/x86_64-linux-gnu/cmake/Torch
#   - any other LibTorch, CUDA ones included: -DTorch_DIR=<libtorch>/share/cmake/Torch
find_package(Torch REQUIRED)
message(STATUS "LibTorch ${Torch_VERSION} from ${TORCH_INSTALL_PREFIX}")

# The wheel's libtorch_cuda.so finds its CUDA libraries (cuDNN, NCCL, ...) through its own RPATH in
# site-packages/nvidia/*/lib. The linker must look there before any system CUDA toolkit whose
# libraries are older (for example an NCCL without the symbols the wheel needs).
set(WTMVS_TORCH_LINK_OPTIONS "")
get_filename_component(_wtmvs_torch_root "${TORCH_INSTALL_PREFIX}" ABSOLUTE)
file(GLOB _wtmvs_nvidia_lib_dirs LIST_DIRECTORIES true "${_wtmvs_torch_root}/../nvidia/*/lib")
if(_wtmvs_nvidia_lib_dirs)
  list(JOIN _wtmvs_nvidia_lib_dirs ":" _wtmvs_rpath_link)
  set(WTMVS_TORCH_LINK_OPTIONS "-Wl,-rpath-link,${_wtmvs_rpath_link}")
endif()

# One interface target that every LibTorch user links.
add_library(wtmvs_torch INTERFACE)
target_include_directories(wtmvs_torch SYSTEM INTERFACE ${TORCH_INCLUDE_DIRS})
target_link_options(wtmvs_torch INTERFACE ${WTMVS_TORCH_LINK_OPTIONS})

# A CUDA build of LibTorch (the PyPI wheel is one) links its CPU libraries only: libtorch_cuda.so and
# the CUDA libraries it pulls in (cuBLAS, cuDNN, NCCL, ...) are ~370 MB of resident memory in every
# process, GPU or not, and 0.3 s of start-up. model/runtime.cc loads them when a CUDA device is asked
# for (model::CudaAvailable). -DWTMVS_LINK_CUDA=ON links them at start instead, as LibTorch's own
# TORCH_LIBRARIES does.
set(WTMVS_TORCH_CUDA_DEFINITION "")
option(WTMVS_LINK_CUDA "Link LibTorch's CUDA libraries at start instead of loading them on demand" OFF)
if(TARGET torch_cuda AND TARGET torch_cpu_library AND NOT WTMVS_LINK_CUDA)
  target_link_libraries(wtmvs_torch INTERFACE torch_cpu_library c10)
  target_compile_features(wtmvs_torch INTERFACE cxx_std_20)
  if(TORCH_CXX_FLAGS)
    separate_arguments(_wtmvs_torch_cxx_flags UNIX_COMMAND "${TORCH_CXX_FLAGS}")
    target_compile_options(wtmvs_torch INTERFACE $<$<COMPILE_LANGUAGE:CXX>:${_wtmvs_torch_cxx_flags}>)
  endif()
  # For model/runtime.cc alone (model/CMakeLists.txt): the last place it looks (after the folder of
  # the loaded libtorch_cpu.so and the library search path).
  set(WTMVS_TORCH_CUDA_DEFINITION "WTMVS_TORCH_CUDA_LIBRARY=\"$<TARGET_FILE:torch_cuda>\"")
  target_link_libraries(wtmvs_torch INTERFACE ${CMAKE_DL_LIBS})
  message(STATUS "LibTorch's CUDA libraries: loaded on demand (--WTMVS.device cuda)")
else()
  target_link_libraries(wtmvs_torch INTERFACE ${TORCH_LIBRARIES})
endif()

# The heap of every program that runs LibTorch: TCMalloc (Debian's libtcmalloc-minimal4, linked by
# its soname, no -dev package needed) where found, else glibc's malloc. A 256x320 training step's
# peak RSS 1233-1264 -> 988-990 MB with the same live tensors (791 MB), in the same time: glibc's
# one heap (model/runtime.cc keeps it untrimmed, for speed) fragments by ~250 MB over a step's
# allocations of every size (docs/benchmarks.md). -DWTMVS_ALLOCATOR=glibc keeps glibc's.
set(WTMVS_ALLOCATOR "tcmalloc" CACHE STRING "Memory allocator of the programs: tcmalloc (where found) or glibc")
set_property(CACHE WTMVS_ALLOCATOR PROPERTY STRINGS tcmalloc glibc)
if(NOT WTMVS_ALLOCATOR MATCHES "^(tcmalloc|glibc)$")
  message(FATAL_ERROR "WTMVS_ALLOCATOR must be tcmalloc or glibc, got '${WTMVS_ALLOCATOR}'")
endif()
if(WTMVS_ALLOCATOR STREQUAL "tcmalloc")
  find_library(WTMVS_TCMALLOC_LIBRARY NAMES tcmalloc_minimal libtcmalloc_minimal.so.4)
  if(WTMVS_TCMALLOC_LIBRARY)
    # Kept even where nothing names it (--as-needed is on after LibTorch's own libraries): its
    # malloc replaces glibc's for the whole process.
    target_link_libraries(wtmvs_torch INTERFACE
      "-Wl,--push-state,--no-as-needed" "${WTMVS_TCMALLOC_LIBRARY}" "-Wl,--pop-state")
    message(STATUS "Memory allocator: TCMalloc (${WTMVS_TCMALLOC_LIBRARY})")
  else()
    message(STATUS "Memory allocator: glibc (libtcmalloc-minimal4 not found)")
  endif()
else()
  message(STATUS "Memory allocator: glibc (WTMVS_ALLOCATOR=glibc)")
endif()

# ATen's at::parallel_for is a header template: in an OpenMP build of LibTorch (the wheel's and
# Debian's) it opens `#pragma omp parallel` inside the caller's translation unit, so code that
# calls it (the project's own kernels) must be compiled with OpenMP or it runs on one thread.
# The wheel ships its own libgomp.so.1; the soname is the same, so one runtime is loaded.
# (Read on every configure, not cached: a build folder may be reconfigured with another LibTorch.)
set(_wtmvs_aten_openmp "")
foreach(_wtmvs_dir IN LISTS TORCH_INCLUDE_DIRS)
  if(EXISTS "${_wtmvs_dir}/ATen/Config.h")
    file(STRINGS "${_wtmvs_dir}/ATen/Config.h" _wtmvs_aten_openmp REGEX "#define AT_PARALLEL_OPENMP 1")
    break()
  endif()
endforeach()
if(_wtmvs_aten_openmp)
  find_package(OpenMP REQUIRED COMPONENTS CXX)
  # The flag only, not OpenMP::OpenMP_CXX's full path to the compiler's libgomp: the runtime is
  # then found by its soname next to libtorch, without a second copy on the link line.
  target_compile_options(wtmvs_torch INTERFACE $<$<COMPILE_LANGUAGE:CXX>:${OpenMP_CXX_FLAGS}>)
  target_link_options(wtmvs_torch INTERFACE ${OpenMP_CXX_FLAGS})
  message(STATUS "LibTorch parallel backend: OpenMP (project kernels compiled with ${OpenMP_CXX_FLAGS})")
else()
  message(STATUS "LibTorch parallel backend: not OpenMP (native thread pool)")
endif()
