# libFuzzer harnesses (issue 22, docs/reliability.md): one small binary per input format, made
# of the lib/ sources it needs and nothing else, compiled with AddressSanitizer,
# UndefinedBehaviorSanitizer and libstdc++'s assertions. Only in a build directory of its own,
# with clang (the project's other targets are not configured there):
#   CC=clang-14 CXX=clang++-14 cmake -S . -B build-fuzz -DHV_FUZZ=ON
# scripts/fuzz builds and runs them; corpus/<harness>/ holds the seeds (made by hv_tests
# "[.fuzz_seeds]" from the test fixtures) and the inputs of every crash found and fixed.
set(_fuzz_sources
  core/atomic_file core/error core/parallel core/parse core/process_identity
  mesh/cell_geometry mesh/cell_orientation mesh/cell_adjacency mesh/cell_types mesh/cell_to_point mesh/hybrid_step
  store/chunk_io store/host_step store/manifest store/pinned_buffer store/store_delta
  store/store_sections store/store_types store/store_validate store/value_histogram
  import/vtk_xml_scan import/vtk_series import/vtk_read import/field_tools
  import/cgns_elements import/cgns_file_check import/cgns_layout import/cgns_library
  import/cgns_mesh import/cgns_read import/amrex_plotfile
  render/scene render/scene_toml render/scene_overrides render/colormap render/colormap_presets
  render/camera_path render/transfer_function render/render_options core/suggest
  kdtree/kd_stage2
  image/srgb)
list(TRANSFORM _fuzz_sources PREPEND ${PROJECT_SOURCE_DIR}/lib/)
list(TRANSFORM _fuzz_sources APPEND .cpp)

find_path(HV_CGNS_INCLUDE cgnslib.h REQUIRED)
find_library(HV_CGNS_LIB cgns REQUIRED)

set(_fuzz_flags -fsanitize=address,undefined -fno-sanitize-recover=undefined
                -fno-omit-frame-pointer -g -O1 -D_GLIBCXX_ASSERTIONS)
add_library(hv_fuzz_lib STATIC ${_fuzz_sources} fuzz_common.cpp
            ${PROJECT_BINARY_DIR}/generated/colormap_presets_json.cpp)
target_compile_options(hv_fuzz_lib PUBLIC ${_fuzz_flags} -fsanitize=fuzzer-no-link)
target_include_directories(hv_fuzz_lib PUBLIC ${PROJECT_SOURCE_DIR}/lib ${PROJECT_SOURCE_DIR}
  ${PROJECT_SOURCE_DIR}/tests ${PROJECT_BINARY_DIR}/generated)
if(NOT "${HV_XXHASH_INCLUDE}" STREQUAL "/usr/include")
  target_include_directories(hv_fuzz_lib PUBLIC ${HV_XXHASH_INCLUDE})
endif()
if(NOT "${HV_CGNS_INCLUDE}" STREQUAL "/usr/include")
  target_include_directories(hv_fuzz_lib PUBLIC ${HV_CGNS_INCLUDE})
endif()
target_link_libraries(hv_fuzz_lib PUBLIC spdlog::spdlog fmt::fmt TBB::tbb CLI11::CLI11
  nlohmann_json::nlohmann_json tomlplusplus::tomlplusplus zstd::libzstd_shared ${HV_XXHASH_LIB}
  ${VTK_LIBRARIES} ${HV_CGNS_LIB} ZLIB::ZLIB LibLZMA::LibLZMA ${HV_LZ4_LIB} Threads::Threads
  hv_warnings)

set(HV_FUZZ_HARNESSES manifest chunk vtk_xml vtk_series scene colormap cgns plotfile
    CACHE INTERNAL "the libFuzzer harnesses of tests/fuzz")
foreach(harness ${HV_FUZZ_HARNESSES})
  add_executable(fuzz_${harness} fuzz_${harness}.cpp)
  target_link_libraries(fuzz_${harness} PRIVATE hv_fuzz_lib)
  target_link_options(fuzz_${harness} PRIVATE -fsanitize=fuzzer,address,undefined)
  set_target_properties(fuzz_${harness} PROPERTIES RUNTIME_OUTPUT_DIRECTORY ${PROJECT_BINARY_DIR}/bin)
endforeach()
