# celwater_pipeline: a render from a prepared job to its files (the orchestration every
# front-end calls: the command in src/cli, the Python module), the job's preparation, the farm's
# last step and template. No argument parsing, no printing: front-ends report what it tells them.
file(GLOB _pipeline_sources CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/*.cpp)
add_library(celwater_pipeline STATIC ${_pipeline_sources})
target_include_directories(celwater_pipeline PUBLIC ${PROJECT_SOURCE_DIR}/src)
target_link_libraries(celwater_pipeline PUBLIC celwater_job celwater_io celwater::core fmt::fmt TBB::tbb)
target_compile_definitions(celwater_pipeline PRIVATE CELWATER_VERSION="${PROJECT_VERSION}")
