# kernels/ holds the ray code: headers marked HV_HOST_DEVICE that the CPU backend calls on a
# thread pool and the CUDA backend (lib/render/cuda) launches (DESIGN.md decision 1). They
# include nothing but lib/core's pure headers (hostdev.h, math.h, span.h) and each other.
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
endif()
