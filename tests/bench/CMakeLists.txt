add_executable(wtmvs_libtorch_backend_bench libtorch_backend_bench.cc)
target_link_libraries(wtmvs_libtorch_backend_bench PRIVATE wtmvs_model)
add_executable(wtmvs_wtmvsnet_bench wtmvsnet_bench.cc)
target_link_libraries(wtmvs_wtmvsnet_bench PRIVATE wtmvs_model)
# The GPU-memory figures of --device cuda need libc10_cuda (CUDA builds of LibTorch only): it and the
# CUDA runtime alone (~2 MB); the rest of the CUDA backend is loaded on demand as in every program
# (cmake/WtmvsTorch.cmake).
if(C10_CUDA_LIBRARY)
  target_compile_definitions(wtmvs_wtmvsnet_bench PRIVATE WTMVS_TORCH_HAS_CUDA=1)
  if(TARGET c10_cuda)
    target_link_libraries(wtmvs_wtmvsnet_bench PRIVATE c10_cuda)
  endif()
endif()
