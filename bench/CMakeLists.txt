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

# bench/vtk_compare.py is opt-in (minutes per run); its smoke mode (GMSH's `test` blocks over a
# 14K-cell AMR at 64^2, every renderer and lighting once, the images checked against hv's
# reference and each other) runs in ctest so that it cannot rot unnoticed. It needs Debian's
# python3-vtk9, python3-gmsh and xvfb (scripts/deps); without them it is not registered.
if(HV_BUILD_TESTS)
  find_program(HV_XVFB_RUN xvfb-run)
  set(_hv_system_python /usr/bin/python3)
  if(HV_XVFB_RUN AND EXISTS ${_hv_system_python})
    execute_process(COMMAND ${_hv_system_python} -c "import vtk, gmsh"
                    RESULT_VARIABLE _hv_vtk_python OUTPUT_QUIET ERROR_QUIET)
    if(_hv_vtk_python EQUAL 0)
      add_test(NAME vtk_compare_smoke
               COMMAND ${HV_XVFB_RUN} -a ${_hv_system_python}
                       ${CMAKE_CURRENT_SOURCE_DIR}/vtk_compare.py --smoke
                       --bin ${PROJECT_BINARY_DIR}/bin --out ${PROJECT_BINARY_DIR}/vtk_compare_smoke)
      set_tests_properties(vtk_compare_smoke PROPERTIES LABELS "bench;smoke" TIMEOUT 300)
    endif()
  endif()
endif()
