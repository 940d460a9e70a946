# Benchmark drivers: each bench/*.cpp (and, with CUDA, bench/*.cu) becomes bench_<name>;
# built, never run by scripts/test. Results go into bench/NOTES.md.
file(GLOB _bench_srcs CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/*.cpp)
if(HV_HAVE_CUDA)
  file(GLOB _bench_cu CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/*.cu)
  list(APPEND _bench_srcs ${_bench_cu})
endif()
foreach(src ${_bench_srcs})
  get_filename_component(name ${src} NAME_WE)
  add_executable(bench_${name} ${src})
  if(src MATCHES "\\.cu$")
    # CUDA drivers measure the device itself: no hv library beyond the kernels' headers.
    target_link_libraries(bench_${name} PRIVATE hv_kernels fmt::fmt CUDA::cudart_static hv_warnings)
  else()
    target_link_libraries(bench_${name} PRIVATE hv_render hv_synth hv_inspect hv_warnings)
  endif()
  # Only what a driver uses is linked, so GPU drivers run on machines without VTK/OpenImageIO.
  # fmt first: OpenImageIO's headers emit fmt symbols into lib/image's image_output object, which
  # would otherwise be pulled in (with all of OpenImageIO) to satisfy fmt references.
  target_link_options(bench_${name} PRIVATE -Wl,--no-as-needed $<TARGET_FILE:fmt::fmt> -Wl,--as-needed)
  set_target_properties(bench_${name} PROPERTIES RUNTIME_OUTPUT_DIRECTORY ${PROJECT_BINARY_DIR}/bin)
endforeach()
