# kernels/ holds the ray code: headers marked HV_HOST_DEVICE that the CPU backend calls on a
# thread pool and the CUDA backend launches (DESIGN.md decision 1), plus the .cu launch files.
add_library(hv_kernels INTERFACE)
target_include_directories(hv_kernels INTERFACE ${PROJECT_SOURCE_DIR}/lib ${PROJECT_SOURCE_DIR})

if(HV_HAVE_CUDA)
  # Compile every kernel header with nvcc so that host-only constructs cannot creep in.
  file(GLOB _kernel_headers CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/*.h)
  set(_check_src ${CMAKE_CURRENT_BINARY_DIR}/nvcc_header_check.cu)
  set(_content "// Generated: includes every kernels/ header so nvcc compiles each one.\n")
  foreach(h ${_kernel_headers})
    string(APPEND _content "#include \"${h}\"\n")
  endforeach()
  file(CONFIGURE OUTPUT ${_check_src} CONTENT "${_content}")
  add_library(hv_kernels_nvcc_check OBJECT ${_check_src})
  target_link_libraries(hv_kernels_nvcc_check PRIVATE hv_kernels hv_warnings)

  # The CUDA backend: launch files (*.cu) of this directory.
  file(GLOB _cu_srcs CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/*.cu)
  if(_cu_srcs)
    add_library(hv_cuda STATIC ${_cu_srcs})
    target_link_libraries(hv_cuda PUBLIC hv_kernels CUDA::cudart_static fmt::fmt PRIVATE hv_warnings)
    target_compile_options(hv_cuda PRIVATE $<$<COMPILE_LANGUAGE:CUDA>:--extended-lambda -lineinfo>)
    target_include_directories(hv_cuda PUBLIC ${PROJECT_BINARY_DIR}/generated)
    set_target_properties(hv_cuda PROPERTIES CUDA_SEPARABLE_COMPILATION OFF)
  else()
    add_library(hv_cuda INTERFACE)
  endif()
endif()
