# Every tests/test_*.cpp is compiled into one Catch2 runner (one Catch main, built once);
# CTest lists each TEST_CASE separately. GPU tests are tagged [cuda] and skip without a GPU; a
# test that skips (tests/skip.h) exits 77, which CTest reports as skipped.
include(Catch)
file(GLOB _test_srcs CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/test_*.cpp)
add_library(hv_catch_main OBJECT catch_main.cpp)
target_link_libraries(hv_catch_main PUBLIC Catch2::Catch2)
set(HV_SKIP_RETURN_CODE 77)  # tests/skip.h
add_executable(hv_tests ${_test_srcs} $<TARGET_OBJECTS:hv_catch_main>)
target_link_libraries(hv_tests PRIVATE hv_render hv_synth hv_inspect Catch2::Catch2 hv_warnings)
# What several tests share (mesh builders, tool runs, stores, fakes) is in fixtures/.
target_include_directories(hv_tests PRIVATE ${CMAKE_CURRENT_SOURCE_DIR}/fixtures)
target_compile_definitions(hv_tests PRIVATE
  HV_TEST_BINARY_DIR="${PROJECT_BINARY_DIR}" HV_SOURCE_DIR="${PROJECT_SOURCE_DIR}")
# TetGen is AGPL: linked into the tests only, never into the shipped tools.
find_path(HV_TETGEN_INCLUDE tetgen.h)
find_library(HV_TETGEN_LIB tet)
if(HV_TETGEN_INCLUDE AND HV_TETGEN_LIB)
  target_include_directories(hv_tests PRIVATE ${HV_TETGEN_INCLUDE})
  target_link_libraries(hv_tests PRIVATE ${HV_TETGEN_LIB})
  target_compile_definitions(hv_tests PRIVATE TETLIBRARY HV_HAVE_TETGEN=1)
endif()
add_dependencies(hv_tests hv-preprocess hv-render hv-inspect hv-synth)

# The fault tests' LD_PRELOAD library (fault/fault_inject.c): chosen calls of the tools fail
# with the errno of a full disk, a quota, a failing device or a read-only mount.
add_library(hv_fault_inject SHARED fault/fault_inject.c)
target_link_libraries(hv_fault_inject PRIVATE ${CMAKE_DL_LIBS})
set_target_properties(hv_fault_inject PROPERTIES PREFIX "" LIBRARY_OUTPUT_DIRECTORY
                                                            ${PROJECT_BINARY_DIR}/bin)
add_dependencies(hv_tests hv_fault_inject)
target_compile_definitions(hv_tests PRIVATE
  HV_FAULT_INJECT_LIB="$<TARGET_FILE:hv_fault_inject>")
catch_discover_tests(hv_tests
  WORKING_DIRECTORY ${PROJECT_BINARY_DIR}
  PROPERTIES ENVIRONMENT "HV_BIN_DIR=${PROJECT_BINARY_DIR}/bin"
             SKIP_RETURN_CODE ${HV_SKIP_RETURN_CODE})

# [cuda] tests: a runner of their own that links only what the GPU path needs (no VTK, no
# OpenImageIO at run time), so it runs on a GPU machine without the Debian packages. Without a
# GPU each test says so and is skipped; scripts/gpu-check runs them on a GPU machine.
if(HV_HAVE_CUDA)
  file(GLOB _cuda_test_srcs CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/cuda/*.cpp
       ${CMAKE_CURRENT_SOURCE_DIR}/cuda/*.cu)
  add_executable(hv_cuda_tests ${_cuda_test_srcs} $<TARGET_OBJECTS:hv_catch_main>)
  # fmt first: OpenImageIO's headers emit fmt symbols into lib/image's image_output object, which
  # would otherwise be pulled in (with all of OpenImageIO) to satisfy fmt references.
  target_link_libraries(hv_cuda_tests PRIVATE hv_render Catch2::Catch2 hv_warnings)
  target_include_directories(hv_cuda_tests PRIVATE ${CMAKE_CURRENT_SOURCE_DIR}/fixtures)
  target_link_options(hv_cuda_tests PRIVATE -Wl,--no-as-needed $<TARGET_FILE:fmt::fmt> -Wl,--as-needed)
  target_compile_options(hv_cuda_tests PRIVATE $<$<COMPILE_LANGUAGE:CUDA>:--extended-lambda>)
  set_target_properties(hv_cuda_tests PROPERTIES RUNTIME_OUTPUT_DIRECTORY ${PROJECT_BINARY_DIR}/bin)
  catch_discover_tests(hv_cuda_tests WORKING_DIRECTORY ${PROJECT_BINARY_DIR} TEST_PREFIX "cuda: "
    PROPERTIES SKIP_RETURN_CODE ${HV_SKIP_RETURN_CODE})
endif()

# The import tests write their fixtures with VTK's own writers and the CGNS library; the
# warped-cell tests measure volumes with VTK's vtkCellQuality (FiltersVerdict, tests only).
find_package(VTK 9.1 REQUIRED COMPONENTS FiltersVerdict)
target_link_libraries(hv_tests PRIVATE ${VTK_LIBRARIES} VTK::FiltersVerdict ${HV_CGNS_LIB})

# ThreadSanitizer run of the step cache (scripts/test builds it into build-tsan): the cache's
# core sources and its tests alone, so that the sanitized build stays small and fast.
if(HV_TSAN)
  set(_stream_core stream/step_cache stream/step_priority stream/memory_budget store/host_step
                   store/pinned_buffer)
  list(TRANSFORM _stream_core PREPEND ${PROJECT_SOURCE_DIR}/lib/)
  list(TRANSFORM _stream_core APPEND .cpp)
  add_executable(hv_stream_tests test_stream_cache.cpp test_stream_priority.cpp ${_stream_core}
                                 $<TARGET_OBJECTS:hv_catch_main>)
  target_link_libraries(hv_stream_tests PRIVATE hv_core hv_kernels Catch2::Catch2 hv_warnings)
  target_include_directories(hv_stream_tests PRIVATE ${CMAKE_CURRENT_SOURCE_DIR}/fixtures)
endif()

# The include graph follows the layers of docs/layout.md (no folder includes one above it).
find_package(Python3 COMPONENTS Interpreter)
if(Python3_Interpreter_FOUND)
  add_test(NAME layers COMMAND ${Python3_EXECUTABLE} ${CMAKE_CURRENT_SOURCE_DIR}/layers/check_layers.py
                                ${PROJECT_SOURCE_DIR})
endif()
