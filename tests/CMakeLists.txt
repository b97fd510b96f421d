# One GoogleTest binary for every tests/unit/Test<Module>.cc (OpenVDB's layout).
file(GLOB _unit_sources CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/unit/*.cc)
if(_unit_sources)
  add_executable(celwater_unit_tests ${_unit_sources})
  target_link_libraries(celwater_unit_tests PRIVATE celwater::core GTest::gtest_main)
  if(CELWATER_BUILD_CLI)
    target_link_libraries(celwater_unit_tests PRIVATE celwater_job celwater_io celwater::usd_runtime)
    celwater_use_usd_rpath(celwater_unit_tests)
  endif()
  target_compile_definitions(celwater_unit_tests PRIVATE
    CELWATER_SOURCE_DIR="${PROJECT_SOURCE_DIR}" CELWATER_BINARY_DIR="${PROJECT_BINARY_DIR}")
  add_test(NAME unit COMMAND celwater_unit_tests)
endif()
