# One static library per directory; the dependency chain runs
# core <- mesh <- amr <- kdtree <- io <- stream <- render <- apps (io <- import <- synth).

hv_library(hv_core core
  PUBLIC hv_kernels spdlog::spdlog fmt::fmt TBB::tbb CLI11::CLI11 Threads::Threads)
target_include_directories(hv_core PUBLIC ${PROJECT_BINARY_DIR}/generated)

hv_library(hv_mesh mesh PUBLIC hv_core)
hv_library(hv_amr amr PUBLIC hv_mesh)
hv_library(hv_kdtree kdtree PUBLIC hv_amr)

hv_library(hv_io io
  PUBLIC hv_kdtree nlohmann_json::nlohmann_json
  PRIVATE ${VTK_LIBRARIES} zstd::libzstd_shared ${HV_XXHASH_LIB} OpenImageIO::OpenImageIO)
if(TARGET hv_io AND NOT "${HV_XXHASH_INCLUDE}" STREQUAL "/usr/include")
  target_include_directories(hv_io PRIVATE ${HV_XXHASH_INCLUDE})
endif()

# Readers of what solvers write besides VTK XML: CGNS through Debian's libcgns 3.4 (on serial
# HDF5), AMReX plotfiles directly, and their pairing into one series.
find_path(HV_CGNS_INCLUDE cgnslib.h REQUIRED)
find_library(HV_CGNS_LIB cgns REQUIRED)
hv_library(hv_import import PUBLIC hv_io PRIVATE ${HV_CGNS_LIB})
if(TARGET hv_import AND NOT "${HV_CGNS_INCLUDE}" STREQUAL "/usr/include")
  target_include_directories(hv_import PRIVATE ${HV_CGNS_INCLUDE})
endif()

hv_library(hv_stream stream PUBLIC hv_io)
if(HV_HAVE_CUDA AND TARGET hv_stream)
  # The host cache level page-locks its buffers with cudaHostAlloc when CUDA is built.
  target_compile_definitions(hv_stream PRIVATE HV_WITH_CUDA=1)
  target_link_libraries(hv_stream PRIVATE CUDA::cudart)
endif()

# hv-synth's synthetic datasets, written through VTK's XML writers (or the CGNS library and
# plotfiles, --format cgns).
hv_library(hv_synth synth PUBLIC hv_io hv_import PRIVATE ${VTK_LIBRARIES} ${HV_CGNS_LIB})

set(_render_deps hv_stream tomlplusplus::tomlplusplus)
if(HV_HAVE_CUDA)
  list(APPEND _render_deps hv_cuda)
endif()
hv_library(hv_render render PUBLIC ${_render_deps})
if(HV_HAVE_CUDA)
  get_target_property(_render_type hv_render TYPE)
  if(_render_type STREQUAL "INTERFACE_LIBRARY")
    target_compile_definitions(hv_render INTERFACE HV_WITH_CUDA=1)
  else()
    target_compile_definitions(hv_render PUBLIC HV_WITH_CUDA=1)
  endif()
endif()
