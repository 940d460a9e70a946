cmake_minimum_required(VERSION 3.25)
project(hv VERSION 0.1.0 LANGUAGES C CXX)

# ---- options -------------------------------------------------------------------------------
option(HV_WERROR "Treat warnings as errors (on by default under CI)" $ENV{CI})
set(HV_CUDA "AUTO" CACHE STRING "Build the CUDA backend: AUTO (when nvcc is found), ON, OFF")
set(HV_CUDA_ARCHITECTURES "90" CACHE STRING "CUDA architectures to build for (e.g. 90;80)")
option(HV_BUILD_TESTS "Build the Catch2 tests" ON)
option(HV_TSAN "Build with ThreadSanitizer" OFF)
option(HV_FUZZ "Build the libFuzzer harnesses of tests/fuzz alone (clang; a build directory of \
its own; scripts/fuzz)" OFF)
if(HV_FUZZ)
  if(NOT CMAKE_CXX_COMPILER_ID STREQUAL "Clang")
    message(FATAL_ERROR "HV_FUZZ needs clang: CC=clang-14 CXX=clang++-14 cmake -DHV_FUZZ=ON ...")
  endif()
  set(HV_CUDA OFF)
endif()

if(NOT CMAKE_BUILD_TYPE AND NOT CMAKE_CONFIGURATION_TYPES)
  set(CMAKE_BUILD_TYPE Release CACHE STRING "Build type" FORCE)
endif()
set(CMAKE_EXPORT_COMPILE_COMMANDS ON)
set(CMAKE_CXX_STANDARD 20)
set(CMAKE_CXX_STANDARD_REQUIRED ON)
set(CMAKE_CXX_EXTENSIONS OFF)
set(CMAKE_POSITION_INDEPENDENT_CODE ON)

find_program(HV_CCACHE ccache)
if(HV_CCACHE)
  set(CMAKE_C_COMPILER_LAUNCHER ${HV_CCACHE})
  set(CMAKE_CXX_COMPILER_LAUNCHER ${HV_CCACHE})
endif()

# ---- CUDA ----------------------------------------------------------------------------------
set(HV_HAVE_CUDA OFF)
if(NOT HV_CUDA STREQUAL "OFF")
  include(CheckLanguage)
  check_language(CUDA)
  if(CMAKE_CUDA_COMPILER)
    set(CMAKE_CUDA_ARCHITECTURES ${HV_CUDA_ARCHITECTURES})
    enable_language(CUDA)
    # CMake 3.25 knows no C++20 flag for nvcc 13; kernels/ headers are kept to C++17.
    set(CMAKE_CUDA_STANDARD 17)
    set(CMAKE_CUDA_STANDARD_REQUIRED ON)
    find_package(CUDAToolkit REQUIRED)
    set(HV_HAVE_CUDA ON)
  elseif(HV_CUDA STREQUAL "ON")
    message(FATAL_ERROR "HV_CUDA=ON but no CUDA compiler (nvcc) was found")
  endif()
endif()
message(STATUS "hv: CUDA backend: ${HV_HAVE_CUDA} (architectures: ${HV_CUDA_ARCHITECTURES})")

# ---- dependencies (Debian 12 packages, installed by scripts/deps) ----------------------------
find_package(Threads REQUIRED)
find_package(CLI11 CONFIG REQUIRED)
find_package(fmt CONFIG REQUIRED)
find_package(spdlog CONFIG REQUIRED)
find_package(TBB CONFIG REQUIRED)
find_package(nlohmann_json CONFIG REQUIRED)
find_package(tomlplusplus CONFIG REQUIRED)
find_package(zstd CONFIG REQUIRED)
find_package(OpenImageIO CONFIG REQUIRED)
find_package(VTK 9.1 REQUIRED COMPONENTS CommonCore CommonDataModel IOXML IOAMR)
find_path(HV_XXHASH_INCLUDE xxhash.h REQUIRED)
find_library(HV_XXHASH_LIB xxhash REQUIRED)
# The compressors of VTK XML's binary blocks: the pre-scan decompresses the last block of a
# cell offsets array (VTK sizes the connectivity by its last value).
find_package(ZLIB REQUIRED)
find_package(LibLZMA REQUIRED)
find_path(HV_LZ4_INCLUDE lz4.h REQUIRED)
find_library(HV_LZ4_LIB lz4 REQUIRED)

