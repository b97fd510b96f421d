# One GoogleTest binary for every tests/unit/Test<Module>.cc (OpenVDB's layout).
file(GLOB _unit_sources CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/unit/*.cc)
if(_unit_sources)
  add_executable(celwater_unit_tests ${_unit_sources})
  target_link_libraries(celwater_unit_tests PRIVATE celwater::core GTest::gtest_main)
  if(CELWATER_BUILD_CLI)
    # The writer tests read back with the writers' own libraries.
    target_link_libraries(celwater_unit_tests PRIVATE celwater_job celwater_io celwater::usd_runtime
      OpenImageIO::OpenImageIO OpenEXR::OpenEXR Imath::Imath OpenColorIO::OpenColorIO OpenVDB::openvdb
      TBB::tbb)
    celwater_use_usd_rpath(celwater_unit_tests)
  endif()
  target_compile_definitions(celwater_unit_tests PRIVATE
    CELWATER_SOURCE_DIR="${PROJECT_SOURCE_DIR}" CELWATER_BINARY_DIR="${PROJECT_BINARY_DIR}")
  add_test(NAME unit COMMAND celwater_unit_tests)
endif()

# Broken effect modules for the CLI tests, in their own folder (never installed).
set(_broken_names noentry wrongversion throwsatstart throwsatframe)
set(_k 1)
foreach(_name ${_broken_names})
  add_library(celwater_fixture_${_name} MODULE fixtures/plugins/broken_effects.cpp)
  target_link_libraries(celwater_fixture_${_name} PRIVATE celwater::core)
  target_compile_definitions(celwater_fixture_${_name} PRIVATE BROKEN_KIND=${_k} BROKEN_NAME=${_name})
  set_target_properties(celwater_fixture_${_name} PROPERTIES OUTPUT_NAME ${_name} PREFIX ""
    LIBRARY_OUTPUT_DIRECTORY ${PROJECT_BINARY_DIR}/tests/broken_plugins CXX_VISIBILITY_PRESET hidden)
  math(EXPR _k "${_k} + 1")
endforeach()

# Fuzz targets: their checked-in corpora replayed through the same entry points (ctest
# fuzz_corpus_*); the libFuzzer builds themselves with CELWATER_FUZZ=ON (scripts/fuzz.sh).
if(CELWATER_BUILD_CLI)
  add_subdirectory(fuzz)
endif()
