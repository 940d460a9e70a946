# One static library per directory, one stage of the data flow each (docs/layout.md):
#   core <- kernels (headers) <- mesh <- amr <- kdtree <- store <- preprocess <- import
#   store <- stream <- render (+ render/cuda) ;  core <- image <- render, inspect ;  synth
# A library names only the third-party packages its own sources use: VTK only in import and
# synth's writer, OpenImageIO only in image, the CUDA runtime only in store (page-locked
# buffers), stream and render/cuda.

hv_library(hv_core core
  PUBLIC spdlog::spdlog fmt::fmt TBB::tbb CLI11::CLI11 Threads::Threads)
target_include_directories(hv_core PUBLIC ${PROJECT_BINARY_DIR}/generated)

hv_library(hv_mesh mesh PUBLIC hv_core hv_kernels)
hv_library(hv_amr amr PUBLIC hv_mesh)
hv_library(hv_kdtree kdtree PUBLIC hv_amr)

hv_library(hv_store store
  PUBLIC hv_kdtree nlohmann_json::nlohmann_json
  PRIVATE zstd::libzstd_shared ${HV_XXHASH_LIB})
if(HV_HAVE_CUDA)
  # A step's host buffer is page-locked with cudaHostAlloc when CUDA is built.
  target_compile_definitions(hv_store PRIVATE HV_WITH_CUDA=1)
  target_link_libraries(hv_store PRIVATE CUDA::cudart)
endif()
if(NOT "${HV_XXHASH_INCLUDE}" STREQUAL "/usr/include")
  target_include_directories(hv_store PRIVATE ${HV_XXHASH_INCLUDE})
endif()

hv_library(hv_preprocess preprocess PUBLIC hv_store)

# Readers of what solvers write: VTK XML through VTK 9.1, CGNS through Debian's libcgns 3.4 (on
# serial HDF5), AMReX plotfiles directly, and their pairing into one series.
find_path(HV_CGNS_INCLUDE cgnslib.h REQUIRED)
find_library(HV_CGNS_LIB cgns REQUIRED)
hv_library(hv_import import PUBLIC hv_preprocess
  PRIVATE ${VTK_LIBRARIES} ${HV_CGNS_LIB} ZLIB::ZLIB LibLZMA::LibLZMA ${HV_LZ4_LIB})
if(NOT "${HV_CGNS_INCLUDE}" STREQUAL "/usr/include")
  target_include_directories(hv_import PRIVATE ${HV_CGNS_INCLUDE})
endif()

hv_library(hv_image image PUBLIC hv_core hv_kernels PRIVATE OpenImageIO::OpenImageIO)
hv_library(hv_inspect inspect PUBLIC hv_store hv_image)

hv_library(hv_stream stream PUBLIC hv_store)
if(HV_HAVE_CUDA AND TARGET hv_stream)
  # The GPU cache level and DeviceStep (stream/device_step.h) over the CUDA runtime.
  target_compile_definitions(hv_stream PRIVATE HV_WITH_CUDA=1)
  target_link_libraries(hv_stream PRIVATE CUDA::cudart)
endif()

# hv-synth's synthetic datasets: the generator (no VTK, for GPU-side drivers) and its writers
# through VTK's XML writers, or the CGNS library and plotfiles (--format cgns).
hv_library(hv_synth synth PUBLIC hv_import PRIVATE ${VTK_LIBRARIES} ${HV_CGNS_LIB})

# The CUDA backend: the launch code of lib/render/cuda (*.cu), over the kernels/ headers.
if(HV_HAVE_CUDA)
  file(GLOB _cu_srcs CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/render/cuda/*.cu)
  add_library(hv_cuda STATIC ${_cu_srcs})
  target_include_directories(hv_cuda PUBLIC ${PROJECT_SOURCE_DIR}/lib ${PROJECT_SOURCE_DIR})
  target_link_libraries(hv_cuda PUBLIC hv_stream hv_kernels CUDA::cudart_static PRIVATE hv_warnings)
  target_compile_options(hv_cuda PRIVATE $<$<COMPILE_LANGUAGE:CUDA>:--extended-lambda -lineinfo>)
  set_target_properties(hv_cuda PROPERTIES CUDA_SEPARABLE_COMPILATION OFF)
endif()

set(_render_deps hv_stream hv_image tomlplusplus::tomlplusplus)
if(HV_HAVE_CUDA)
  list(APPEND _render_deps hv_cuda)
endif()
hv_library(hv_render render PUBLIC ${_render_deps})
if(HV_HAVE_CUDA)
  target_compile_definitions(hv_render PUBLIC HV_WITH_CUDA=1)
endif()

# The colour map presets, generated at the top level (the fuzz build compiles them too).
target_sources(hv_render PRIVATE ${PROJECT_BINARY_DIR}/generated/colormap_presets_json.cpp)
