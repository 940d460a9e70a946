# One executable per tool, linking only the stage libraries it calls.
set(_hv-preprocess_libs hv_import)
set(_hv-render_libs hv_render)
set(_hv-inspect_libs hv_inspect)
set(_hv-synth_libs hv_synth)
foreach(app hv-preprocess hv-render hv-inspect hv-synth)
  file(GLOB _srcs CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/${app}/*.cpp)
  add_executable(${app} ${_srcs})
  target_link_libraries(${app} PRIVATE ${_${app}_libs} hv_warnings)
  set_target_properties(${app} PROPERTIES RUNTIME_OUTPUT_DIRECTORY ${PROJECT_BINARY_DIR}/bin)
endforeach()

# cmake --install build --prefix P: the tools into P/bin.
include(GNUInstallDirs)
install(TARGETS hv-preprocess hv-render hv-inspect hv-synth RUNTIME DESTINATION ${CMAKE_INSTALL_BINDIR})
