# Fuzz targets (README.md, "Contributing: sanitizers and fuzzing"): each fuzz_<target>.cpp defines LLVMFuzzerTestOneInput.
#  - with CELWATER_FUZZ=ON (clang): celwater_fuzz_<target>, built with
#    -fsanitize=fuzzer,address,undefined (scripts/fuzz.sh runs them);
#  - with the tests: celwater_replay_<target> (the same entry point + replay_main.cpp, normal
#    compiler), and a ctest test fuzz_corpus_<target> replaying corpus/<target>/.
# The targets compile the sources they test directly, so a fuzz build needs nothing else built.
celwater_embed_text(_fuzz_job_schema celwater_schema_job ${PROJECT_SOURCE_DIR}/schemas/job.schema.json)
celwater_embed_text(_fuzz_ocean_schema celwater_fuzz_schema_ocean ${PROJECT_SOURCE_DIR}/schemas/effects/ocean.schema.json)
celwater_embed_text(_fuzz_caustics_schema celwater_fuzz_schema_caustics ${PROJECT_SOURCE_DIR}/schemas/effects/caustics.schema.json)
if(NOT TARGET PkgConfig::RE2)
  pkg_check_modules(RE2 REQUIRED IMPORTED_TARGET re2)
endif()

set(_src ${PROJECT_SOURCE_DIR}/src)
set(_sources_job ${_src}/job/job.cpp ${_src}/job/schema_check.cpp
    ${_fuzz_job_schema} ${_fuzz_ocean_schema} ${_fuzz_caustics_schema})
set(_sources_framespec ${_src}/core/framespec/framespec.cpp)
set(_sources_ocio ${_src}/io/color/color.cpp ${_src}/io/color/display_lut.cpp
                   ${_src}/io/color/display_lut_wide.cpp)

function(_celwater_fuzz_deps target name)
  target_include_directories(${target} PRIVATE ${_src} ${PROJECT_SOURCE_DIR}/include)
  if(name STREQUAL "job")
    target_link_libraries(${target} PRIVATE nlohmann_json::nlohmann_json fmt::fmt valijson glm::glm
                          PkgConfig::XXHASH PkgConfig::RE2)
  elseif(name STREQUAL "ocio")
    target_link_libraries(${target} PRIVATE OpenColorIO::OpenColorIO TBB::tbb glm::glm)
  endif()
endfunction()

set(_targets job framespec ocio)
foreach(_t ${_targets})
  if(CELWATER_FUZZ)
    add_executable(celwater_fuzz_${_t} fuzz_${_t}.cpp ${_sources_${_t}})
    _celwater_fuzz_deps(celwater_fuzz_${_t} ${_t})
    target_compile_options(celwater_fuzz_${_t} PRIVATE -fsanitize=fuzzer,address,undefined
                           -fno-sanitize-recover=undefined -fno-omit-frame-pointer -g -O1)
    target_link_options(celwater_fuzz_${_t} PRIVATE -fsanitize=fuzzer,address,undefined)
    set_target_properties(celwater_fuzz_${_t} PROPERTIES RUNTIME_OUTPUT_DIRECTORY ${PROJECT_BINARY_DIR}/fuzz)
  endif()
  if(CELWATER_BUILD_TESTS)
    add_executable(celwater_replay_${_t} fuzz_${_t}.cpp replay_main.cpp ${_sources_${_t}})
    _celwater_fuzz_deps(celwater_replay_${_t} ${_t})
    set_target_properties(celwater_replay_${_t} PROPERTIES RUNTIME_OUTPUT_DIRECTORY ${PROJECT_BINARY_DIR}/tests/fuzz)
    add_test(NAME fuzz_corpus_${_t} COMMAND celwater_replay_${_t} ${CMAKE_CURRENT_SOURCE_DIR}/corpus/${_t})
    set_tests_properties(fuzz_corpus_${_t} PROPERTIES TIMEOUT 120)  # a hang is a failure
  endif()
endforeach()