# ---- warnings ------------------------------------------------------------------------------
add_library(hv_warnings INTERFACE)
target_compile_options(hv_warnings INTERFACE
  $<$<COMPILE_LANGUAGE:CXX>:-Wall -Wextra>
  # GCC 12 reports false -Wrestrict positives inside std::string (GCC bug 105329).
  $<$<AND:$<COMPILE_LANGUAGE:CXX>,$<CXX_COMPILER_ID:GNU>>:-Wno-restrict>
  $<$<AND:$<COMPILE_LANGUAGE:CXX>,$<BOOL:${HV_WERROR}>>:-Werror>
  $<$<COMPILE_LANGUAGE:CUDA>:-Xcompiler=-Wall,-Wextra --expt-relaxed-constexpr>
  $<$<AND:$<COMPILE_LANGUAGE:CUDA>,$<BOOL:${HV_WERROR}>>:-Werror=all-warnings>)
if(HV_TSAN)
  add_compile_options(-fsanitize=thread -g)
  add_link_options(-fsanitize=thread)
endif()

# Each lib/ subdirectory compiles every .cpp it holds (one concept per file); a directory
# without sources yet is an INTERFACE library with the same dependencies.
function(hv_library name dir)
  cmake_parse_arguments(ARG "" "" "PUBLIC;PRIVATE" ${ARGN})
  file(GLOB _srcs CONFIGURE_DEPENDS ${PROJECT_SOURCE_DIR}/lib/${dir}/*.cpp)
  if(_srcs)
    add_library(${name} STATIC ${_srcs})
    target_include_directories(${name} PUBLIC ${PROJECT_SOURCE_DIR}/lib ${PROJECT_SOURCE_DIR})
    target_link_libraries(${name} PUBLIC ${ARG_PUBLIC} PRIVATE ${ARG_PRIVATE} hv_warnings)
  else()
    add_library(${name} INTERFACE)
    target_include_directories(${name} INTERFACE ${PROJECT_SOURCE_DIR}/lib ${PROJECT_SOURCE_DIR})
    target_link_libraries(${name} INTERFACE ${ARG_PUBLIC} ${ARG_PRIVATE})
  endif()
endfunction()

configure_file(cmake/version.h.in ${PROJECT_BINARY_DIR}/generated/hv_version.h @ONLY)
# The colour map presets (configs/colormaps/paraview_presets.json) compiled into hv_render, so
# that transfer_function.colormap_name works without the file beside the binary.
set(_hv_presets ${PROJECT_SOURCE_DIR}/configs/colormaps/paraview_presets.json)
file(READ ${_hv_presets} HV_COLORMAP_PRESETS_JSON)
set_property(DIRECTORY APPEND PROPERTY CMAKE_CONFIGURE_DEPENDS ${_hv_presets})
configure_file(cmake/colormap_presets.cpp.in ${PROJECT_BINARY_DIR}/generated/colormap_presets_json.cpp
               @ONLY)

# The example scenes and colour map presets (ParaView's JSON) beside the tools after
# cmake --install: P/share/hv/configs, laid out as configs/ so the scenes find their maps.
include(GNUInstallDirs)
install(DIRECTORY configs/ DESTINATION ${CMAKE_INSTALL_DATADIR}/hv/configs)

if(HV_FUZZ)
  # The harnesses compile the few lib/ sources they need themselves, sanitized.
  add_subdirectory(kernels)
  add_subdirectory(tests/fuzz)
  return()
endif()

add_subdirectory(kernels)
add_subdirectory(lib)
add_subdirectory(apps)
if(HV_BUILD_TESTS)
  find_package(Catch2 2 CONFIG REQUIRED)
  enable_testing()
  add_subdirectory(tests)
endif()
add_subdirectory(bench)
