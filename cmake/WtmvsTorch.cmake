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
target_link_libraries(wtmvs_torch INTERFACE ${TORCH_LIBRARIES})
target_include_directories(wtmvs_torch SYSTEM INTERFACE ${TORCH_INCLUDE_DIRS})
target_link_options(wtmvs_torch INTERFACE ${WTMVS_TORCH_LINK_OPTIONS})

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
