# celwater_job: the job file (parse, --set overrides, validation against schemas/, defaults) and
# the effect plugin loader.
celwater_embed_text(_job_schema_cpp celwater_schema_job ${PROJECT_SOURCE_DIR}/schemas/job.schema.json)
file(GLOB _job_sources CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/*.cpp)
add_library(celwater_job STATIC ${_job_sources} ${_job_schema_cpp})
target_include_directories(celwater_job PUBLIC ${PROJECT_SOURCE_DIR}/src)
target_link_libraries(celwater_job PUBLIC celwater::core fmt::fmt ${CMAKE_DL_LIBS} PRIVATE valijson PkgConfig::XXHASH)
# Schema patterns are matched with RE2 (linear time, no recursion), not std::regex.
pkg_check_modules(RE2 REQUIRED IMPORTED_TARGET re2)
target_link_libraries(celwater_job PRIVATE PkgConfig::RE2)
